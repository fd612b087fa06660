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
Never drive blind: the pursuer process over DDS when time, QoS or the stream go wrong.

Each case starts a ``pursuer`` process (default QoS: best effort, which takes
reliable publishers too) and drives it from this process. What is asserted holds
at any machine load: the order of events (a safe command comes; after it, no
moving command until readings are accepted again), what the estimate follows,
and what /diagnostics reports. The delays to the safe command are printed
(``pytest -s``) for the record, not asserted.
"""

import math
import time

from conftest import PursuerRig as Rig
from diagnostic_msgs.msg import DiagnosticStatus
import pytest
from rangeguide_ros.nodes.messages import stamp_to_seconds
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Range

pytestmark = pytest.mark.slow  # pursuer processes over DDS

STOP = (0.0, 0.0)


def _first_stop_then_only_stops(cmds, after=0.0):
    """Return the time of the first stop after ``after``; assert nothing moves after it."""
    later = [(t, c) for t, c in cmds if t >= after]
    first = next((t for t, c in later if c == STOP), None)
    assert first is not None, f'no safe command among {len(later)} commands'
    moving = [c for t, c in later if t > first and c != STOP]
    assert not moving, f'{len(moving)} moving commands after the first stop: {moving[:3]}'
    return first


def test_sim_time_without_clock_stops_and_never_moves(capsys):
    rig = Rig(15, ['-p', 'use_sim_time:=true'])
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
    rig = Rig(16 + (jump > 0) + (jump == -0.3) * 2, ['-p', 'use_sim_time:=true'])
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
    rig = Rig(19)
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
    rig = Rig(23)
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
    rig = Rig(24)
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
    for offset, qos in ((25, qos_profile_sensor_data), (26, 10)):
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
    rig = Rig(14, args, range_qos=qos_profile_sensor_data)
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
