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
``recorder``: writes topics to a rosbag2 directory (MCAP storage, CDR, version 9).

Each topic in ``topics`` is subscribed as soon as a publisher reveals its type,
with the publishers' reliability (and durability: transient local when every
publisher offers it, so a latched history arrives too), and its messages are written raw (CDR bytes
as received) with the node clock as log time, together with the publishers'
offered QoS and the type hash. Chunks are flushed (and fsynced) every
``flush_period`` of steady (wall) time, so a SIGKILL or power loss takes at most
the messages of that last period; ``repair`` restores such a bag. On SIGINT or
SIGTERM the bag is finished.
Received and written counts per topic go to ``/diagnostics`` and the log at exit.

A write that fails (disk full, file-size limit, I/O error) ends the writing, not
the node: the bag is kept as of its last flush and finished there (readable
without ``repair``), ``metadata.yaml`` holds the true counts, one ERROR says what
was lost, ``/diagnostics`` reports ERROR from then on, and the process exits
with code 1.
"""

from __future__ import annotations

from collections import Counter
import importlib
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty

from .ros_params import declare_specs
from .runtime import run_nodes
from ..bag.storage import BagError, BagWriteError, BagWriter
from ..params.param_spec import RECORDER_PARAMS

__all__ = ['READY_TOPIC', 'RecorderNode', 'main', 'message_class', 'qos_to_dict']

# advertised (one latched std_msgs/Empty) once every recorded topic is subscribed
READY_TOPIC = 'recorder/ready'
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


def message_class(msgtype: str) -> type:
    """Return the Python class of ``pkg/msg/Type``."""
    pkg, _, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _duration(d: Duration) -> dict[str, int]:
    sec, nsec = divmod(d.nanoseconds, 1_000_000_000)
    return {'sec': int(sec), 'nsec': int(nsec)}


def qos_to_dict(q: QoSProfile) -> dict[str, Any]:
    """Return a QoS profile in rosbag2 version-9 metadata form."""
    return {
        'history': q.history.name.lower(), 'depth': q.depth,
        'reliability': q.reliability.name.lower(), 'durability': q.durability.name.lower(),
        'deadline': _duration(q.deadline), 'lifespan': _duration(q.lifespan),
        'liveliness': q.liveliness.name.lower(),
        'liveliness_lease_duration': _duration(q.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': q.avoid_ros_namespace_conventions,
    }


class RecorderNode(Node):
    """Record topics to MCAP, never dropping a received message silently."""

    def __init__(self, **kwargs: Any) -> None:
        """Declare parameters, open the bag, start discovering topics."""
        super().__init__('recorder', **kwargs)
        p = declare_specs(self, RECORDER_PARAMS, read_only=True)  # start-up only
        self._period = p['flush_period']
        self._bag = BagWriter(p['path'], message_indexes=p['message_indexes'])
        self._pending = {self.resolve_topic_name(t) for t in p['topics']}
        self.received: Counter[str] = Counter()
        self.written: Counter[str] = Counter()
        self._subs: list[Any] = []
        self.skipped: dict[str, str] = {}     # topic -> type it could not record
        self._ready: Any = None
        self.failure: str | None = None
        self.exit_code = 0
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 1)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.05, self._discover, clock=steady)
        self.create_timer(self._period, self._flush, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.get_logger().info(f'recording {len(self._pending)} topics to {p["path"]}')
        self._discover()

    def _discover(self) -> None:
        if self.failure is not None:
            return
        if not self._pending:
            self._announce_ready()
            return
        types = dict(self.get_topic_names_and_types())
        for topic in sorted(self._pending):
            infos = self.get_publishers_info_by_topic(topic)
            if topic not in types or not infos:
                continue
            msgtype = types[topic][0]
            offered = [i.qos_profile for i in infos]
            try:
                cls = message_class(msgtype)
                self._bag.add_topic(topic, msgtype, [qos_to_dict(q) for q in offered])
            except BagWriteError as err:
                self._failed(err)
                return
            except (BagError, ImportError, AttributeError, ValueError) as err:
                # a type this machine or the bag library cannot describe: skip the topic,
                # keep the recording
                self._pending.discard(topic)
                self.skipped[topic] = msgtype
                self.get_logger().warning(f'{topic}: not recorded ({err})')
                continue
            best_effort = any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered)
            # as rosbag2: transient local when every publisher keeps its history (the
            # pursuer's guidance/events: the recording then holds them from its start),
            # deep enough for the whole history to arrive at once
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST,
                             depth=max([1000] + [q.depth for q in offered] if latched else [1000]),
                             reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                          else ReliabilityPolicy.RELIABLE),
                             durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                         else DurabilityPolicy.VOLATILE))
            self._subs.append(self.create_subscription(
                cls, topic, lambda data, t=topic: self._on_message(t, data), qos, raw=True))
            self._pending.discard(topic)
        self._announce_ready()

    def _announce_ready(self) -> None:
        """
        Advertise ``recorder/ready`` once every topic is subscribed and matched.

        A lockstep plant with ``wait_for_recorder`` starts only then, so no first
        message of a recorded topic is published before the recorder hears it.
        """
        if self._ready is not None or self._pending:
            return
        if any(sub.get_publisher_count() == 0 for sub in self._subs):
            return
        self._ready = self.create_publisher(Empty, READY_TOPIC, LATCHED)
        self._ready.publish(Empty())
        self.get_logger().info(f'all {len(self._subs)} topics subscribed: ready')

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1
        if self.failure is not None:
            return
        try:
            self._bag.write(topic, self.get_clock().now().nanoseconds, data)
        except BagWriteError as err:
            self._failed(err)
            return
        self.written[topic] += 1

    def _flush(self) -> None:
        if self.failure is None:
            try:
                self._bag.flush()
            except BagWriteError as err:
                self._failed(err)

    def _failed(self, err: BagWriteError) -> None:
        """Stop writing: the bag holds what was flushed; say once what is lost."""
        self.failure = str(err)
        self.exit_code = 1
        kept = self._bag.flushed_counts
        for topic in self.written:
            self.written[topic] = kept.get(topic, 0)
        lost = sum(self.received.values()) - sum(kept.values())
        self.get_logger().error(
            f'{self.failure}: recording stopped; {sum(kept.values())} messages kept, '
            f'{lost} of {sum(self.received.values())} received so far lost, and every later '
            'one will be (counts in /diagnostics)')

    def counts(self) -> dict[str, tuple[int, int]]:
        """Return ``{topic: (received, written)}``: written = in the bag on disk."""
        return {t: (self.received[t], self.written[t]) for t in sorted(self._bag.topics)}

    def _publish_diagnostics(self) -> None:
        lost = sum(self.received.values()) - sum(self.written.values())
        ok = lost == 0 and self.failure is None
        status = DiagnosticStatus(name=f'{self.get_name()}: recorder', hardware_id='none',
                                  level=DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR,
                                  message='recording' if ok else
                                  f'{lost} not written' + (f'; {self.failure}'
                                                           if self.failure else ''))
        status.values = [KeyValue(key=f'{t} received/written', value=f'{r}/{w}')
                         for t, (r, w) in self.counts().items()]
        status.values += [KeyValue(key='waiting for', value=', '.join(sorted(self._pending))),
                          KeyValue(key='not recordable', value=', '.join(
                              f'{t} ({m})' for t, m in sorted(self.skipped.items())))]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def on_exit(self) -> None:
        """Finish the bag and log what was received and written per topic."""
        if self.failure is None:
            try:
                self._bag.close()
            except BagWriteError as err:
                self._failed(err)
        for topic, (r, w) in self.counts().items():
            self.get_logger().info(f'{topic}: received {r}, written {w}')
        if self._pending:
            self.get_logger().warning(f'never seen: {", ".join(sorted(self._pending))}')


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM."""
    return run_nodes([RecorderNode], args)
