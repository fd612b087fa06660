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

"""The fields read straight from serialized messages equal rclpy's own deserialization."""

import math
import struct

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import pytest
from rangeguide_ros.core.kinematics import UnicycleState
from rangeguide_ros.nodes import wire
from rangeguide_ros.nodes.messages import odometry, seconds_to_stamp, state_from_odometry
from rclpy.serialization import serialize_message

# frame ids of every length mod 8 move the doubles to every alignment case
FRAMES = [('', ''), ('w', 'b'), ('world', 'target/base_link'), ('odom', 'r1/pursuer/base'),
          ('abcdefg', 'abcdefgh'), ('x' * 13, 'y' * 21)]


def _odometry(frame_id: str, child: str, k: int) -> Odometry:
    state = UnicycleState(1.5 + k, -2.25 * k, -3.0 + 0.9 * k, 0.3 * k)
    return odometry(state, 0.125 - 0.05 * k, seconds_to_stamp(12.5 + 7.3 * k), frame_id, child)


def _big_endian(msg: Odometry) -> bytes:
    """Re-encode a little-endian XCDR1 Odometry as big-endian, field by field."""
    little = serialize_message(msg)
    out = bytearray(b'\x00\x00' + little[2:4])
    pos = 4

    def copy(fmt: str, count: int = 1) -> None:
        nonlocal pos
        size = struct.calcsize('<' + fmt)
        while (pos - 4) % size:
            out.append(0)
            pos += 1
        values = struct.unpack_from(f'<{count}{fmt}', little, pos)
        out.extend(struct.pack(f'>{count}{fmt}', *values))
        pos += size * count

    def string() -> None:
        nonlocal pos
        copy('I')
        n = struct.unpack_from('>I', out, pos - 4)[0]
        out.extend(little[pos:pos + n])
        pos += n

    copy('i')
    copy('I')
    string()
    string()
    copy('d', 7 + 36 + 6 + 36)
    assert pos == len(little)
    return bytes(out)


@pytest.mark.parametrize('frames', FRAMES)
@pytest.mark.parametrize('k', [0, 1, 2])
def test_planar_odometry_reads_what_rclpy_reads(frames, k):
    msg = _odometry(*frames, k)
    raw = serialize_message(msg)
    assert raw[:2] == b'\x00\x01'        # what this RMW sends: little-endian XCDR1
    ref = state_from_odometry(msg)
    for got in (wire.planar_odometry(raw), wire.planar_odometry(_big_endian(msg))):
        assert got.stamp == (msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert got.state.x == ref.x and got.state.y == ref.y and got.state.v == ref.v
        assert math.isclose(got.state.theta, ref.theta, abs_tol=1e-15)
        assert got.turn_rate == msg.twist.twist.angular.z


@pytest.mark.parametrize('frame_id', ['', 'a', 'base_link', 'r1/pursuer/base_link'])
def test_stamped_turn_rate_reads_what_rclpy_reads(frame_id):
    msg = TwistStamped()
    msg.header.stamp = seconds_to_stamp(3.25)
    msg.header.frame_id = frame_id
    msg.twist.linear.x, msg.twist.angular.z = 0.5, -0.7
    assert wire.stamped_turn_rate(serialize_message(msg)) == ((3, 250_000_000), -0.7)


def test_an_unknown_encapsulation_goes_through_rclpy(monkeypatch):
    """Another encoding is decoded by rclpy itself: slower, never wrong."""
    msg = _odometry('world', 'base_link', 1)
    raw = serialize_message(msg)
    monkeypatch.setattr(wire, '_ORDER', {})     # nothing recognised: every message falls back
    got = wire.planar_odometry(raw)
    assert got.stamp == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert got.state.x == msg.pose.pose.position.x and got.turn_rate == msg.twist.twist.angular.z
    cmd = TwistStamped()
    cmd.twist.angular.z = 0.25
    assert wire.stamped_turn_rate(serialize_message(cmd))[1] == 0.25
