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
On a robot: the robot config over DDS, frames by REP 105 under a namespace, the layout.

The robot-config and frames cases start node processes (``slow``); the layout
test reads the committed reference bags.
"""

import json
import signal
import subprocess
import time

from conftest import CONFIG, DdsPeer, executable, isolate_dds, node_env, package_prefix, ROOT
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
import pytest
from rangeguide_ros.bag.storage import deserialize, read_bag, read_topics
from rangeguide_ros.nodes.guidance_outputs import PUBLISHED
from rangeguide_ros.nodes.messages import frame, seconds_to_stamp
from rangeguide_ros.tools.layout import robot_layout
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Range
from visualization_msgs.msg import MarkerArray

DEEP = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
LAYOUT = ROOT / 'foxglove' / 'layout.json'
BAGS = ['paper_steady', 'paper_maneuver', 'noisy_uwb']


def _stop(proc):
    proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=15)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()[1]


def test_frame_names_resolve_like_topic_names():
    assert frame('/r1', 'pursuer/base_link') == 'r1/pursuer/base_link'
    assert frame('/', 'base_link') == 'base_link'
    assert frame('/a/b', '/world') == 'world'
    assert frame('/r1', '') == ''


@pytest.mark.slow
def test_the_robot_config_follows_a_best_effort_driver_with_twist_stamped():
    domain = isolate_dds(35)
    proc = subprocess.Popen([str(executable('pursuer')), '--ros-args', '--params-file',
                             str(CONFIG / 'robot.yaml'), '-r', '__ns:=/robot1'],
                            env=node_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    peer = DdsPeer('probe', domain)
    node, ex = peer.node, peer.executor
    got = []
    node.create_subscription(TwistStamped, '/robot1/cmd_vel', got.append, DEEP)
    pub = node.create_publisher(Range, '/robot1/range', qos_profile_sensor_data)
    try:
        deadline = time.monotonic() + 60
        while (pub.get_subscription_count() < 1
               or node.count_publishers('/robot1/cmd_vel') < 1) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        wall = time.time()
        for k in range(40):
            msg = Range(range=5.0, min_range=0.1, max_range=50.0, variance=0.01)
            msg.header.stamp = seconds_to_stamp(wall + 0.05 * k)
            pub.publish(msg)
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.01)
        deadline = time.monotonic() + 30      # the answers, not a fixed drain
        while sum(m.twist.linear.x == 0.3 for m in got) < 10 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
    finally:
        err = _stop(proc)
        peer.close()
    moving = [m for m in got if m.twist.linear.x == 0.3]
    assert len(moving) >= 10, err[-2000:]
    assert all(m.header.frame_id == 'robot1/base_link' for m in got)
    assert 'Traceback' not in err and 'has no parameter' not in err


@pytest.mark.slow
def test_every_frame_of_a_namespaced_simulation_carries_the_namespace():
    domain = isolate_dds(34)
    proc = subprocess.Popen([str(executable('trio')), '--ros-args', '--params-file',
                             str(CONFIG / 'paper_maneuver.yaml'), '-r', '__ns:=/r1'],
                            env=node_env(domain),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peer = DdsPeer('probe', domain)
    node, ex = peer.node, peer.executor
    frames = {}

    def keep(topic, fields):
        def on_msg(msg):
            for field in fields:
                value = msg
                for part in field.split('.'):
                    value = getattr(value, part)
                frames.setdefault((topic, field), set()).add(value)
        return on_msg
    for topic, cls, fields in (
            ('range', Range, ['header.frame_id']),
            ('pursuer/odom', Odometry, ['header.frame_id', 'child_frame_id']),
            ('pursuer/wheel_odom', Odometry, ['header.frame_id', 'child_frame_id']),
            ('target/odom', Odometry, ['header.frame_id', 'child_frame_id']),
            ('target/wheel_odom', Odometry, ['header.frame_id', 'child_frame_id']),
            ('truth', Vector3Stamped, ['header.frame_id']),
            ('pursuer/pose', PoseStamped, ['header.frame_id']),
            ('target/pose', PoseStamped, ['header.frame_id']),
            ('guidance/command', TwistStamped, ['header.frame_id']),
            ('guidance/target_estimate', PointStamped, ['header.frame_id'])):
        node.create_subscription(cls, f'/r1/{topic}', keep(topic, fields), DEEP)
    markers = []
    node.create_subscription(MarkerArray, '/r1/markers', markers.append, DEEP)
    try:
        # real time: the trio runs until stopped; wait for what is counted (every frame
        # field and a marker), with a generous deadline for a busy machine
        end = time.monotonic() + 90.0
        while time.monotonic() < end and (len(frames) < 14 or not markers):
            ex.spin_once(timeout_sec=0.02)
    finally:
        err = _stop(proc)
        peer.close()
    seen = sorted({t for t, _ in frames})
    assert len(frames) == 14, ' '.join(seen) + err[-500:]
    for (topic, field), names in frames.items():
        for name in names:
            if name == 'world':                # the one frame both robots share (REP 105)
                assert field == 'header.frame_id'
                assert topic in ('pursuer/odom', 'target/odom', 'truth', 'pursuer/pose',
                                 'target/pose')
            else:
                assert name.startswith('r1/'), (topic, field, name)
    assert frames[('pursuer/wheel_odom', 'header.frame_id')] == {'r1/pursuer/odom'}
    # one tree: every child frame the odometries name has one parent
    parents = {}
    for topic in ('pursuer/odom', 'pursuer/wheel_odom', 'target/odom', 'target/wheel_odom'):
        for child in frames[(topic, 'child_frame_id')]:
            parents.setdefault(child, set()).update(frames[(topic, 'header.frame_id')])
    assert all(len(p) == 1 for p in parents.values()), parents
    assert parents['r1/pursuer/base_link_truth'] == {'world'}
    assert parents['r1/pursuer/base_link'] == {'r1/pursuer/odom'}
    assert frames[('guidance/target_estimate', 'header.frame_id')] == {'r1/pursuer/base_link'}
    assert markers and {m.header.frame_id for m in markers[-1].markers} == {'world'}
    assert frames[('pursuer/pose', 'header.frame_id')] == {'world'}
    assert frames[('target/pose', 'header.frame_id')] == {'world'}
    assert {m.ns for m in markers[-1].markers} == {'robots', 'd0'}


def _paths(layout):
    """Every (topic, field path) the layout names: plots and the 3D panel's topics."""
    out = set()
    for key, config in layout['configById'].items():
        for path in config.get('paths', []):
            topic, _, field = path['value'].partition('.')
            out.add((topic, field))
        for topic in config.get('topics', {}):
            out.add((topic, ''))
    return out


def _check_titles(layout):
    # Foxglove reads a panel's title from foxglovePanelTitle (not 'title'), Lichtblick from
    # lichtblickPanelTitle: it showed "Plot" and "3D" (#42)
    for key, config in layout['configById'].items():
        assert config.get('foxglovePanelTitle') and 'title' not in config, key
        assert config.get('lichtblickPanelTitle') == config['foxglovePanelTitle'], key


def _field(msg, field):
    for part in filter(None, field.split('.')):
        msg = getattr(msg, part)
    return msg


def test_the_layout_is_installed_and_names_only_what_the_bags_hold():
    installed = package_prefix() / 'share' / 'rangeguide_ros' / 'foxglove'
    for name in ('layout.json', 'robot_layout.json'):
        assert (installed / name).read_text() == (ROOT / 'foxglove' / name).read_text()
    layout = json.loads(LAYOUT.read_text())
    panels = {key.split('!')[0] for key in layout['configById']}
    assert panels == {'3D', 'Plot'}
    _check_titles(layout)
    # the 3D panel draws both robots' poses (nav_msgs/Odometry is not drawable) and the
    # markers (the d0 circle)
    assert set(layout['configById']['3D!scene']['topics']) == {
        '/markers', '/pursuer/pose', '/target/pose'}
    paths = _paths(layout)
    for name in BAGS:
        bag = ROOT / 'bags' / name
        topics = read_topics(bag)
        assert {'/markers', '/pursuer/pose', '/target/pose'} <= set(topics)   # robots + d0
        first, poses, truths = {}, {}, {}
        wanted = sorted({t for t, _ in paths} | {'/pursuer/odom', '/target/odom'})
        for topic, msgtype, _, data in read_bag(bag, wanted):
            msg = deserialize(data, msgtype)
            first.setdefault(topic, msg)
            if topic in ('/pursuer/pose', '/target/pose', '/pursuer/odom', '/target/odom'):
                stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
                pose = msg.pose.pose if topic.endswith('odom') else msg.pose
                poses.setdefault(topic, {})[stamp] = (pose.position.x, pose.position.y)
            elif topic == '/truth':
                truths[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
        for topic, field in paths:
            assert topic in first, (name, topic)
            if field:
                assert isinstance(_field(first[topic], field), float), (name, topic, field)
        # the robots are drawn at the step rate: a pose at every step the truth is sent,
        # where the ground-truth odometry of that step puts each robot
        for robot in ('pursuer', 'target'):
            drawn = poses[f'/{robot}/pose']
            assert set(drawn) == set(truths), (name, robot)
            odom = poses[f'/{robot}/odom']
            assert all(drawn[k] == odom[k] for k in drawn if k in odom), (name, robot)
            assert sum(k in odom for k in drawn) >= 0.99 * len(drawn), (name, robot)
        # the poses and the events made the bags larger: each stays under 3 MB
        assert sum(p.stat().st_size for p in bag.iterdir()) < 3_000_000


def test_the_robot_layout_names_what_a_namespaced_pursuer_publishes():
    types = {'range': Range, 'guidance/state': Vector3Stamped,
             'guidance/command': TwistStamped}
    assert set(types) - {'range'} <= set(PUBLISHED)
    for ns, prefix in (('', '/'), ('robot1', '/robot1/'), ('/a/b/', '/a/b/')):
        layout = robot_layout(ns)
        _check_titles(layout)
        assert {key.split('!')[0] for key in layout['configById']} == {'Plot'}
        for topic, field in _paths(layout):
            assert topic.startswith(prefix), (ns, topic)
            relative = topic[len(prefix):]
            assert relative in types, (ns, topic)      # no truth, no target pose
            assert isinstance(_field(types[relative](), field), float), (topic, field)


def test_layout_writes_the_file_it_is_given_and_refuses_a_bad_namespace(tmp_path):
    out = tmp_path / 'robot1.json'
    env = node_env('0')         # no DDS: the tool only writes a file
    run = subprocess.run([str(executable('layout')), '--robot', '--namespace', 'robot1',
                          '--out-file', str(out)], env=env, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    assert '/robot1/guidance/state.vector.x' in out.read_text()
    bad = subprocess.run([str(executable('layout')), '--robot', '--namespace', 'ro bot',
                          '--out-file', str(tmp_path / 'x.json')],
                         env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1, bad.stderr
    assert 'not a ROS namespace' in bad.stderr and not (tmp_path / 'x.json').exists()
