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

"""Conversions between ROS messages and core values (SI units, seconds as floats)."""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.publisher import Publisher
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy

from ..core.kinematics import UnicycleState, yaw_of
from ..core.stamps import from_seconds, to_seconds

__all__ = ['frame', 'listened', 'odometry', 'pose_stamped', 'qos_by_name', 'qos_summary',
           'queued', 'state_from_odometry',
           'stamp_to_seconds', 'seconds_to_stamp', 'yaw_of']


def listened(publisher: Publisher) -> bool:
    """
    Tell whether anything subscribes to ``publisher`` (a cheap graph query, ~1 us).

    Topics nobody reads are not built or published: a message costs 10-30 us
    to build and send, and one no one matched would be lost anyway.
    """
    return publisher.get_subscription_count() > 0


def seconds_to_stamp(t: float) -> Time:
    """Return a ``builtin_interfaces/Time`` for t [s] (t >= 0)."""
    sec, nanosec = from_seconds(t)
    return Time(sec=sec, nanosec=nanosec)


def stamp_to_seconds(stamp: Time) -> float:
    """Return a stamp as seconds [s]."""
    return to_seconds(stamp.sec, stamp.nanosec)


def odometry(state: UnicycleState, turn_rate: float, stamp: Time, frame_id: str,
             child_frame_id: str) -> Odometry:
    """Return ground-truth odometry of a unicycle state (planar: yaw only)."""
    msg = Odometry()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    _set_pose(msg.pose.pose, state)
    msg.twist.twist.linear.x = state.v
    msg.twist.twist.angular.z = turn_rate
    return msg


def pose_stamped(state: UnicycleState, stamp: Time, frame_id: str) -> PoseStamped:
    """Return the planar pose of a unicycle state (what Foxglove's 3D panel draws)."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    _set_pose(msg.pose, state)
    return msg


def _set_pose(pose: Any, state: UnicycleState) -> None:
    """Write a planar state's position and yaw into a ``geometry_msgs/Pose``."""
    pose.position.x = state.x
    pose.position.y = state.y
    pose.orientation.z = math.sin(state.theta / 2.0)
    pose.orientation.w = math.cos(state.theta / 2.0)


def state_from_odometry(msg: Odometry) -> UnicycleState:
    """Return the planar state carried by an odometry message."""
    q = msg.pose.pose.orientation
    return UnicycleState(msg.pose.pose.position.x, msg.pose.pose.position.y,
                         yaw_of(q.x, q.y, q.z, q.w), msg.twist.twist.linear.x)


def qos_by_name(name: str) -> QoSProfile:
    """
    Return the range QoS: ``sensor_data`` (best effort, depth 5) or ``reliable``.

    ``reliable`` keeps the last 100 samples, so a burst (a replay, a busy
    executor) is queued rather than overwritten.
    """
    if name == 'sensor_data':
        return qos_profile_sensor_data
    return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def qos_summary(q: QoSProfile) -> str:
    """Return a QoS profile in one line: reliability, durability, history and depth."""
    return (f'{q.reliability.name.lower()}, {q.durability.name.lower()}, '
            f'{q.history.name.lower()} {q.depth}')


def frame(namespace: str, name: str) -> str:
    """
    Resolve a frame id parameter like a topic name (REP 105, namespace-aware).

    ``/world`` -> ``world``; ``pursuer/base_link`` in namespace ``/r1`` ->
    ``r1/pursuer/base_link``; an empty name stays empty.
    """
    if not name or name.startswith('/'):
        return name.lstrip('/')
    ns = namespace.strip('/')
    return f'{ns}/{name}' if ns else name


def queued(subscription: Any, msg_type: type, limit: int) -> list[Any]:
    """Take up to ``limit`` messages already queued on ``subscription``, oldest first."""
    taken_all: list[Any] = []
    handle = subscription.handle
    while len(taken_all) < limit:
        with handle:
            taken = handle.take_message(msg_type, False)
        if taken is None:
            break
        taken_all.append(taken[0])
    return taken_all
