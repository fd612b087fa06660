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
The few fields the simulation nodes read, taken straight from serialized messages.

rclpy turns every received message into Python objects: a ``nav_msgs/Odometry``
costs about 40 us to deserialize (two covariance arrays, eight nested
messages), more than the law and the estimator together. The lockstep nodes
(plant, target_sim, monitor) read four numbers of it, so they subscribe with
``raw=True`` and unpack those numbers from the CDR bytes with :mod:`struct`
(about 2 us). Layout (XCDR1, what rmw_fastrtps sends): a
4-byte encapsulation header (``00 00`` big-endian, ``00 01`` little-endian),
then the fields in order, each aligned to its size counted from the end of
that header; a string is a uint32 length (with its NUL) and the bytes. Any
other encapsulation falls back to rclpy's own deserializer, so an exotic RMW
is slower, never wrong (``test/test_wire.py`` compares both on every layout).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from .messages import state_from_odometry, yaw_of
from ..core.kinematics import UnicycleState

__all__ = ['PlanarOdometry', 'planar_odometry', 'stamped_turn_rate']

_ORDER = {b'\x00\x00': '>', b'\x00\x01': '<'}   # XCDR1 big / little endian
_HEADER = 4                                     # encapsulation bytes before the data
_STAMP = struct.Struct('<iI'), struct.Struct('>iI')
_POSE = struct.Struct('<7d'), struct.Struct('>7d')          # position xyz, orientation xyzw
_TWIST = struct.Struct('<6d'), struct.Struct('>6d')         # linear xyz, angular xyz
_COVARIANCE = 36 * 8


class PlanarOdometry(NamedTuple):
    """What the simulation reads of an odometry message: stamp, planar state, turn rate."""

    stamp: tuple[int, int]      # (sec, nanosec)
    state: UnicycleState        # x, y [m], yaw [rad], forward speed [m/s]
    turn_rate: float            # twist.angular.z [rad/s]


def _align(pos: int, size: int) -> int:
    off = pos - _HEADER
    return _HEADER + -(-off // size) * size


def _after_string(raw: bytes, pos: int, little: bool) -> int:
    pos = _align(pos, 4)
    (n,) = struct.unpack_from('<I' if little else '>I', raw, pos)
    return pos + 4 + n


def _header_end(raw: bytes, little: bool) -> tuple[tuple[int, int], int]:
    """Return the header's stamp and the position after its frame_id."""
    stamp = _STAMP[0 if little else 1].unpack_from(raw, _HEADER)
    return (stamp[0], stamp[1]), _after_string(raw, _HEADER + 8, little)


def planar_odometry(raw: bytes) -> PlanarOdometry:
    """Return stamp, planar state and turn rate of a serialized ``nav_msgs/Odometry``."""
    order = _ORDER.get(raw[:2])
    if order is None:
        msg = deserialize_message(raw, Odometry)
        return PlanarOdometry((msg.header.stamp.sec, msg.header.stamp.nanosec),
                              state_from_odometry(msg), msg.twist.twist.angular.z)
    little = order == '<'
    k = 0 if little else 1
    stamp, pos = _header_end(raw, little)
    pos = _align(_after_string(raw, pos, little), 8)      # child_frame_id, then doubles
    x, y, _, qx, qy, qz, qw = _POSE[k].unpack_from(raw, pos)
    v, _, _, _, _, w = _TWIST[k].unpack_from(raw, pos + 56 + _COVARIANCE)
    return PlanarOdometry(stamp, UnicycleState(x, y, yaw_of(qx, qy, qz, qw), v), w)


def stamped_turn_rate(raw: bytes) -> tuple[tuple[int, int], float]:
    """Return the stamp and ``twist.angular.z`` of a serialized ``geometry_msgs/TwistStamped``."""
    order = _ORDER.get(raw[:2])
    if order is None:
        msg = deserialize_message(raw, TwistStamped)
        return (msg.header.stamp.sec, msg.header.stamp.nanosec), msg.twist.angular.z
    little = order == '<'
    stamp, pos = _header_end(raw, little)
    return stamp, _TWIST[0 if little else 1].unpack_from(raw, _align(pos, 8))[5]
