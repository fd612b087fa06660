# Copyright 2026 The rangeguide_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
``regress`` on the reference bags and on bags written the way other tools write them.

Other tools' bags are made here with rosbags' own writer (sqlite3 and MCAP):
other topic names, best-effort QoS, TwistStamped or plain Twist commands, no
ground truth, messages written out of order.
"""

import random
import re
import signal
import subprocess
import xml.etree.ElementTree as ET

from conftest import CONFIG, executable, isolate_dds, node_env, ROOT
import numpy as np
import pytest
from rangeguide_ros.bag.run import read_run
from rangeguide_ros.bag.storage import BagError, read_bag, TYPESTORE
from rangeguide_ros.testing import assert_bag_reproduces
from rangeguide_ros.tools.regress import main
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer

BAGS = ROOT / 'bags'
NAMES = ['paper_steady', 'paper_maneuver', 'noisy_uwb']
NEVER = QosTime(sec=9223372036, nsec=854775807)
BEST_EFFORT = Qos(QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
                  NEVER, NEVER, QosLiveliness.AUTOMATIC, NEVER, False)


@pytest.mark.parametrize('name', NAMES)
def test_the_reference_bags_reproduce_with_the_pytest_helper(name):
    result = assert_bag_reproduces(BAGS / name, CONFIG / f'{name}.yaml')
    assert result.pairing == 'by stamp' and result.compared >= 3000


def test_regress_bags_star_passes_and_reads_the_notes(capsys):
    assert main([str(p) for p in sorted(BAGS.glob('*'))]) == 0      # notes and README skipped
    out = capsys.readouterr().out
    assert out.count(': ok: ') == 3


def test_ten_percent_more_gamma_fails_with_the_first_divergence(tmp_path, capsys):
    params = tmp_path / 'gamma.yaml'
    params.write_text((CONFIG / 'paper_maneuver.yaml').read_text().replace(
        '    gamma: 0.3\n', '    gamma: 0.33\n'))
    junit = tmp_path / 'report.xml'
    assert main([str(BAGS / 'paper_maneuver'), '--params', str(params),
                 '--junit', str(junit)]) == 1
    out = capsys.readouterr().out
    assert 'DIFFERS' in out and 'first divergence at stamp' in out and 'ranges around it' in out
    suite = ET.parse(junit).getroot()
    assert suite.get('tests') == '1' and suite.get('failures') == '1'
    assert 'first divergence' in suite.find('testcase/failure').get('message')


def test_what_if_compares_two_configurations_and_writes_the_figure(tmp_path, capsys):
    other = tmp_path / 'fast.yaml'
    other.write_text((CONFIG / 'paper_maneuver.yaml').read_text().replace(
        '    gamma: 0.3\n', '    gamma: 0.33\n'))
    assert main([str(BAGS / 'paper_maneuver'), '--params', str(CONFIG / 'paper_maneuver.yaml'),
                 '--against', str(other), '--out', str(tmp_path), '--json']) == 0
    import json
    report = json.loads(capsys.readouterr().out)
    assert report['commands_that_differ'] > 0
    assert all(row['estimate_rms'] is not None for row in report['configurations'].values())
    assert (tmp_path / 'paper_maneuver_whatif.png').read_bytes()[:4] == b'\x89PNG'


def _foreign_bag(tmp_path, *, storage, name='foreign', range_topic='/uwb/range',
                 command='stamped', shuffle=False, truth=False, second_range=False):
    """Rewrite paper_maneuver with rosbags' writer, as another tool would have recorded it."""
    path = tmp_path / name
    odom = ['/pursuer/odom', '/target/odom'] if truth else []
    wanted = ['/range', '/guidance/command'] + odom
    messages = list(read_bag(BAGS / 'paper_maneuver', wanted))
    if shuffle:
        random.Random(3).shuffle(messages)
    with Writer(path, version=9, storage_plugin=storage) as w:
        conns = {
            '/range': w.add_connection(range_topic, 'sensor_msgs/msg/Range',
                                       typestore=TYPESTORE, offered_qos_profiles=[BEST_EFFORT]),
            '/guidance/command': w.add_connection(
                '/cmd_vel', 'geometry_msgs/msg/TwistStamped' if command == 'stamped'
                else 'geometry_msgs/msg/Twist', typestore=TYPESTORE),
        }
        if second_range:
            conns['/other'] = w.add_connection('/sonar', 'sensor_msgs/msg/Range',
                                               typestore=TYPESTORE)
        for topic in ('/pursuer/odom', '/target/odom') if truth else ():
            conns[topic] = w.add_connection(topic, 'nav_msgs/msg/Odometry', typestore=TYPESTORE)
        for topic, msgtype, log_time, data in messages:
            if topic == '/guidance/command' and command == 'plain':
                msg = TYPESTORE.deserialize_cdr(data, msgtype)
                data = TYPESTORE.serialize_cdr(msg.twist, 'geometry_msgs/msg/Twist')
            w.write(conns[topic], log_time + (500 if topic != '/range' else 0), data)
    return path


@pytest.mark.parametrize('storage', [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_bag_from_rosbags_with_other_names_and_best_effort_qos_is_accepted(
        tmp_path, storage, capsys):
    bag = _foreign_bag(tmp_path, storage=storage)
    assert main([str(bag), '--params', str(CONFIG / 'paper_maneuver.yaml')]) == 0
    out = capsys.readouterr().out
    assert '/uwb/range' not in out or 'ok' in out
    run = read_run(bag)
    assert run.range_topic == '/uwb/range' and run.command_topic == '/cmd_vel'
    assert run.truth is None


def test_plain_twist_commands_are_paired_by_order(tmp_path):
    bag = _foreign_bag(tmp_path, storage=StoragePlugin.SQLITE3, command='plain')
    result = assert_bag_reproduces(bag, CONFIG / 'paper_maneuver.yaml')
    assert result.pairing.startswith('by order') and result.compared >= 7400


def test_messages_written_out_of_order_are_replayed_in_log_time_order(tmp_path):
    bag = _foreign_bag(tmp_path, storage=StoragePlugin.MCAP, shuffle=True, truth=True)
    result = assert_bag_reproduces(bag, CONFIG / 'paper_maneuver.yaml')
    assert result.compared >= 7400
    assert read_run(bag).truth is not None


def test_ambiguous_or_missing_topics_are_refused_in_one_line(tmp_path, capsys):
    bag = _foreign_bag(tmp_path, storage=StoragePlugin.SQLITE3, second_range=True)
    assert main([str(bag), '--params', str(CONFIG / 'paper_maneuver.yaml')]) == 2
    err = capsys.readouterr().err
    assert 'several range topics' in err and '--range-topic' in err and err.count('\n') == 1
    assert main([str(bag), '--params', str(CONFIG / 'paper_maneuver.yaml'),
                 '--range-topic', '/uwb/range']) == 0
    assert main([str(bag), '--params', str(CONFIG / 'paper_maneuver.yaml'),
                 '--range-topic', '/nope']) == 2
    with pytest.raises(BagError, match='no topic /nope'):
        read_run(bag, range_topic='/nope')


def test_a_bag_without_commands_needs_against(tmp_path, capsys):
    path = tmp_path / 'ranges_only'
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection('/range', 'sensor_msgs/msg/Range', typestore=TYPESTORE)
        for _, _, log_time, data in read_bag(BAGS / 'noisy_uwb', ['/range']):
            w.write(conn, log_time, data)
    assert main([str(path), '--params', str(CONFIG / 'noisy_uwb.yaml')]) == 2
    assert 'no recorded commands' in capsys.readouterr().err
    assert main([str(path), '--params', str(CONFIG / 'noisy_uwb.yaml'), '--against',
                 str(CONFIG / 'paper_maneuver.yaml'), '--out', str(tmp_path)]) == 0
    assert 'no ground truth' in capsys.readouterr().out


@pytest.mark.slow
def test_live_regression_into_a_running_pursuer(capsys):
    # the noisy bag (20 Hz, 3001 ranges): the default filter's gate and burst detector live
    domain = isolate_dds(37)
    env = node_env(domain)
    pursuer = subprocess.Popen([str(executable('pursuer')), '--ros-args', '--params-file',
                                str(CONFIG / 'noisy_uwb.yaml'), '-p', 'range_timeout:=60.0'],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:                                  # regress --live waits for the pursuer itself
        out = subprocess.run([str(executable('regress')), str(BAGS / 'noisy_uwb'),
                              '--live', '--json'], env=env, capture_output=True, text=True,
                             timeout=300)
    finally:
        pursuer.send_signal(signal.SIGINT)
        pursuer.wait(timeout=10)
    assert out.returncode == 0, out.stdout[-1500:] + out.stderr[-1500:]
    import json
    report = json.loads(out.stdout)[0]
    assert report['matched'] == report['compared'] == len(read_run(BAGS / 'noisy_uwb').ranges)
    with capsys.disabled():
        print(f'\nregress --live: {report["matched"]} of {report["compared"]} commands')


@pytest.mark.slow
def test_a_trio_recording_with_silences_and_a_clock_jump_regresses_exactly_stops_included(
        tmp_path):
    # the plant falls silent for 8 s at random (faults.burst_*; 4 silences with the file's
    # seed), far longer than range_timeout: the live pursuer's watchdog (a steady-clock
    # check every 50 ms, so how many stops a silence gets depends on the machine) stops
    # the robot; regress gets every command, the stops too (it placed a stop logged
    # with the range after it behind that range, and differed: matched 643 of 644).
    # At 50 s the world runs 0.8 s without /clock (faults.clock_jump_*): the pursuer's
    # clock jumps forward 0.85 s (0.9 from the /clock before if it missed the last), past
    # range_timeout, so its jump callback restarts it; regress replays the recorded
    # /clock's jump. The first reading on the new clock may be heard before the jump or
    # after it: both give the same commands (PursuerStep.clock_jump)
    from rangeguide_ros.evaluation.regression import compare, replay, Replayable
    from rangeguide_ros.params.scenario import load_params_file
    bag = tmp_path / 'silent'
    run = subprocess.run([str(executable('trio')), '--record', str(bag), '--topics',
                          'range,guidance/command,/clock,guidance/events', '--ros-args',
                          '--params-file', str(CONFIG / 'noisy_uwb.yaml'),
                          '-p', 'use_sim_time:=true', '-p', 'duration:=60.0',
                          '-p', 'faults.burst_probability:=0.005',
                          '-p', 'faults.burst_duration:=8.0',
                          '-p', 'faults.clock_jump_at:=50.0', '-p', 'faults.clock_jump_by:=0.8'],
                         env=node_env(isolate_dds(27)), capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert re.search(r'ROS clock jumped by \+0\.(85|90)0 s', run.stderr), run.stderr[-3000:]
    recorded = read_run(bag)
    gaps = np.diff([stamp for _, stamp, *_ in recorded.ranges])
    assert (gaps > 8.0).sum() == 4
    clock = np.array([t for _, t in recorded.clock])
    assert (np.diff(clock) > 0.8).sum() == 1 and (np.diff(clock) > 0.06).sum() == 1
    stops = len(recorded.commands) - len(recorded.ranges)      # the watchdog's commands
    assert stops >= 1
    assert sum(v == 0.0 == u for *_, v, u in recorded.commands) >= stops
    sections = load_params_file(CONFIG / 'noisy_uwb.yaml')
    config = Replayable.of_sections(sections)
    # the events the pursuer recorded (the jump as it saw it, every watchdog check)
    result = compare(recorded, replay(recorded, config), tolerance=0.0)
    # the last commands may outrun the last events into the bag (the end of the run)
    assert result.ok and result.compared + result.tail == len(recorded.commands)
    assert result.tail <= 3, result.as_dict()
    assert result.source == 'recorded events'
    faster = {**sections, 'pursuer': {**sections['pursuer'],
                                      'gamma': 1.1 * sections['pursuer']['gamma']}}
    assert not compare(recorded, replay(recorded, Replayable.of_sections(faster))).ok
    # and without them, from the ranges, the stops' stamps and the recorded /clock
    recorded.events = []
    result = compare(recorded, replay(recorded, config), tolerance=0.0)
    assert result.ok and result.compared == len(recorded.commands), result.as_dict()
    assert 'simulated time' in result.source


@pytest.mark.slow
def test_a_trio_recording_with_odometry_as_ego_motion_regresses_exactly(tmp_path):
    # lagged_uwb.yaml reads the plant's drifting wheel odometry (ego_motion: odometry):
    # regress said DIFFERS (69 of 1201) while it replayed the ranges alone (#29)
    from rangeguide_ros.evaluation.regression import compare, replay, Replayable
    from rangeguide_ros.params.scenario import load_params_file
    domain = isolate_dds(6)
    bag = tmp_path / 'lagged'
    run = subprocess.run([str(executable('trio')), '--record', str(bag), '--topics',
                          'range,pursuer/wheel_odom,guidance/command', '--ros-args',
                          '--params-file', str(CONFIG / 'lagged_uwb.yaml'),
                          '-p', 'use_sim_time:=true', '-p', 'duration:=30.0'],
                         env=node_env(domain), capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    recorded = read_run(bag)
    assert recorded.odom_topic == '/pursuer/wheel_odom' and recorded.odometry
    config = Replayable.of_sections(load_params_file(CONFIG / 'lagged_uwb.yaml'))
    result = compare(recorded, replay(recorded, config))
    assert result.ok and result.compared == len(recorded.ranges), result.as_dict()
    blind = compare(recorded, replay(recorded, config, odometry=False))
    assert not blind.ok                      # the odometry is what makes it exact
