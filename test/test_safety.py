"""
Never drive blind: the pursuer process over DDS when time, QoS or the stream go wrong.

Each case starts a ``pursuer`` process (default QoS: best effort, which takes
reliable publishers too) and drives it from this process. What is asserted holds
at any machine load: the order of events (a safe command comes; after it, no
moving command until readings are accepted again), what the estimate follows,
and what /diagnostics reports. The delays to the safe command are printed
(``pytest -s``) for the record, not asserted.
"""

import math
import signal
import subprocess
import time

from conftest import executable, isolate_dds, node_env
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist, Vector3Stamped
import pytest
from rangeguide_ros.nodes.messages import seconds_to_stamp, stamp_to_seconds
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range

pytestmark = pytest.mark.slow  # pursuer processes over DDS

EXE = executable('')
DEEP = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
STOP = (0.0, 0.0)


class Rig:
    """A pursuer process and a driver node: range (and /clock) out, commands in."""

    def __init__(self, offset, args=(), range_qos=None):
        self.domain = isolate_dds(offset)
        self.proc = subprocess.Popen(
            [str(EXE / 'pursuer'), '--ros-args', '-p', 'range_timeout:=0.5', *args],
            env=node_env(self.domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(self.domain))
        self.node = rclpy.create_node('driver', context=self.context)
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)
        self.cmds, self.states, self.diag = [], [], []
        self.node.create_subscription(Twist, 'cmd_vel', lambda m: self.cmds.append(
            (time.monotonic(), (m.linear.x, m.angular.z))), DEEP)
        self.node.create_subscription(Vector3Stamped, 'guidance/state', self.states.append, DEEP)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diag.append, DEEP)
        self.range_pub = self.node.create_publisher(Range, 'range', range_qos or 10)
        self.clock_pub = self.node.create_publisher(Clock, '/clock', 10)
        deadline = time.monotonic() + 60
        while (self.node.count_subscribers('range') < 1
               or self.node.count_publishers('cmd_vel') < 1) and time.monotonic() < deadline:
            self.ex.spin_once(timeout_sec=0.05)
        if self.node.count_subscribers('range') != 1:
            self.close()                   # no orphan process when the start fails
            raise AssertionError('the pursuer never subscribed')
        self.spin(0.5)

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def send(self, stamp, value=5.0, pub=None, **fields):
        msg = Range(range=float(value), min_range=0.05, max_range=100.0, **fields)
        msg.header.stamp = seconds_to_stamp(stamp)
        (pub or self.range_pub).publish(msg)

    def clock(self, t):
        self.clock_pub.publish(Clock(clock=seconds_to_stamp(t)))

    def stream(self, seconds, stamp_of, value_of=lambda k: 5.0 + 0.01 * math.sin(k / 5),
               rate=20.0, clock_of=None):
        """Publish ranges at ``rate`` for ``seconds``; return the send times."""
        sent = []
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < seconds:
            if clock_of is not None:
                self.clock(clock_of(k))
            self.send(stamp_of(k), value_of(k))
            sent.append(time.monotonic())
            k += 1
            self.spin(1.0 / rate)
        return sent

    def diag_values(self):
        for arr in reversed(self.diag):
            for status in arr.status:
                if status.name.endswith('guidance'):
                    return status, {kv.key: kv.value for kv in status.values}
        return None, {}

    def close(self):
        self.proc.send_signal(signal.SIGINT)
        try:
            _, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        return err


def _first_stop_then_only_stops(cmds, after=0.0):
    """Return the time of the first stop after ``after``; assert nothing moves after it."""
    later = [(t, c) for t, c in cmds if t >= after]
    first = next((t for t, c in later if c == STOP), None)
    assert first is not None, f'no safe command among {len(later)} commands'
    moving = [c for t, c in later if t > first and c != STOP]
    assert not moving, f'{len(moving)} moving commands after the first stop: {moving[:3]}'
    return first


def test_sim_time_without_clock_stops_and_never_moves(capsys):
    rig = Rig(41, ['-p', 'use_sim_time:=true'])
    try:
        wall = time.time()
        sent = rig.stream(2.0, lambda k: wall + k * 0.05)     # wall stamps: "future"
        rig.spin(0.3)
        first = _first_stop_then_only_stops(rig.cmds)
        status, values = rig.diag_values()
        assert status is not None and status.level == DiagnosticStatus.ERROR
        assert 'no /clock' in status.message
        assert values['accepted'] == '0'
        with capsys.disabled():
            print(f'\nno /clock: first stop {first - sent[0]:.3f} s after the first reading')
    finally:
        rig.close()


@pytest.mark.parametrize('jump', [-100.0, -0.3, 100.0])
def test_clock_jump_restarts_the_estimator_and_tracking_goes_on(jump, capsys):
    rig = Rig(42 + (jump > 0) + (jump == -0.3) * 2, ['-p', 'use_sim_time:=true'])
    try:
        t0 = 1000.0
        rig.stream(1.5, lambda k: t0 + k * 0.05, clock_of=lambda k: t0 + k * 0.05)
        n_before = len(rig.states)
        t1 = t0 + 1.5 + jump
        rig.stream(2.0, lambda k: t1 + k * 0.05, clock_of=lambda k: t1 + k * 0.05)
        rig.spin(1.2)
        after = [s for s in rig.states[n_before:]
                 if abs(stamp_to_seconds(s.header.stamp) - t1) < 2.5]
        tracked = [s for s in after if math.isfinite(s.vector.x)]
        assert len(tracked) >= 10, f'{len(tracked)} readings tracked after the jump'
        assert all(abs(s.vector.x - 5.0) < 0.2 for s in tracked)
        _, values = rig.diag_values()
        assert int(values['clock_jumps']) >= 1
        with capsys.disabled():
            print(f'\nclock jump {jump:+g} s: {len(tracked)} readings tracked after it, '
                  f'{values["timeouts"]} safe-action episodes')
    finally:
        err = rig.close()
    assert 'ROS clock jumped' in err


def test_use_sim_time_switched_on_without_clock_stops(capsys):
    rig = Rig(45)
    try:
        wall = time.time()
        rig.stream(1.0, lambda k: wall + k * 0.05)
        moving_before = [c for _, c in rig.cmds if c != STOP]
        assert moving_before, 'the pursuer never tracked in real time'
        client = rig.node.create_client(SetParameters, '/pursuer/set_parameters')
        assert client.wait_for_service(timeout_sec=20)
        future = client.call_async(SetParameters.Request(
            parameters=[Parameter('use_sim_time', value=True).to_parameter_msg()]))
        rig.ex.spin_until_future_complete(future, timeout_sec=20)
        assert future.result().results[0].successful
        switched = time.monotonic()
        sent = rig.stream(2.0, lambda k: wall + 1.0 + k * 0.05)
        rig.spin(0.3)
        first = _first_stop_then_only_stops(rig.cmds, after=switched)
        with capsys.disabled():
            print(f'\nuse_sim_time on at run time: first stop {first - sent[0]:.3f} s after '
                  'the switch')
    finally:
        rig.close()


def test_a_second_publisher_is_detected_and_followed_by_neither(capsys):
    rig = Rig(46)
    try:
        wall = time.time()
        rig.stream(1.0, lambda k: wall + k * 0.05, value_of=lambda k: 4.34)
        assert rig.cmds[-1][1] != STOP
        spoof = rig.node.create_publisher(Range, 'range', 10)
        started = time.monotonic()
        end = started + 3.0
        k = 20
        while time.monotonic() < end:        # the real sensor and a spoofer 0.5 s ahead
            rig.send(wall + k * 0.05, 4.34)
            rig.send(wall + k * 0.05 + 0.5, 6.29, pub=spoof)
            k += 1
            rig.spin(0.05)
        rig.spin(0.5)
        first = _first_stop_then_only_stops(rig.cmds, after=started)
        d_hat = [s.vector.x for s in rig.states if math.isfinite(s.vector.x)]
        assert max(d_hat) < 4.34 + 0.6, max(d_hat)    # never captured by the spoofer
        status, values = rig.diag_values()
        assert status.level == DiagnosticStatus.ERROR and 'publishers on range' in status.message
        assert values['range_publishers'] == '2'
        with capsys.disabled():
            print(f'\nsecond publisher: first stop {first - started:.3f} s after it appeared; '
                  f'largest d_hat {max(d_hat):.3f} m (true 4.34 m)')
    finally:
        rig.close()


def test_a_spoofed_stream_from_the_same_publisher_is_refused(capsys):
    rig = Rig(47)
    try:
        wall = time.time()
        rig.stream(1.0, lambda k: wall + k * 0.05, value_of=lambda k: 4.34)
        started = time.monotonic()
        # one publisher, two interleaved sources: the true range and a +2 m one 0.5 s ahead
        rig.stream(3.0, lambda k: wall + 1.0 + (k // 2) * 0.05 + 0.5 * (k % 2),
                   value_of=lambda k: 4.34 + 1.95 * (k % 2), rate=40.0)
        rig.spin(0.3)
        first = _first_stop_then_only_stops(rig.cmds, after=started)
        d_hat = [s.vector.x for s in rig.states if math.isfinite(s.vector.x)]
        assert max(d_hat) < 4.34 + 0.6, max(d_hat)
        status, _ = rig.diag_values()
        assert status.level == DiagnosticStatus.ERROR and 'inconsistent' in status.message
        with capsys.disabled():
            print(f'\ninterleaved spoof: first stop {first - started:.3f} s after it began')
    finally:
        rig.close()


def test_best_effort_and_reliable_publishers_both_drive_the_default_pursuer():
    for offset, qos in ((48, qos_profile_sensor_data), (49, 10)):
        rig = Rig(offset, range_qos=qos)
        try:
            wall = time.time()
            rig.stream(1.0, lambda k: wall + k * 0.05)
            rig.spin(0.3)
            assert sum(1 for _, c in rig.cmds if c != STOP) >= 10
        finally:
            rig.close()


@pytest.mark.parametrize('args', [['-p', 'range_qos:=reliable'],      # the preset, and
                                  # rclpy's standard QoS override of the same policy
                                  ['-p', 'qos_overrides./range.subscription.reliability:='
                                   'reliable']])
def test_incompatible_qos_is_one_error_naming_both_profiles_and_the_fix(args):
    rig = Rig(40, args, range_qos=qos_profile_sensor_data)
    try:
        rig.spin(1.5)
        status, values = rig.diag_values()
        assert status is not None and status.level == DiagnosticStatus.ERROR
        assert int(values['incompatible_qos_events']) >= 1
    finally:
        err = rig.close()
    lines = [line for line in err.splitlines() if 'incompatible' in line]
    assert len(lines) == 1, lines
    assert 'best_effort' in lines[0] and 'reliable' in lines[0] and 'Fix:' in lines[0]
