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
The pursuer's outputs: its machine's actions as ROS messages.

:class:`GuidanceOutputs` owns the pursuer's publishers and turns a
:class:`~rangeguide_ros.core.guidance.events.Command` into ``cmd_vel`` (first,
as cheaply as possible) and the beliefs behind it (``guidance/state``,
``guidance/command``, ``guidance/target_estimate`` at most 10 Hz of stamps;
built only when someone listens), events into their recorded form on
``guidance/events`` (one line each, sent together at each watchdog check: one
message per event would cost the pursuer a fifth more CPU per range) and a
:class:`~rangeguide_ros.core.guidance.machine.Health` into ``/diagnostics``.
"""

from __future__ import annotations

from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Twist, TwistStamped, Vector3Stamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from .messages import listened, stamp_to_seconds
from ..core.guidance.events import Command, encode, Event, Level, Log
from ..core.guidance.machine import Health

__all__ = ['EVENTS_HISTORY', 'GuidanceOutputs', 'PUBLISHED']

PUBLISHED = ('cmd_vel', 'guidance/state', 'guidance/command', 'guidance/target_estimate',
             'guidance/events', '/diagnostics')
# messages of events kept for a late subscriber: a minute of watchdog periods (at 1 kHz of
# ranges about 10 MB; a recorder subscribes within seconds of the pursuer's start)
EVENTS_HISTORY = 1200
EVENTS_BATCH = 1000      # events in one message at most (else one per watchdog check)
EVENTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=EVENTS_HISTORY,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


class GuidanceOutputs:
    """
    The pursuer's publishers and the messages its actions become.

    :param node: the pursuer node.
    :param stamped: ``cmd_vel`` is ``TwistStamped`` (else ``Twist``).
    :param relative_position: where the estimator believes the target is (or None).
    """

    def __init__(self, node: Node, stamped: bool,
                 relative_position: Callable[[], tuple[float, float] | None]) -> None:
        """Create the publishers."""
        self._node = node
        self.stamped = stamped
        self._relative = relative_position
        self.cmd_vel = node.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', 10)
        self._state = node.create_publisher(Vector3Stamped, 'guidance/state', 10)
        self._command = node.create_publisher(TwistStamped, 'guidance/command', 10)
        self._belief = node.create_publisher(PointStamped, 'guidance/target_estimate', 10)
        self._events = node.create_publisher(String, 'guidance/events', EVENTS_QOS)
        self._diagnostics = node.create_publisher(DiagnosticArray, '/diagnostics', 1)
        self._last_belief = -float('inf')
        self.events = 0       # events recorded so far (the next one's number)
        self._batch: list[tuple[int, Event]] = []

    def log(self, action: Log) -> None:
        """Write a log line of the machine's at its level."""
        log = self._node.get_logger()
        # rclpy refuses one call site logging at several severities: one site each
        if action.level == Level.ERROR:
            log.error(action.text)
        elif action.level == Level.WARN:
            log.warning(action.text)
        else:
            log.info(action.text)

    def event(self, event: Event) -> None:
        """Record ``event``, numbered; it is encoded and sent with the next flush."""
        self._batch.append((self.events, event))
        self.events += 1
        if len(self._batch) >= EVENTS_BATCH:
            self.flush()

    def flush(self) -> None:
        """
        Publish the events recorded since the last flush, one line each, in one message.

        Encoding here, not at each event, keeps it off the path from a range to its command.
        """
        if self._batch:
            self._events.publish(String(data='\n'.join(encode(n, e) for n, e in self._batch)))
            self._batch = []

    def command(self, command: Command, stamp: Any, frame_id: str, stamp_now: bool) -> None:
        """
        Send ``command`` stamped ``stamp`` (a ``builtin_interfaces/Time``) in ``frame_id``.

        :param stamp_now: a stamped ``cmd_vel`` carries the time it is sent instead.
        """
        out = command.output
        twist = Twist()
        twist.linear.x = out.speed
        twist.angular.z = out.turn_rate
        if command.why == 'exit':         # the last stop: cmd_vel only, beliefs are over
            sent = TwistStamped(twist=twist)
            sent.header.stamp, sent.header.frame_id = stamp, frame_id
            self.cmd_vel.publish(sent if self.stamped else twist)
            return
        if not self.stamped:
            self.cmd_vel.publish(twist)
        state, beliefs = listened(self._state), listened(self._belief)
        wanted = listened(self._command)
        if not (self.stamped or wanted or state or beliefs):
            return      # nobody reads the beliefs: build nothing more
        cmd = TwistStamped(twist=twist)
        cmd.header.stamp = stamp
        cmd.header.frame_id = frame_id
        if self.stamped:
            sent = TwistStamped(twist=twist)
            sent.header.stamp = self._node.get_clock().now().to_msg() if stamp_now else stamp
            sent.header.frame_id = frame_id
            self.cmd_vel.publish(sent)
        if state:
            belief = Vector3Stamped(header=cmd.header)
            belief.vector.x, belief.vector.y = out.d_hat, out.d_dot_hat
            belief.vector.z = out.sigma
            self._state.publish(belief)
        if wanted:
            self._command.publish(cmd)
        if beliefs:
            self._publish_belief(cmd.header)

    def _publish_belief(self, header: Any) -> None:
        """Where the estimator believes the target is, at most 10 Hz of stamps."""
        t = stamp_to_seconds(header.stamp)
        if not t >= self._last_belief + 0.1 and t >= self._last_belief:
            return
        rel = self._relative()
        if rel is None:
            return
        self._last_belief = t
        point = PointStamped(header=header)
        point.point.x, point.point.y = rel
        self._belief.publish(point)

    def bare_stop(self) -> None:
        """Publish a zero command with nothing else (when everything else failed)."""
        self.cmd_vel.publish(TwistStamped() if self.stamped else Twist())

    def health(self, name: str, health: Health) -> None:
        """Publish ``health`` as one ``DiagnosticStatus`` named ``name``."""
        status = DiagnosticStatus(name=name, hardware_id='none', level=bytes([int(health.level)]),
                                  message=health.message)
        status.values = [KeyValue(key=k, value=v) for k, v in health.values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._diagnostics.publish(arr)
