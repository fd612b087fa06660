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

"""The recorder executable: complete bag on SIGINT, repairable after kill -9, cross-read."""

from pathlib import Path
import signal
import subprocess
import time

from conftest import DdsPeer, executable, isolate_dds, node_env, ROOT
from geometry_msgs.msg import Vector3Stamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
from rangeguide_ros.bag.repair import repair_bag
from rangeguide_ros.bag.storage import read_bag
from rangeguide_ros.core.errors import UserError
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Range
import yaml

pytestmark = pytest.mark.slow  # recorder processes

EXE = executable('')
RATE = 50.0


def _record(tmp_path: Path, offset: int, seconds: float, stop):
    """Publish /range (best effort) and /guidance/state at RATE into a recorder process."""
    domain = isolate_dds(offset)
    bag = tmp_path / 'bag'
    peer = DdsPeer('source', domain)
    node = peer.node
    pub_r = node.create_publisher(Range, 'range', qos_profile_sensor_data)
    pub_s = node.create_publisher(Vector3Stamped, 'guidance/state', 10)
    proc = subprocess.Popen([str(EXE / 'recorder'), '--ros-args', '-p', f'path:={bag}', '-p',
                             'topics:=[range, guidance/state]'], env=node_env(domain),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        while (pub_r.get_subscription_count() < 1 or pub_s.get_subscription_count() < 1) \
                and time.monotonic() < deadline:
            time.sleep(0.05)
        assert pub_r.get_subscription_count() == 1, 'recorder never subscribed'
        time.sleep(0.3)
        sent = 0
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            msg = Range(range=float(sent), min_range=0.0, max_range=1e3)
            msg.header.stamp.sec = sent
            pub_r.publish(msg)
            pub_s.publish(Vector3Stamped())
            sent += 1
            time.sleep(1.0 / RATE)
        time.sleep(0.05)
        stop(proc)
        out, err = proc.communicate(timeout=10)
        return bag, sent, proc.returncode, err
    finally:
        if proc.poll() is None:
            proc.kill()
        peer.close()


def test_sigint_finishes_a_complete_bag_that_independent_readers_agree_on(tmp_path):
    bag, sent, code, err = _record(tmp_path, 20, 2.0, lambda p: p.send_signal(signal.SIGINT))
    assert code == 0 and 'Traceback' not in err
    assert f'/range: received {sent}, written {sent}' in err
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    assert counts == {'/range': sent, '/guidance/state': sent}
    qos = {e['topic_metadata']['name']: e['topic_metadata']['offered_qos_profiles'][0]
           for e in info['topics_with_message_count']}
    assert qos['/range']['reliability'] == 'best_effort'
    assert qos['/guidance/state']['reliability'] == 'reliable'
    # independent reader: mcap's own reader with the ROS 2 decoder
    with open(bag / info['relative_file_paths'][0], 'rb') as f:
        values = [m.range for _, _, _, m in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=['/range'])]
    assert values == [float(k) for k in range(sent)]
    # and our reader, in log-time order
    ours = [t for t, *_ in read_bag(bag)]
    assert len(ours) == 2 * sent


def test_kill_9_loses_at_most_the_last_second_and_repair_restores_the_bag(tmp_path, capsys):
    bag, sent, code, err = _record(tmp_path, 21, 4.0, lambda p: p.send_signal(signal.SIGKILL))
    assert code == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    report = repair_bag(bag)
    kept = report.messages['/range']
    lost = sent - kept
    with capsys.disabled():
        print(f'\nkill -9: published {sent} ranges, repair kept {kept}, lost {lost} '
              f'(stopped by {report.stopped_by})')
    assert 0 <= lost <= RATE * 1.0 + 5       # one flush period (1 s) plus in-flight
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == report.total
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        values = [m.range for _, _, _, m in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=['/range'])]
    assert values == [float(k) for k in range(kept)]       # a prefix: nothing reordered


def test_repair_refuses_a_file_without_records(tmp_path):
    bag = tmp_path / 'empty'
    bag.mkdir()
    (bag / 'empty_0.mcap').write_bytes(b'\x89MCAP0\r\n')
    with pytest.raises(UserError, match='nothing to repair'):
        repair_bag(bag)


def test_the_sim_launch_pieces_record_every_message_from_the_first_step(tmp_path):
    """
    Run the four processes sim.launch.py starts, the recorder last; then the launch's end.

    The plant (``wait_for_recorder``, as the launch sets it with ``record:=``) holds its
    clock until the recorder has subscribed every topic of the params file's recorder
    section; when the plant exits, the others get SIGINT (what the launch's Shutdown does)
    and exit 0, with no FATAL line or traceback.
    """
    domain = isolate_dds(22)
    params = ROOT / 'config' / 'paper_maneuver.yaml'
    duration, rate = 10.0, 50.0
    bag = tmp_path / 'run1'
    common = ['--params-file', str(params), '-p', 'use_sim_time:=true']
    commands = {
        'pursuer': ['--ros-args', *common, '-r', 'odom:=pursuer/wheel_odom'],
        'target_sim': ['--ros-args', *common],
        'plant': ['--ros-args', *common, '-p', 'wait_for_recorder:=true',
                  '-p', f'duration:={duration}'],
    }
    procs = {name: subprocess.Popen([str(EXE / name), *args], env=node_env(domain),
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for name, args in commands.items()}
    try:
        time.sleep(2.0)       # the plant is up and must wait: the recorder comes last
        assert procs['plant'].poll() is None
        procs['recorder'] = subprocess.Popen(
            [str(EXE / 'recorder'), '--ros-args', *common, '-p', f'path:={bag}'],
            env=node_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert procs['plant'].wait(timeout=300) == 0
        for name in ('pursuer', 'target_sim', 'recorder'):
            procs[name].send_signal(signal.SIGINT)
        outputs = {name: p.communicate(timeout=60)[0] for name, p in procs.items()}
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    for name, p in procs.items():
        assert p.returncode == 0, (name, outputs[name][-2000:])
        assert 'FATAL' not in outputs[name] and 'Traceback' not in outputs[name], outputs[name]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    wanted = yaml.safe_load(params.read_text())['/**/recorder']['ros__parameters']['topics']
    assert sorted(counts) == sorted('/' + t for t in wanted)
    steps = round(duration * rate) + 1
    for topic in ('/range', '/truth', '/guidance/command', '/guidance/state', '/pursuer/odom',
                  '/target/odom'):
        assert counts[topic] == steps, (topic, counts)
    assert counts['/markers'] == round(duration / 1.0) + 1     # markers.period 1 s


def test_a_topic_of_a_type_nobody_can_describe_is_skipped_with_one_warning(ros_graph, tmp_path):
    # one recorded topic of a type the bag library lacks ended the whole recording (#29)
    from rangeguide_ros.nodes.recorder import RecorderNode
    from rclpy.parameter import Parameter
    make, probe, spin_until = ros_graph
    pub = probe.create_publisher(Range, 'range', 10)
    node = make(RecorderNode, [Parameter('path', value=str(tmp_path / 'bag')),
                               Parameter('topics', value=['range', 'weird'])])
    real_types = node.get_topic_names_and_types
    real_infos = node.get_publishers_info_by_topic
    weird = ('/weird', ['no_such_pkg/msg/Thing'])
    node.get_topic_names_and_types = lambda: real_types() + [weird]
    node.get_publishers_info_by_topic = (
        lambda topic: real_infos('/range') if topic == '/weird' else real_infos(topic))
    warnings = []
    log = node.get_logger()
    node.get_logger = lambda: type('Log', (), {
        'warning': lambda _, text: warnings.append(text), 'info': log.info,
        'error': log.error})()
    assert spin_until(lambda: node.skipped and node.counts().get('/range') is not None)
    for k in range(5):
        pub.publish(Range(range=float(k), max_range=10.0))
    assert spin_until(lambda: node.counts()['/range'] == (5, 5))
    assert node.skipped == {'/weird': 'no_such_pkg/msg/Thing'} and node.failure is None
    assert len([w for w in warnings if '/weird' in w]) == 1
    node.on_exit()
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    names = [e['topic_metadata']['name']
             for e in info['rosbag2_bagfile_information']['topics_with_message_count']]
    assert names == ['/range']
