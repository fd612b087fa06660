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
``replay``: publish a bag's topics over DDS in recorded order and timing.

The project's minimal stand-in for ``ros2 bag play``: messages go out as
recorded (raw CDR) with each topic's recorded QoS reliability and durability,
paced by their log times divided by ``--rate``; ``--clock`` publishes
``/clock`` from the log times (a recorded ``/clock`` topic is replayed as is).

``--duration S`` replays only the first S seconds of log time (as ``ros2 bag play
--playback-duration``).

``--await-reply TOPIC`` makes the replay lossless whatever the machine's load:
after each message it waits (up to ``--reply-timeout`` seconds) for one message
on TOPIC (the pursuer answers every range with one command), so at most one
message is in flight and no queue can overflow. Timing then follows the replies.
"""

from __future__ import annotations

from pathlib import Path
import signal
import sys
import time
from typing import Any, Sequence

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock as ClockMsg

from .messages import seconds_to_stamp
from .recorder import message_class
from .runtime import preflight, STOP_SIGNALS
from ..app.cli import Parser
from ..bag.storage import BagError, read_bag, read_qos, read_topics

__all__ = ['main', 'replay_bag']

LONG_GAP = 10.0     # [s] a wait for the next log time longer than this is said once
# [s] the longest single sleep: a stop signal the kernel hands to one of the DDS threads
# only sets Python's flag, which the main thread sees when its sleep ends
SLEEP_SLICE = 0.2


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt     # also out of a sleep through a long log-time gap


def _qos(profiles: list[dict]) -> QoSProfile:
    reliable = all(p.get('reliability', 'reliable') == 'reliable' for p in profiles)
    latched = any(p.get('durability') == 'transient_local' for p in profiles)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _reply_counter(node: Node, topic: str, timeout: float) -> list[int]:
    """Subscribe to ``topic`` (its type from the graph); return a one-element reply count."""
    name = node.resolve_topic_name(topic)
    deadline = time.monotonic() + timeout
    types: list[str] = []
    while not types and time.monotonic() < deadline:
        types = dict(node.get_topic_names_and_types()).get(name, [])
        if not types:
            rclpy.spin_once(node, timeout_sec=0.05)
    if not types:
        raise BagError(f'no publisher of {name} appeared within {timeout:g} s '
                       '(--await-reply needs the node under test running)')
    count = [0]

    def on_reply(_: bytes) -> None:
        count[0] += 1
    sub = node.create_subscription(message_class(types[0]), name, on_reply,
                                   QoSProfile(depth=1000,
                                              reliability=ReliabilityPolicy.RELIABLE),
                                   raw=True)
    while sub.get_publisher_count() < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)     # matched, so the first reply is heard
    return count


def _sleep_until(end: float) -> None:
    """Sleep until the monotonic time ``end`` [s] in slices that a stop signal ends."""
    while (left := end - time.monotonic()) > 0:
        time.sleep(min(left, SLEEP_SLICE))


def replay_bag(node: Node, bag: Path, *, rate: float = 1.0, topics: Sequence[str] | None = None,
               clock: bool = False, wait_for_subscribers: int = 0,
               qos_by_topic: dict[str, list[dict]] | None = None,
               await_reply: str | None = None, reply_timeout: float = 5.0,
               duration: float | None = None) -> int:
    """
    Publish the bag's messages from ``node``; return how many were published.

    :param rate: speed-up over recorded timing; 0 publishes as fast as possible.
    :param topics: only these topics (default: all).
    :param clock: also publish ``/clock`` from the log times.
    :param wait_for_subscribers: before starting, wait (up to 10 s) for this many
        subscribers on every replayed topic.
    :param await_reply: after each message wait for one message on this topic.
    :param reply_timeout: longest wait for a reply [s]; a missing one is logged.
    :param duration: replay only messages within this many seconds of the first [s].
    """
    available = read_topics(bag)
    chosen = list(available) if topics is None else [t for t in topics if t in available]
    missing = sorted(set(topics or ()) - set(available))
    if missing:
        raise BagError(f'{bag}: no topic(s) {", ".join(missing)} in the bag')
    qos_by_topic = qos_by_topic or {}
    pubs = {t: node.create_publisher(message_class(available[t]), t,
                                     _qos(qos_by_topic.get(t, [])))
            for t in chosen}
    clock_pub = node.create_publisher(ClockMsg, '/clock', 10) if clock else None
    deadline = time.monotonic() + 10.0
    while wait_for_subscribers and time.monotonic() < deadline and any(
            p.get_subscription_count() < wait_for_subscribers for p in pubs.values()):
        time.sleep(0.05)
    replies = _reply_counter(node, await_reply, 10.0) if await_reply else None
    start_wall: float | None = None
    first: int | None = None
    count = missing = 0
    for topic, _, log_time, data in read_bag(bag, chosen):
        if first is None:
            first, start_wall = log_time, time.monotonic()
        if duration is not None and (log_time - first) * 1e-9 > duration:
            break
        if rate > 0:
            due = start_wall + (log_time - first) * 1e-9 / rate
            delay = due - time.monotonic()
            if delay > LONG_GAP:
                node.get_logger().info(f'{delay:.0f} s until message {count + 1} (a gap in the '
                                       'log times): waiting; Ctrl-C or SIGTERM stops')
            _sleep_until(due)
        if clock_pub is not None:
            clock_pub.publish(ClockMsg(clock=seconds_to_stamp(log_time * 1e-9)))
        pubs[topic].publish(data)
        count += 1
        if replies is not None:
            deadline = time.monotonic() + reply_timeout
            while replies[0] < count - missing and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.01)
            if replies[0] < count - missing:
                missing += 1
                node.get_logger().warning(f'no reply on {await_reply} to message {count} '
                                          f'within {reply_timeout:g} s')
    return count


def main(args: list[str] | None = None) -> int:
    """Entry point of ``replay``."""
    argv = sys.argv if args is None else args
    preflight(argv, 'replay')
    parser = Parser(prog='replay', description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', type=Path)
    parser.add_argument('--rate', type=float, default=1.0, help='speed-up; 0: as fast as possible')
    parser.add_argument('--topics', nargs='+', help='replay only these topics')
    parser.add_argument('--clock', action='store_true', help='publish /clock from log times')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N')
    parser.add_argument('--await-reply', metavar='TOPIC',
                        help='after each message, wait for one message on TOPIC (lossless)')
    parser.add_argument('--reply-timeout', type=float, default=5.0, metavar='S')
    parser.add_argument('--duration', type=float, metavar='S',
                        help='replay only the first S seconds of log time')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    if not options.rate >= 0:
        parser.error('--rate must be >= 0')
    if not options.reply_timeout > 0:
        parser.error('--reply-timeout must be > 0')
    if options.duration is not None and not options.duration > 0:
        parser.error('--duration must be > 0')
    for sig in STOP_SIGNALS:
        signal.signal(sig, _interrupt)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('replay')
    try:
        n = replay_bag(node, options.bag, rate=options.rate, topics=options.topics,
                       clock=options.clock, wait_for_subscribers=options.wait_for_subscribers,
                       qos_by_topic=read_qos(options.bag), await_reply=options.await_reply,
                       reply_timeout=options.reply_timeout, duration=options.duration)
        node.get_logger().info(f'published {n} messages from {options.bag}')
        time.sleep(0.5)  # let reliable writers deliver the tail before the node goes
        return 0
    except BagError as err:
        print(f'replay: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        node.get_logger().info('stopped by a signal')
        return 0
    finally:
        for sig in STOP_SIGNALS:          # a second signal must not cut the shutdown short
            signal.signal(sig, signal.SIG_IGN)
        node.destroy_node()
        rclpy.try_shutdown()
