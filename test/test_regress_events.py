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
Offline = live on every recording (#40): real-time runs, run-time changes, the real launch.

Before, ``regress`` decided on what no recording held: a real-time ``trio --record``
of paper_maneuver.yaml DIFFERED on 1065 of 1932 commands, with ``control_rate: 25``
on 2199 of 2961, and ``sim.launch.py record:=run1`` raised a false alarm (4046 of
7501). Now the pursuer records what its machine consumed (``guidance/events``) and
the replay runs the same machine: 0 differences, and with gamma 10 % larger each
recording DIFFERS. A real-time run ends when the test has counted its ranges.
"""

import signal
import subprocess
import sys

from conftest import CONFIG, DdsPeer, executable, isolate_dds, LAUNCH, node_env
import pytest
from rangeguide_ros.bag.run import read_run
from rangeguide_ros.evaluation.regression import compare, replay, Replayable
from rangeguide_ros.params.scenario import load_params_file

pytestmark = pytest.mark.slow


def _verdicts(bag, params, overrides=None):
    """Return (with the file's settings, with gamma 10 % larger, without the events)."""
    sections = load_params_file(params, overrides)
    run = read_run(bag)
    same = compare(run, replay(run, Replayable.of_sections(sections)))
    pursuer = dict(sections['pursuer'])
    pursuer['gamma'] *= 1.1
    other = compare(run, replay(run, Replayable.of_sections({**sections, 'pursuer': pursuer})))
    run.events = []
    blind = compare(run, replay(run, Replayable.of_sections(sections)))
    return same, other, blind


def _real_time_trio(tmp_path, offset, args=(), ranges=400, on_range=None):
    """Record a real-time trio of paper_maneuver.yaml until ``ranges`` ranges were heard."""
    from sensor_msgs.msg import Range
    domain = isolate_dds(offset)
    bag = tmp_path / 'rt'
    proc = subprocess.Popen(
        [str(executable('trio')), '--record', str(bag), '--ros-args',
         '--params-file', str(CONFIG / 'paper_maneuver.yaml'), *args],
        env=node_env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peer = DdsPeer('counter', domain)
    heard = []
    peer.node.create_subscription(Range, 'range', heard.append, 100)
    try:
        while len(heard) < ranges and proc.poll() is None:
            peer.executor.spin_once(timeout_sec=0.1)
            if on_range is not None:
                on_range(peer.node, len(heard))
        assert proc.poll() is None, proc.stderr.read()[-2000:]
    finally:
        peer.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err[-2000:]
    return bag


def _assert_exact(same, other):
    assert same.ok and same.source == 'recorded events', same.as_dict()
    assert same.compared >= 100 and same.unreplayed == same.new == 0, same.as_dict()
    assert not other.ok, other.as_dict()


def test_a_real_time_trio_recording_regresses_exactly(tmp_path):
    bag = _real_time_trio(tmp_path, 28)
    same, other, blind = _verdicts(bag, CONFIG / 'paper_maneuver.yaml')
    _assert_exact(same, other)
    assert 'real time: approximate' in blind.source      # without the events it says so


def test_a_real_time_trio_at_a_fixed_control_rate_regresses_exactly(tmp_path):
    bag = _real_time_trio(tmp_path, 29, ['-p', 'control_rate:=25.0'])
    same, other, _ = _verdicts(bag, CONFIG / 'paper_maneuver.yaml',
                               {'pursuer': {'control_rate': 25.0}})
    _assert_exact(same, other)
    # the file alone (no control rate): the replay commands at every reading, and says why
    run = read_run(bag)
    plain = compare(run, replay(run, Replayable.of_sections(
        load_params_file(CONFIG / 'paper_maneuver.yaml'))))
    assert not plain.ok and plain.new > 0
    assert any('control_rate (25.0, here 0.0)' in note for note in plain.notes)


def test_a_gain_set_at_run_time_replays_as_it_was_set(tmp_path):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    state = {}

    def set_gamma(node, heard):
        if heard >= 200 and 'future' not in state:
            client = node.create_client(SetParameters, '/pursuer/set_parameters')
            assert client.wait_for_service(timeout_sec=30.0)
            state['future'] = client.call_async(SetParameters.Request(
                parameters=[Parameter('gamma', value=0.45).to_parameter_msg()]))
    bag = _real_time_trio(tmp_path, 31, ranges=500, on_range=set_gamma)
    assert state['future'].done() and state['future'].result().results[0].successful
    run = read_run(bag)
    assert sum('"reconfigure",{"gamma":0.45}' in text for _, text in run.events) == 1
    same, other, _ = _verdicts(bag, CONFIG / 'paper_maneuver.yaml')
    _assert_exact(same, other)


def test_a_lockstep_trio_with_odometry_as_ego_motion_regresses_exactly(tmp_path):
    bag = tmp_path / 'lagged'
    run = subprocess.run([str(executable('trio')), '--record', str(bag), '--ros-args',
                          '--params-file', str(CONFIG / 'lagged_uwb.yaml'),
                          '-p', 'use_sim_time:=true', '-p', 'duration:=30.0'],
                         env=node_env(isolate_dds(32)), capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    same, other, blind = _verdicts(bag, CONFIG / 'lagged_uwb.yaml')
    _assert_exact(same, other)
    assert same.compared + same.tail == len(read_run(bag).ranges) and same.tail <= 3
    # the default topics hold no wheel odometry: without the events the replay is blind
    assert not blind.ok and 'simulated time' in blind.source


def test_the_bag_sim_launch_records_regresses_exactly_under_the_real_launch(
        tmp_path, launch_pythonpath):
    env = node_env(isolate_dds(33))
    env['PYTHONPATH'] = ':'.join(p for p in (launch_pythonpath, env['PYTHONPATH']) if p)
    out = subprocess.run([sys.executable, '-c', LAUNCH, 'record:=run1'], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    same, other, blind = _verdicts(tmp_path / 'run1', CONFIG / 'paper_maneuver.yaml')
    _assert_exact(same, other)
    run = read_run(tmp_path / 'run1')
    assert len(run.ranges) == 7501 and same.tail <= 3
    # a command for every range, and beyond them only stops: the watchdog's, when the
    # launch ends the nodes more than range_timeout after the plant (seen in CI: one)
    stops = sum(output.speed == 0.0 for _, _, output in replay(
        run, Replayable.of_sections(load_params_file(CONFIG / 'paper_maneuver.yaml'))).decisions)
    assert same.compared + same.tail == len(run.ranges) + stops and stops <= 2
    # the same bag without the events: no false alarm (arrival at the stamps)
    assert blind.ok and 'simulated time' in blind.source, blind.as_dict()


def test_lockstep_with_a_fixed_control_rate_is_refused_at_start_in_one_line():
    # it held the simulated clock for ever ("waiting for cmd_vel" every 2 s)
    run = subprocess.run([str(executable('trio')), '--ros-args',
                          '--params-file', str(CONFIG / 'paper_maneuver.yaml'),
                          '-p', 'use_sim_time:=true', '-p', 'control_rate:=25.0'],
                         env=node_env(isolate_dds(33)), capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and 'set control_rate: 0 for simulated time' in lines[0], lines
