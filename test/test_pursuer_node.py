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

"""The pursuer node on real rclpy, in process: topics, parameters, run-time changes."""

import math
import os
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.nodes.messages import stamp_to_seconds
from rangeguide_ros.nodes.pursuer import PursuerNode
from rclpy.parameter import Parameter
from sensor_msgs.msg import Range

GRAPH_OFFSET = 1    # ros_graph's DDS domain offset


@pytest.fixture
def graph(ros_graph):
    """ros_graph whose make() builds pursuers (a long range_timeout keeps watchdog stops out)."""
    make_node, probe, spin_until = ros_graph

    def make(overrides=(), timeout=60.0):
        return make_node(PursuerNode, [Parameter('range_timeout', value=timeout), *overrides])
    return make, probe, spin_until


def _range(t, value, min_range=0.05, max_range=100.0):
    msg = Range(range=float(value), min_range=min_range, max_range=max_range)
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    return msg


def _connect(make, probe, spin_until, overrides=(), cmd_type=Twist):
    node = make(overrides)
    got = []
    probe.create_subscription(cmd_type, 'cmd_vel', got.append, 10)
    pub = probe.create_publisher(Range, 'range', 10)
    assert spin_until(lambda: pub.get_subscription_count() > 0 and
                      node.count_subscribers('cmd_vel') > 0)
    return node, pub, got


def test_subscribes_to_range_only(graph):
    make, probe, spin_until = graph
    node = make()
    spin_until(lambda: False, limit=5)
    subs = {name for name, _ in node.get_subscriber_names_and_types_by_node('pursuer', '/')}
    assert subs == {'/range'}
    pubs = dict(node.get_publisher_names_and_types_by_node('pursuer', '/'))
    assert pubs['/cmd_vel'] == ['geometry_msgs/msg/Twist']
    assert pubs['/guidance/state'] == ['geometry_msgs/msg/Vector3Stamped']
    assert '/diagnostics' in pubs


def test_with_odometry_it_subscribes_its_own_odom_and_takes_the_turn_rate(graph):
    make, probe, spin_until = graph
    node = make([Parameter('ego_motion', value='odometry')])
    pub = probe.create_publisher(Odometry, 'odom', 10)
    spin_until(lambda: pub.get_subscription_count() > 0)

    def subs():
        return {name for name, _ in node.get_subscriber_names_and_types_by_node('pursuer', '/')}
    # the graph's view of a node lags its matched subscriptions under load: wait for it
    assert spin_until(lambda: subs() == {'/range', '/odom'}, limit=1500), subs()
    msg = Odometry()
    msg.header.stamp.sec = 3
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.5, 0.8
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(0.25), math.cos(0.25)
    pub.publish(msg)
    assert spin_until(lambda: node.machine.odometry_received == 1)
    ego = node.machine.controller.estimator.ego_motion
    assert ego.has_odometry
    pose = ego.at(3.0)
    assert (pose.v, pose.w) == (0.5, 0.8) and pose.theta == pytest.approx(0.5)


def test_one_command_per_range_message_following_the_law(graph):
    make, probe, spin_until = graph
    # two readings 20 ms apart: the finite difference gives d' exactly
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('estimator', value='finite_difference')])
    states = []
    probe.create_subscription(Vector3Stamped, 'guidance/state', states.append, 10)
    # d = 12 m far outside the band, d' = 0: sigma = +v* > 0 -> u = +umax
    pub.publish(_range(1.0, 12.0))
    assert spin_until(lambda: len(got) == 1)
    assert got[0].linear.x == 0.5 and got[0].angular.z == 1.0
    # closing faster than v*: d' = -0.5 m/s -> sigma < 0 -> u = -umax
    pub.publish(_range(1.02, 11.99))
    assert spin_until(lambda: len(got) == 2 and len(states) == 2)
    assert got[1].angular.z == -1.0
    assert states[1].vector.x == pytest.approx(11.99, abs=0.01)
    assert states[1].vector.z < 0


def test_rejected_readings_hold_the_command(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until)
    readings = [(1.0, 12.0)] + [(2.0 + k, v) for k, v in
                                enumerate([math.nan, math.inf, -math.inf, 200.0, 0.01])]
    readings.append((0.5, 3.0))      # older than the last accepted stamp
    for n, (t, value) in enumerate(readings, start=1):
        pub.publish(_range(t, value))
        assert spin_until(lambda: len(got) == n)
    assert all(m.angular.z == 1.0 and math.isfinite(m.linear.x) for m in got)
    c = node.machine.controller
    assert c.accepted == 1 and sum(c.rejected.values()) == 6


def test_stamped_output(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('cmd_vel_stamped', value=True)], TwistStamped)
    pub.publish(_range(3.5, 12.0))
    assert spin_until(lambda: len(got) == 1)
    assert got[0].header.stamp.sec == 3 and got[0].header.stamp.nanosec == 500000000
    assert got[0].twist.angular.z == 1.0


def test_parameters_have_descriptors_and_ranges(graph):
    make, _, _ = graph
    node = make()
    desc = node.describe_parameter('gamma')
    assert '1/s' in desc.description
    assert desc.floating_point_range[0].from_value > 0.0
    assert 'kalman_cv' in node.describe_parameter('estimator').additional_constraints


@pytest.mark.parametrize('name,value,reason', [
    ('gamma', -0.3, ''),            # refused by the declared range
    ('gamma', math.nan, ''),
    ('estimator', 'magic', 'must be one of'),
    ('d0', 0.0, ''),
    ('cmd_vel_stamped', True, 'read-only'),
])
def test_invalid_values_are_refused_and_config_kept(graph, name, value, reason):
    make, _, _ = graph
    node = make()
    before = node.get_parameter(name).value
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful
    assert reason in result.reason
    assert node.get_parameter(name).value == before
    assert node.machine.controller.law.gamma == 0.3


def test_run_time_change_takes_effect_on_next_message(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until)
    pub.publish(_range(1.0, 2.0))
    assert spin_until(lambda: len(got) == 1)
    assert got[0].angular.z == 0.0                   # on d0, d' = 0: sigma = 0
    assert node.set_parameters([Parameter('d0', value=3.0)])[0].successful
    pub.publish(_range(1.02, 2.0))                   # now 1 m too close: u = -umax
    assert spin_until(lambda: len(got) == 2)
    assert got[1].angular.z == -1.0
    assert node.set_parameters([Parameter('estimator', value='levant')])[0].successful
    assert node.machine.controller.estimator.name == 'levant'
    assert node.set_parameters([Parameter('speed', value=0.3)])[0].successful
    pub.publish(_range(1.04, 2.0))
    assert spin_until(lambda: len(got) == 3)
    assert got[2].linear.x == 0.3


def test_a_run_time_calibration_applies_to_the_next_reading(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until)
    pub.publish(_range(1.0, 2.0))
    assert spin_until(lambda: len(got) == 1)
    assert got[0].angular.z == 0.0                   # on d0
    assert node.set_parameters([Parameter('range_offset', value=0.5)])[0].successful
    pub.publish(_range(1.02, 2.0))                   # calibrated: 1.5 m, 0.5 m too close
    assert spin_until(lambda: len(got) == 2)
    assert got[1].angular.z == -1.0
    assert node.machine.step.controller.estimator.last_time == 1.02


def test_bad_start_up_parameter_is_refused(graph):
    make, _, _ = graph
    with pytest.raises(UserError, match='estimator must be one of'):
        make([Parameter('estimator', value='magic')])


def test_checker_runs_on_start_and_on_change_and_reports_in_diagnostics(graph):
    make, probe, spin_until = graph
    diags = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
    node = make()          # defaults: Table I manoeuvring bounds, d0 = 2 m: (5) fails
    assert not node.machine.theory.holds
    assert spin_until(lambda: len(diags) >= 1, limit=150)
    status = diags[-1].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert "the paper's conditions fail" in status.message
    assert float(values['margin (5)']) < 0
    assert node.set_parameters([Parameter('d0', value=7.0)])[0].successful
    assert node.machine.theory.holds and node.machine.theory.theorem == 'Theorem 3.1'


def test_watchdog_stops_the_robot_on_silence_and_resumes_cleanly(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('range_timeout', value=0.3)], Twist)
    states = []
    probe.create_subscription(Vector3Stamped, 'guidance/state', states.append, 10)
    for k in range(3):
        pub.publish(_range(1.0 + 0.05 * k, 12.0 - 0.01 * k))
        assert spin_until(lambda: len(got) == k + 1)
    assert got[-1].linear.x == 0.5
    assert spin_until(lambda: node.machine.timed_out, limit=100)        # silence > 0.3 s
    n = len(got)
    assert spin_until(lambda: len(got) >= n + 2)
    assert (got[-1].linear.x, got[-1].angular.z) == (0.0, 0.0)   # stop
    assert node.machine.step.timeouts == 1
    pub.publish(_range(5.0, 11.0))                               # range returns
    assert spin_until(lambda: any(s.header.stamp.sec == 5 for s in states))
    assert not node.machine.timed_out
    fresh = next(s for s in states if s.header.stamp.sec == 5)
    assert fresh.vector.x == pytest.approx(11.0) and fresh.vector.y == 0.0   # re-initialised
    assert spin_until(lambda: got[-1].linear.x == 0.5)
    assert all(math.isfinite(m.angular.z) and math.isfinite(m.linear.x) for m in got)


def test_circle_as_the_safe_behaviour(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('range_timeout', value=0.2),
                               Parameter('timeout_action', value='circle')], Twist)
    pub.publish(_range(1.0, 12.0))
    assert spin_until(lambda: node.machine.timed_out, limit=100)
    assert spin_until(lambda: got and (got[-1].linear.x, got[-1].angular.z) == (0.5, 1.0))


def test_future_stamps_and_foreign_frames(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('expected_frame_id', value='uwb')])
    now = node.get_clock().now().nanoseconds * 1e-9
    ok = _range(now, 12.0)
    ok.header.frame_id = 'uwb'
    pub.publish(ok)
    assert spin_until(lambda: len(got) == 1)
    future = _range(now + 3600.0, 2.0)
    future.header.frame_id = 'uwb'
    pub.publish(future)
    assert spin_until(lambda: len(got) == 2)
    assert got[1].angular.z == got[0].angular.z and node.machine.step.future_stamps == 1
    for k in range(2):      # one at a time: a backlog would be answered once
        other = _range(now + 0.05 * (k + 1), 12.0)
        other.header.frame_id = 'sonar'
        pub.publish(other)
        assert spin_until(lambda: len(got) == 3 + k)
    assert node.machine.frame_mismatches == 2 and node.machine.controller.accepted == 3


def test_topics_follow_the_namespace(graph):
    make, probe, spin_until = graph
    node = PursuerNode(context=probe.context, namespace='/robot1',
                       parameter_overrides=[Parameter('range_timeout', value=60.0)])
    try:
        spin_until(lambda: False, limit=5)
        subs = {n for n, _ in node.get_subscriber_names_and_types_by_node('pursuer', '/robot1')}
        pubs = {n for n, _ in node.get_publisher_names_and_types_by_node('pursuer', '/robot1')}
        assert subs == {'/robot1/range'}
        assert {'/robot1/cmd_vel', '/robot1/guidance/state', '/diagnostics'} <= pubs
        seen = []
        probe.create_subscription(DiagnosticArray, '/diagnostics', seen.append, 10)
        assert spin_until(lambda: probe.count_publishers('/diagnostics') > 0)
        node._publish_diagnostics()
        # fully qualified, as diagnostic_updater's use_fqn: two robots' names differ
        assert spin_until(lambda: any(a.status[0].name == '/robot1/pursuer: guidance'
                                      for a in seen))
    finally:
        node.destroy_node()


def test_in_real_time_a_backlog_is_judged_whole_and_answered_from_its_newest(graph):
    make, probe, spin_until = graph
    node = make([Parameter('range_qos', value='reliable')])   # queues 100 readings
    commands = []
    probe.create_subscription(TwistStamped, 'guidance/command', commands.append, 100)
    pub = probe.create_publisher(Range, 'range', 100)   # keeps a burst until delivered
    assert spin_until(lambda: pub.get_subscription_count() > 0 and
                      node.count_subscribers('guidance/command') > 0)
    now = node.get_clock().now().nanoseconds * 1e-9
    pub.publish(_range(now - 1.0, 5.0))
    assert spin_until(lambda: len(commands) == 1)
    # 30 readings queue up while the pursuer is busy (here: not spun); one of them is
    # stamped an hour ahead and must still be refused
    burst = [_range(now - 0.9 + 0.02 * k, 5.0 + 0.001 * k) for k in range(30)]
    burst[10] = _range(now + 3600.0, 5.0)
    for msg in burst:
        pub.publish(msg)
    assert spin_until(lambda: node.machine.step.received == 31, limit=500)
    spin_until(lambda: False, limit=10)
    answered = len(commands) - 1
    assert 1 <= answered < 30 and node.machine.stale_dropped == 30 - answered
    # every reading was judged: 29 folded into the estimate, the future one refused
    assert node.machine.controller.accepted == 1 + 29 and node.machine.step.future_stamps == 1
    # the last command answers the newest reading of the burst
    assert commands[-1].header.stamp == burst[-1].header.stamp


def test_run_time_range_timeout_rebuilds_every_value_derived_from_it(graph):
    # the clock-jump threshold was built once at start-up and kept 0.5 s (#28)
    make, probe, spin_until = graph
    node = make(timeout=0.5)
    assert node.machine.jump_threshold == 0.5 and node.machine.safety.config.timeout == 0.5
    assert node.machine.step.rules.safety.timeout == 0.5
    assert node.set_parameters([Parameter('range_timeout', value=2.0)])[0].successful
    assert node.machine.jump_threshold == 2.0
    assert node.machine.safety.config.timeout == 2.0
    assert node.machine.step.rules.safety.timeout == 2.0
    assert node.set_parameters([Parameter('max_future', value=0.3)])[0].successful
    assert node.machine.step.rules.max_future == 0.3
    assert node.set_parameters([Parameter('timeout_action', value='circle')])[0].successful
    assert node.machine.step.safe_output().turn_rate == node.machine.controller.law.max_turn_rate


def test_the_node_and_the_core_step_give_the_same_commands_stops_included(graph):
    # the same input through the live node and through regress's replay of the core step
    from rangeguide_ros.bag.run import RecordedRun
    from rangeguide_ros.evaluation.regression import compare, replay, Replayable
    make, probe, spin_until = graph
    node, pub, _ = _connect(make, probe, spin_until,
                            [Parameter('range_timeout', value=0.3)])
    got = []
    probe.create_subscription(TwistStamped, 'guidance/command',
                              lambda m: got.append((probe.get_clock().now().nanoseconds, m)),
                              100)
    spin_until(lambda: node.count_subscribers('guidance/command') > 0)
    ranges = []
    base = node.get_clock().now().nanoseconds * 1e-9 - 20.0   # old: no latency extrapolation

    def send(k, t):
        value = 3.0 + 0.2 * math.sin(0.3 * k)
        msg = _range(t, value)
        ranges.append((probe.get_clock().now().nanoseconds, round(t * 1e9) * 1e-9, value,
                       0.05, 100.0))
        n = len(got)
        pub.publish(msg)
        assert spin_until(lambda: len(got) > n)
    for k in range(30):
        send(k, base + 0.05 * k)
    assert spin_until(lambda: node.machine.timed_out, limit=200)          # silence: stops
    n = len(got)
    assert spin_until(lambda: len(got) >= n + 2)
    for k in range(30, 60):
        send(k, base + 1.0 + 0.05 * k)
    spin_until(lambda: False, limit=5)
    commands = [(log, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.twist.linear.x,
                 m.twist.angular.z) for log, m in got]
    assert sum(c[2] == 0.0 for c in commands) >= 2                 # the stops were recorded
    run = RecordedRun(bag=None, range_topic='/range', command_topic='/guidance/command',
                      ranges=ranges, commands=commands)
    config = Replayable.of_pursuer(node._params)
    result = compare(run, replay(run, config), tolerance=0.0)
    assert result.ok, result.first and result.first.describe()
    assert result.compared == len(commands)


# -- no input crashes, freezes or blinds the pursuer (#29) ------------------------------

def _diagnostics(probe, spin_until, node):
    seen = []
    probe.create_subscription(DiagnosticArray, '/diagnostics', seen.append, 10)
    assert spin_until(lambda: seen, limit=200)
    status = seen[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


def test_an_exception_in_a_callback_stops_the_robot_and_is_reported_not_fatal(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until)
    pub.publish(_range(1.0, 5.0))
    assert spin_until(lambda: len(got) == 1) and got[-1].linear.x == 0.5
    real = node.machine.step.reading
    node.machine.step.reading = lambda *a, **k: 1 / 0          # a bug meets an input
    pub.publish(_range(1.05, 5.0))
    assert spin_until(lambda: len(got) == 2)
    assert (got[-1].linear.x, got[-1].angular.z) == (0.0, 0.0)        # the safe command
    assert node.machine.timed_out
    assert 'internal fault in the range callback' in node.machine.step.unsafe_reason
    assert node.machine.faults == {'range: ZeroDivisionError': 1}
    status, values = _diagnostics(probe, spin_until, node)
    assert status.level == DiagnosticStatus.ERROR and 'ZeroDivisionError' in status.message
    node.machine.step.reading = real                            # the input is sane again
    pub.publish(_range(1.1, 5.0))
    assert spin_until(lambda: not node.machine.timed_out and got[-1].linear.x == 0.5)


def test_a_range_driver_stamping_since_boot_then_stepping_to_wall_time_is_followed(graph):
    # robot.yaml died with 'math domain error' in kalman_turn (#29): odometry on the wall
    # clock, ranges since boot (an embedded board without a real-time clock), then a resync
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('ego_motion', value='odometry'),
                               Parameter('range_noise_from_variance', value=True),
                               Parameter('range_noise_std', value=0.1),
                               Parameter('speed', value=0.3), Parameter('gamma', value=0.3),
                               Parameter('delta', value=0.5)])
    odom = probe.create_publisher(Odometry, 'odom', 10)
    assert spin_until(lambda: odom.get_subscription_count() > 0)
    wall = node.get_clock().now().nanoseconds * 1e-9
    for k in range(120):
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(wall + 0.02 * k), 0
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.3, 0.5
        odom.publish(msg)
        stamp = 100.0 + 0.05 * k if k < 60 else wall - 10.0 + 0.05 * k
        reading = _range(stamp, 3.0 + 0.05 * math.sin(k))
        reading.variance = 0.01
        pub.publish(reading)
        assert spin_until(lambda: len(got) == k + 1)
    assert all(math.isfinite(m.angular.z) for m in got)
    assert node.machine.step.clock_steps == 1 and node.machine.controller.accepted >= 110
    assert not node.machine.faults


def test_raising_range_timeout_after_the_range_died_never_resumes_driving_blind(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('range_timeout', value=0.3),
                               Parameter('control_rate', value=20.0)])
    now = node.get_clock().now().nanoseconds * 1e-9
    for k in range(5):
        pub.publish(_range(now + 0.05 * k - 0.2, 5.0))
        spin_until(lambda: False, limit=3)
    assert spin_until(lambda: node.machine.timed_out, limit=300)
    assert spin_until(lambda: got and got[-1].linear.x == 0.0)   # the stop has arrived
    assert node.set_parameters([Parameter('range_timeout', value=30.0)])[0].successful
    n = len(got)
    spin_until(lambda: False, limit=60)                # 1.2 s of control ticks, no range
    assert len(got) > n and all(m.linear.x == 0.0 for m in got[n:])
    assert node.machine.timed_out


@pytest.mark.parametrize('rate', [1e-11, 1e-6, 0.5])
def test_a_control_rate_the_node_cannot_run_is_refused_in_one_line(graph, rate):
    make, probe, spin_until = graph
    node = make()
    result = node.set_parameters([Parameter('control_rate', value=rate)])[0]
    assert not result.successful and 'at least 1 Hz' in result.reason
    assert node.set_parameters([Parameter('control_rate', value=1.0)])[0].successful


def test_refused_and_absurd_odometry_is_reported_not_used(graph):
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until, [Parameter('ego_motion', value='odometry')])
    odom = probe.create_publisher(Odometry, 'odom', 10)
    assert spin_until(lambda: odom.get_subscription_count() > 0)
    pub.publish(_range(10.0, 5.0))
    assert spin_until(lambda: len(got) == 1)
    for w, t in ((math.nan, 10.0), (1e200, 10.02), (0.5, 3600.0)):   # NaN, absurd, far ahead
        msg = Odometry()
        msg.header.stamp.sec = int(t)
        msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
        msg.twist.twist.linear.x, msg.twist.twist.angular.z = 0.5, w
        odom.publish(msg)
    assert spin_until(lambda: node.machine.odometry_received == 3)
    refused = node.machine.step.odometry_refused
    assert refused == {'odometry_invalid': 1, 'odometry_absurd': 1, 'odometry_clock': 1}
    assert node.machine.step.odometry_accepted == 0
    status, values = _diagnostics(probe, spin_until, node)
    assert status.level == DiagnosticStatus.WARN and 'odometry refused' in status.message


def test_a_noise_told_too_small_is_a_warning_with_both_values(graph):
    import numpy as np
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('range_noise_std', value=0.01)])
    rng = np.random.default_rng(2)
    for k in range(150):
        pub.publish(_range(1.0 + 0.05 * k, 5.0 + 0.05 * rng.standard_normal()))
        assert spin_until(lambda: len(got) == k + 1)
    est = node.machine.controller.estimator
    assert est.told_noise_std == 0.01 and est.noise_std > 0.03
    status, values = _diagnostics(probe, spin_until, node)
    assert status.level == DiagnosticStatus.WARN, status.message
    assert 'range noise told 0.01 m, the readings show' in status.message


@pytest.mark.parametrize('choice', ['reading', 'now'])
def test_cmd_vel_stamp_is_the_reading_or_the_command_time(graph, choice):
    # a diff_drive_controller drops commands older than cmd_vel_timeout (0.5 s): with
    # `now` a reading 2 s late still drives the base; guidance/command keeps the reading's
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until,
                              [Parameter('cmd_vel_stamped', value=True),
                               Parameter('cmd_vel_stamp', value=choice)], cmd_type=TwistStamped)
    answers = []
    probe.create_subscription(TwistStamped, 'guidance/command', answers.append, 10)
    assert spin_until(lambda: node.count_subscribers('guidance/command') > 0)
    now = node.get_clock().now().nanoseconds * 1e-9
    for k in range(3):
        pub.publish(_range(now - 2.0 + 0.05 * k, 5.0))
        assert spin_until(lambda: len(got) == k + 1 and len(answers) == k + 1)
    for k, (cmd, answer) in enumerate(zip(got, answers)):
        assert stamp_to_seconds(answer.header.stamp) == pytest.approx(now - 2.0 + 0.05 * k)
        age = now - stamp_to_seconds(cmd.header.stamp)
        if choice == 'reading':
            assert cmd.header == answer.header
        else:
            assert -1.0 < age < 0.0 and cmd.twist == answer.twist


def _near_bounds(spec):
    """Return the bounds of a numeric parameter and values just inside them."""
    if isinstance(spec.default, int):
        return sorted({spec.low, spec.high, min(spec.low + 1, spec.high),
                       max(spec.high - 1, spec.low)})
    inside = 1e-6 * (spec.high - spec.low)
    return [float(spec.low), float(spec.high), spec.low + inside, spec.high - inside]


def test_every_numeric_parameter_at_and_just_inside_its_bounds_keeps_the_node_safe(graph):
    # control_rate 1e-11 (inside its old declared range) crashed the pursuer in create_timer
    from rangeguide_ros.nodes.pursuer import START_UP_ONLY
    from rangeguide_ros.params.param_spec import PURSUER_PARAMS
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until)
    numeric = [s for s in PURSUER_PARAMS if s.low is not None and s.name not in START_UP_ONLY]
    assert len(numeric) >= 20
    turn_high = next(s.high for s in PURSUER_PARAMS if s.name == 'max_turn_rate')
    tried = refused = 0
    for spec in numeric:
        for value in _near_bounds(spec):
            result = node.set_parameters([Parameter(spec.name, value=value)])[0]
            tried += 1
            refused += not result.successful      # refused with a reason: the node goes on
            assert result.successful or result.reason, (spec.name, value)
            before = node.machine.step.received
            pub.publish(_range(node.get_clock().now().nanoseconds * 1e-9, 5.0))
            assert spin_until(lambda: node.machine.step.received > before), (spec.name, value)
            spin_until(lambda: False, limit=2)    # the watchdog and any timer get a turn
            assert not node.machine.faults, (spec.name, value, node.machine.faults)
            if got:
                speed, turn = got[-1].linear.x, got[-1].angular.z
                assert math.isfinite(speed) and math.isfinite(turn), (spec.name, value)
                assert abs(turn) <= turn_high + 1e-9, (spec.name, value)
            reset = node.set_parameters([Parameter(spec.name, value=spec.default)])[0]
            assert reset.successful, (spec.name, reset.reason)
    assert tried >= 4 * len(numeric) - 2 * 2 and refused < tried


F32 = [math.nan, math.inf, -math.inf, 0.0, -1.0, 3e38, -3e38, 1e-38, 1e-45]
# 4 seeds x 2 500 readings through the node's callbacks; RANGEGUIDE_FUZZ_SCALE=10 runs
# 100 000 (docs/testing.md)
READINGS_PER_SEED = 2_500 * int(os.environ.get('RANGEGUIDE_FUZZ_SCALE', '1'))


def _fuzzed_range(rng, stamp):
    """Return a Range message: mostly plausible, with REP 117 fields, stamps and frames fuzzed."""
    def value(scale):
        return F32[rng.integers(len(F32))] if rng.random() < 0.05 else float(
            np.float32(scale * rng.standard_normal()))
    msg = Range(range=abs(value(5.0)) if rng.random() < 0.9 else value(5.0),
                min_range=0.05 if rng.random() < 0.9 else value(1.0),
                max_range=100.0 if rng.random() < 0.9 else value(100.0),
                variance=0.01 if rng.random() < 0.8 else value(1.0),
                field_of_view=value(1.0), radiation_type=int(rng.integers(256)))
    sec, nanosec = stamp
    if rng.random() < 0.02:
        sec = int(rng.integers(-2**31, 2**31))
    if rng.random() < 0.02:
        nanosec = int(rng.integers(0, 2**32))            # not normalised: beyond 1e9
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = ['', 'base_link', 'ü' * 3, 'x' * 300, '/a//b'][rng.integers(5)]
    return msg


def _fuzzed_odometry(rng, stamp):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    draws = [float(rng.standard_normal()) if rng.random() < 0.95
             else [math.nan, math.inf, -math.inf, 1e200][rng.integers(4)] for _ in range(6)]
    msg.pose.pose.position.x, msg.pose.pose.position.y = draws[0], draws[1]
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = draws[2], 1.0
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = draws[3], draws[4]
    return msg


@pytest.mark.slow
@pytest.mark.parametrize('seed,params', [
    (0, []), (1, [Parameter('ego_motion', value='odometry')]),
    (2, [Parameter('range_noise_from_variance', value=True)]),
    (3, [Parameter('control_rate', value=20.0), Parameter('estimator', value='kalman_cv')])])
def test_the_node_survives_fuzzed_readings(graph, seed, params):
    # the callbacks are called directly (no DDS between): an exception reaches the test
    make, probe, spin_until = graph
    node = make(params)
    sent = []
    node.outputs.cmd_vel.publish = sent.append            # what the base would get
    rng = np.random.default_rng(seed)
    t = node.get_clock().now().nanoseconds * 1e-9
    odometry = node.settings.io.uses_odometry
    for k in range(READINGS_PER_SEED):
        t += 0.02 if rng.random() < 0.95 else float(10.0 ** rng.uniform(-9, 4)) * (
            1 if rng.random() < 0.8 else -1)
        stamp = (int(t), int((t % 1.0) * 1e9))
        node._on_range(_fuzzed_range(rng, stamp))
        if odometry and rng.random() < 0.5:
            node._on_odom(_fuzzed_odometry(rng, stamp))
        if k % 100 == 0:
            node._watchdog()
            if node._control_timer is not None:
                node._on_control_tick()
        if k % 5000 == 0:
            node._publish_diagnostics()
    law = node.settings.decisions.law
    ticks = node._control_timer is not None        # commands at the ticks, not per reading
    assert len(sent) > READINGS_PER_SEED // (200 if ticks else 10)
    for cmd in sent:
        assert math.isfinite(cmd.linear.x) and math.isfinite(cmd.angular.z)
        assert abs(cmd.angular.z) <= law.max_turn_rate + 1e-9
        assert 0.0 <= cmd.linear.x <= law.speed + 1e-9
    assert not node.machine.faults


def test_one_event_list_through_the_node_gives_what_the_driver_and_regress_give(graph):
    # the scripted run of test_replay_events (backlogs, odometry, a silence the watchdog
    # stops, a clock jump, a fault) goes through the node's own entry and a run-time
    # set_parameters; what the node recorded on guidance/events, replayed by simulate's
    # driver and by regress, gives the commands it sent on cmd_vel and its health
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rangeguide_ros.core.guidance.events import decode, Reconfigure
    from rangeguide_ros.evaluation.regression import compare, replay, Replayable
    from rangeguide_ros.bag.run import RecordedRun
    from std_msgs.msg import String
    from test_replay_events import drive, event_list
    make, probe, spin_until = graph
    node = make(timeout=0.5)
    got, recorded = [], []
    probe.create_subscription(Twist, 'cmd_vel', got.append, 10000)
    probe.create_subscription(String, 'guidance/events',
                              lambda m: recorded.extend(m.data.splitlines()),
                              QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                                         durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(lambda: node.count_subscribers('cmd_vel') > 0 and recorded, limit=600)
    for event in event_list(node.machine.start)[:-1]:       # the node's exit is its own
        if isinstance(event, Reconfigure):
            node.set_parameters([Parameter('gamma', value=event.changed['gamma'])])
        else:
            node._run(event)
    for timer in list(node.timers):         # nothing more: the node stands where the list ends
        node.destroy_timer(timer)
    node.outputs.flush()                    # what the next watchdog check would have sent
    sent = node.outputs.events
    # spin_once takes one message at a time: a limit for each message and some more
    assert spin_until(lambda: len(recorded) >= sent, limit=3 * sent), (len(recorded), sent)
    events = [decode(text) for text in recorded]
    assert [n for n, _ in events] == list(range(len(events)))
    start, rest = events[0][1], [e for _, e in events[1:]]
    assert sum(isinstance(e, Reconfigure) and e.changed == {'gamma': 0.45} for e in rest) == 1
    machine, commands = drive(start.params, start, rest)
    assert sum(c.why == 'watchdog' for c in commands) >= 2
    assert spin_until(lambda: len(got) >= len(commands), limit=3 * len(commands))
    assert [(m.linear.x, m.angular.z) for m in got] == [
        (c.output.speed, c.output.turn_rate) for c in commands]
    run = RecordedRun(Path('node'), '/range', '/cmd_vel',
                      events=list(enumerate(recorded)),
                      commands=[(k, None, m.linear.x, m.angular.z) for k, m in enumerate(got)])
    replayed = replay(run, Replayable.of_pursuer(start.params))
    result = compare(run, replayed)
    assert result.ok and result.compared == len(got), result.as_dict()
    later = start.steady_now + 60.0
    health = node.machine.health(later)
    for other in (machine, replayed.machine):
        theirs = other.health(later)
        assert (theirs.level, theirs.message) == (health.level, health.message)
        assert {k: v for k, v in theirs.values.items() if health.values.get(k) != v} == {}


def test_the_settings_tree_is_the_nodes_parameters_before_and_after_a_change(graph):
    # as generate_parameter_library's test_params_consistency: the typed tree the node
    # and its machine hold is the one its parameters build, also after set_parameters
    from rangeguide_ros.params.param_spec import PURSUER_PARAMS
    from rangeguide_ros.params.pursuer_config import PursuerSettings
    make, probe, spin_until = graph
    node = make()

    def tree():
        return PursuerSettings.from_params(
            {spec.name: node.get_parameter(spec.name).value for spec in PURSUER_PARAMS})
    assert node.settings == tree() == node.machine.settings
    results = node.set_parameters([Parameter('gamma', value=0.42),
                                   Parameter('range_timeout', value=1.5),
                                   Parameter('control_rate', value=10.0),
                                   Parameter('timeout_action', value='circle')])
    assert all(r.successful for r in results)
    assert node.settings == tree() == node.machine.settings
    s = node.settings
    assert (s.decisions.law.gamma, s.rules.safety.timeout, s.control_rate,
            s.rules.timeout_action) == (0.42, 1.5, 10.0, 'circle')
    assert node.machine.jump_threshold == 1.5
    refused = node.set_parameters([Parameter('control_rate', value=0.5)])   # below 1 Hz
    assert not refused[0].successful and node.settings == tree()


def test_the_managed_pursuer_moves_only_when_active_through_its_lifecycle_services(graph):
    # #42: nav2 and ros2_control users bring nodes up with a lifecycle manager
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    make, probe, spin_until = graph
    node, pub, got = _connect(make, probe, spin_until, [Parameter('autostart', value=False)])
    change = probe.create_client(ChangeState, 'pursuer/change_state')
    get = probe.create_client(GetState, 'pursuer/get_state')
    # up to 1500 spins (30 s): a clean clone beside two yes once missed the default 300
    assert spin_until(lambda: change.service_is_ready() and get.service_is_ready(), limit=1500)

    def call(client, request):
        future = client.call_async(request)
        assert spin_until(future.done)
        return future.result()

    def state():
        return call(get, GetState.Request()).current_state.id

    def transition(tid):
        assert call(change, ChangeState.Request(transition=Transition(id=tid))).success

    def send(k, n=5, answered=False):
        for i in range(n):          # one at a time: a backlog is answered by one command
            before = len(got)
            pub.publish(_range(100.0 + k + 0.05 * i, 5.0 + 0.01 * i))
            if answered:
                assert spin_until(lambda: len(got) == before + 1)
            else:
                spin_until(lambda: False, limit=5)

    assert state() == State.PRIMARY_STATE_UNCONFIGURED
    send(0)
    assert got == []                                   # unconfigured: nothing at all
    transition(Transition.TRANSITION_CONFIGURE)
    assert state() == State.PRIMARY_STATE_INACTIVE
    send(1)
    assert got == []                                   # inactive: nothing either
    transition(Transition.TRANSITION_ACTIVATE)
    assert state() == State.PRIMARY_STATE_ACTIVE
    send(2, answered=True)                             # active: one command per range
    assert len(got) == 5
    assert all(m.linear.x > 0.0 for m in got)
    transition(Transition.TRANSITION_DEACTIVATE)
    assert spin_until(lambda: len(got) == 6)
    assert (got[-1].linear.x, got[-1].angular.z) == (0.0, 0.0)   # one stop at once
    send(3)
    assert len(got) == 6 and state() == State.PRIMARY_STATE_INACTIVE   # and nothing more
    transition(Transition.TRANSITION_ACTIVATE)
    send(4, answered=True)                             # afresh: follows again
    assert len(got) == 11 and node.machine.active


def test_the_pursuer_is_active_by_default(graph):
    from lifecycle_msgs.msg import State
    make, probe, spin_until = graph
    node = make()
    assert node.machine.active
    assert node._state_machine.current_state[0] == State.PRIMARY_STATE_ACTIVE
