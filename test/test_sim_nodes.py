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

"""target_sim and plant on real rclpy, in process: topics, parameters, real-time stepping."""

import math

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import pytest
from rangeguide_ros.core.kinematics import UnicycleState
from rangeguide_ros.nodes.messages import odometry, seconds_to_stamp, state_from_odometry
from rangeguide_ros.nodes.plant import PlantNode
from rangeguide_ros.nodes.target_sim import AHEAD_TOPIC, TargetSimNode
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Range

GRAPH_OFFSET = 2    # ros_graph's DDS domain offset


@pytest.fixture
def graph(ros_graph):
    """Return the shared in-process graph."""
    return ros_graph


def test_odometry_round_trip():
    s = UnicycleState(1.5, -2.0, 2.9, 0.3)
    back = state_from_odometry(odometry(s, 0.1, seconds_to_stamp(12.34), 'odom', 'b'))
    assert (back.x, back.y, back.v) == (1.5, -2.0, 0.3)
    assert back.theta == pytest.approx(2.9)
    stamp = seconds_to_stamp(0.9999999999)
    assert (stamp.sec, stamp.nanosec) == (1, 0)


def test_target_sim_publishes_its_model_in_real_time(graph):
    make, probe, spin_until = graph
    got = []
    probe.create_subscription(Odometry, 'target/odom', got.append, 10)
    make(TargetSimNode, [Parameter('model', value='straight'),
                         Parameter('initial_speed', value=0.15),
                         Parameter('publish_rate', value=100.0)])
    assert spin_until(lambda: len(got) >= 20)
    xs = [m.pose.pose.position.x for m in got]
    assert xs[-1] < xs[0] < -11.9               # heading pi from x = -12: moving to -x
    assert all(m.twist.twist.linear.x <= 0.15 for m in got)


def test_plant_integrates_commands_and_publishes_range(graph):
    make, probe, spin_until = graph
    ranges, odoms = [], []
    probe.create_subscription(Range, 'range', ranges.append, qos_profile_sensor_data)
    probe.create_subscription(Odometry, 'pursuer/odom', odoms.append, 10)
    cmd = probe.create_publisher(Twist, 'cmd_vel', 10)
    target = probe.create_publisher(Odometry, 'target/odom', 10)
    plant = make(PlantNode, [Parameter('sensor.noise_std', value=0.05)])
    assert spin_until(lambda: cmd.get_subscription_count() and target.get_subscription_count())
    target.publish(odometry(UnicycleState(-3.0, 4.0, 0.0), 0.0, seconds_to_stamp(0), 'odom',
                            't'))
    twist = Twist()
    twist.linear.x, twist.angular.z = 9.0, 0.0      # saturated to 0.5 m/s
    cmd.publish(twist)
    assert spin_until(lambda: len(ranges) >= 25)
    r = ranges[-1]
    assert r.variance == pytest.approx(0.0025, rel=1e-6)
    assert r.min_range == pytest.approx(0.05, rel=1e-6)
    assert math.isfinite(r.range) and 4.0 < r.range < 7.0
    assert max(m.twist.twist.linear.x for m in odoms) == 0.5
    assert not plant.lockstep


@pytest.mark.parametrize('cls', [PlantNode, TargetSimNode])
def test_parameters_are_refused_at_run_time_with_reason(graph, cls):
    make, _, _ = graph
    node = make(cls)
    result = node.set_parameters([Parameter('initial_x', value=3.0)])[0]
    assert not result.successful and 'read-only' in result.reason
    assert node.describe_parameter('initial_x').read_only
    assert node.get_parameter('initial_x').value != 3.0


@pytest.mark.parametrize('cls,name,value', [
    (PlantNode, 'sensor.rate', -5.0), (PlantNode, 'sensor.dropout_probability', 1.5),
    (TargetSimNode, 'model', 'teleport'), (TargetSimNode, 'max_speed', math.nan),
])
def test_bad_start_up_values_are_refused(graph, cls, name, value):
    make, _, _ = graph
    with pytest.raises(Exception, match=name.split('.')[-1]):
        make(cls, [Parameter(name, value=value)])


def test_in_lockstep_plant_and_target_sim_set_their_clocks_instead_of_hearing_clock(graph):
    make, probe, spin_until = graph
    answers = []
    probe.create_subscription(Odometry, AHEAD_TOPIC, answers.append, 10)
    pursuer = probe.create_publisher(Odometry, 'pursuer/odom', 10)
    sim = [Parameter('use_sim_time', value=True)]
    target = make(TargetSimNode, sim)
    plant = make(PlantNode, sim)
    assert target.lockstep and plant.lockstep
    for node in (target, plant):       # one delivery per step fewer for each
        assert '/clock' not in {s.topic_name for s in node.subscriptions}
    # the plant hears the target on the lockstep topic alone: one delivery a step
    assert '/target/odom' not in {s.topic_name for s in plant.subscriptions}
    assert spin_until(lambda: pursuer.get_subscription_count() > 0)
    pursuer.publish(odometry(UnicycleState(0.0, 0.0, 0.0), 0.0, seconds_to_stamp(3.5),
                             'world', 'b'))
    assert spin_until(lambda: len(answers) == 1)
    assert (answers[0].header.stamp.sec, answers[0].header.stamp.nanosec) == (3, 500_000_000)
    assert target.get_clock().now().nanoseconds == 3_500_000_000   # the step's time


def test_in_lockstep_target_sim_sends_its_next_state_a_step_ahead(graph):
    make, probe, spin_until = graph
    now, ahead = [], []
    probe.create_subscription(Odometry, 'target/odom', now.append, 10)
    probe.create_subscription(Odometry, AHEAD_TOPIC, ahead.append, 10)
    pursuer = probe.create_publisher(Odometry, 'pursuer/odom', 10)
    make(TargetSimNode, [Parameter('use_sim_time', value=True),
                         Parameter('model', value='sinusoidal')])
    assert spin_until(lambda: pursuer.get_subscription_count() > 0)
    stamps = [0.0, 0.02, 0.04, 0.06, 0.09]   # steps of 20 ms, as the plant sends them ...
    for k, t in enumerate(stamps):          # ... then one it could not foresee
        pursuer.publish(odometry(UnicycleState(0.0, 0.0, 0.0), 0.0, seconds_to_stamp(t),
                                 'world', 'b'))
        assert spin_until(lambda: len(now) == k + 1)
    assert spin_until(lambda: len(ahead) == 7)
    # a step's own state where none was foreseen (the first two: the interval is not known
    # before), else only the next step's; the 90 ms step was not foreseen: its own follows
    assert [(m.header.stamp.sec, m.header.stamp.nanosec // 10 ** 6) for m in ahead] == [
        (0, 0), (0, 20), (0, 40), (0, 60), (0, 80), (0, 90), (0, 120)]
    # ... with the very pose target/odom then reports for it
    for early, late in zip(ahead[2:4], now[2:4]):
        assert early.header.stamp == late.header.stamp
        assert early.pose.pose == late.pose.pose
