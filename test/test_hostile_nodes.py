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
Hostile round two (#43) on a real-time pursuer process (``config/robot.yaml``).

A client setting valid parameters at 300 Hz, then the range dies: the stop still
goes out (stamped by the pursuer within ``range_timeout`` and a margin; the machine's
overdue check is what makes it, test_hostile_machine.py has the exact bound), the
parameter service keeps up and the log stays a few lines. A second pursuer of the same name
(a launch started twice) is reported by both, in the log and in diagnostics.
"""

import subprocess
import sys
import threading
import time

from conftest import CONFIG, executable, node_env, PursuerRig
import pytest

STORM = """
import sys, time
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
rate, seconds = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node('storm')
client = node.create_client(SetParameters, '/pursuer/set_parameters')
assert client.wait_for_service(60)
answered = []
sent, start = 0, time.monotonic()
while time.monotonic() - start < seconds:
    while sent - len(answered) >= 8 and time.monotonic() - start < seconds:
        rclpy.spin_once(node, timeout_sec=0.05)   # 8 in flight: within the queue's 10
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                           double_value=0.3 + 0.001 * (sent % 2))
    request = SetParameters.Request(parameters=[Parameter(name='gamma', value=value)])
    client.call_async(request).add_done_callback(
        lambda f: answered.append(f.result().results[0].successful))
    sent += 1
    end = start + sent / rate
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))
end = time.monotonic() + 60
while len(answered) < sent and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
print(sent, len(answered), all(answered), flush=True)
"""

FLOOD = """
import sys, time
import rclpy
from nav_msgs.msg import Odometry
from rangeguide_ros.nodes.messages import seconds_to_stamp
rclpy.init()
node = rclpy.create_node('flood')
pub = node.create_publisher(Odometry, 'odom', 10)
rate, seconds, ahead = (float(a) for a in sys.argv[1:4])
start, sent = time.monotonic(), 0
while time.monotonic() - start < seconds:
    msg = Odometry()
    msg.header.stamp = seconds_to_stamp(time.time() + ahead)
    msg.pose.pose.orientation.w, msg.twist.twist.linear.x = 1.0, 0.3
    pub.publish(msg)
    sent += 1
    while time.monotonic() < start + sent / rate:
        pass
"""


def _stamped_commands(rig):
    """Subscribe the stamped cmd_vel; return the list of (stamp [s], speed) it fills."""
    from geometry_msgs.msg import TwistStamped
    stamps = []
    rig.node.create_subscription(TwistStamped, 'cmd_vel', lambda m: stamps.append(
        (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, m.twist.linear.x)), 10_000)
    return stamps


def _wait_for_stop(rig, stamps, busy):
    """Spin until a stop arrives (or ``busy`` ends); return its stamp."""
    while busy.poll() is None and not any(v == 0.0 for _, v in stamps):
        rig.spin(0.05)
    rig.spin(0.2)
    stop = next((s for s, v in stamps if v == 0.0), None)
    assert stop is not None, 'no stop while the storm went on'
    return stop


def _drain(proc):
    """Read a process's standard error as it comes (a full pipe would block its logging)."""
    lines = []
    threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True).start()
    return lines


def _storm_then_silence(script, *args):
    """
    Follow 50 Hz ranges 2 s, start ``script`` beside the pursuer, 3 s more, then silence.

    Return the rig (closed on a failure here), its log lines, the storm's process, the
    stamped commands, the last range's stamp and the stop's stamp.
    """
    rig = PursuerRig(8, args=['--params-file', str(CONFIG / 'robot.yaml')], stamped=True)
    lines = _drain(rig.proc)
    try:
        rig.stream(2.0, lambda k: time.time(), rate=50)
        storm = subprocess.Popen([sys.executable, '-c', script, *args],
                                 env=node_env(rig.domain), stdout=subprocess.PIPE, text=True)
        stamps = _stamped_commands(rig)
        rig.stream(3.0, lambda k: time.time(), rate=50)
        last = time.time()              # the stamp of the last range sent
        return rig, lines, storm, stamps, last, _wait_for_stop(rig, stamps, storm)
    except BaseException:
        rig.close()
        raise


@pytest.mark.slow
def test_a_parameter_storm_then_a_dead_range_still_stops_and_logs_a_few_lines():
    rig, lines, storm, _, last, stop = _storm_then_silence(STORM, '300', '8')
    try:
        # the pursuer's own stamp: range_timeout 0.5 s, the overdue check 0.1 s, a margin
        assert stop - last <= 0.5 + 0.1 + 0.4, stop - last
        sent, answered, ok = storm.communicate(timeout=120)[0].split()
        # every request is answered, and accepted: the storm keeps at most 8 in flight,
        # within the service queue's depth of 10 (at 300 Hz unbounded, 65-75 % were
        # answered beside busy processes: the queue dropped them, not the node)
        assert int(answered) == int(sent) > 0 and ok == 'True', (sent, answered)
    finally:
        rig.close()
    assert len(lines) <= 12, ''.join(lines[:20])      # was 2 lines per set (#43)


@pytest.mark.slow
def test_odometry_an_hour_ahead_at_1khz_is_refused_without_delaying_commands_or_the_stop():
    rig, lines, flood, stamps, last, stop = _storm_then_silence(FLOOD, '1000', '120', '3600')
    try:
        moving = [s for s, v in stamps if v > 0.0]
        # commands keep answering the readings; the stop is the machine's, within the margin
        assert len(moving) >= 10 and stop - last <= 0.5 + 0.1 + 0.4, (len(moving), stop - last)
        # the flood goes on until the pursuer's diagnostics count refused samples (how many
        # arrive is best effort under load; a clean clone beside two yes once saw the
        # diagnostics before the first: the test waited a fixed 8 s of flood)
        deadline, values = time.monotonic() + 90.0, {}
        while flood.poll() is None and time.monotonic() < deadline:
            rig.spin(0.1)
            _, values = rig.diag_values()
            if 'rejected_odometry_clock' in values:
                break
        flood.kill()
        flood.communicate(timeout=60)
        # every sample that arrived was refused
        assert int(values.get('rejected_odometry_clock', 0)) >= 1, values
        assert values['odometry_accepted'] == '0'
    finally:
        rig.close()
    refused = [x for x in lines if 'odometry clock' in x]
    assert len(refused) <= 2, ''.join(lines)          # once, then a count line


@pytest.mark.slow
def test_a_second_pursuer_of_the_same_name_is_reported_by_both():
    rig = PursuerRig(9)
    lines = _drain(rig.proc)
    second = subprocess.Popen([str(executable('pursuer'))], env=node_env(rig.domain),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    second_lines = _drain(second)
    try:
        deadline = time.monotonic() + 60

        def reported():
            status, values = rig.diag_values()
            return (status is not None and status.level == b'\x02'
                    and '2 nodes named as this pursuer' in status.message
                    and values.get('cmd_vel_publishers') == '2')
        while not reported() and time.monotonic() < deadline:
            rig.spin(0.1)
        assert reported(), rig.diag_values()
        while time.monotonic() < deadline and not any('nodes named' in x for x in second_lines):
            rig.spin(0.1)
    finally:
        second.terminate()
        second.wait(30)
        rig.close()
    for log in (lines, second_lines):
        said = [x for x in log if '2 nodes named as this pursuer' in x]
        assert len(said) == 1 and 'ERROR' in said[0], ''.join(log)
