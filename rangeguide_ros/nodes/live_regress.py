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
Live regression: a recorded range stream into a running ``pursuer`` over DDS.

Used by ``regress --live``. The recorded range messages go out as recorded
(raw CDR) on the pursuer's range topic, one at a time: after each, the replay
waits for the pursuer's answer on ``guidance/command`` (stamped with the
range's stamp), so nothing is in flight that a queue could drop, whatever the
machine's load.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import TwistStamped
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Range

from ..bag.run import RecordedRun
from ..bag.storage import BagError
from ..core.guidance.controller import ControlOutput
from ..core.stamps import to_seconds

__all__ = ['live_decisions']


def live_decisions(run: RecordedRun, *, range_topic: str = 'range',
                   answer_topic: str = 'guidance/command', timeout: float = 5.0,
                   args: list[str] | None = None) -> tuple[list, int]:
    """
    Send the run's ranges to the running pursuer; return its decisions and the unanswered.

    :return: ([(log time, stamp, ControlOutput)] aligned with ``run.ranges``, count of
        ranges without an answer within ``timeout`` seconds).
    :raises BagError: if no pursuer listens on ``range_topic`` within 20 s.
    """
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    node = rclpy.create_node('regress_live', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    answers: dict[float, tuple[float, float]] = {}

    def on_answer(msg: TwistStamped) -> None:
        stamp = to_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)
        answers.setdefault(stamp, (msg.twist.linear.x, msg.twist.angular.z))
    node.create_subscription(TwistStamped, answer_topic, on_answer,
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(Range, range_topic,
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    try:
        deadline = time.monotonic() + 20.0
        while (pub.get_subscription_count() < 1
               or node.count_publishers(answer_topic) < 1) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if pub.get_subscription_count() < 1:
            raise BagError(f'no pursuer subscribes {node.resolve_topic_name(range_topic)} '
                           '(start one first: ros2 run rangeguide_ros pursuer ...)')
        end = time.monotonic() + 0.5
        while time.monotonic() < end:       # let the answer subscription match
            ex.spin_once(timeout_sec=0.05)
        missing = 0
        nan = math.nan
        decisions = []
        for (log, stamp, *_), raw in zip(run.ranges, run.raw_ranges):
            pub.publish(raw)
            deadline = time.monotonic() + timeout
            while stamp not in answers and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            v, u = answers.get(stamp, (nan, nan))
            missing += stamp not in answers
            decisions.append((log, stamp, ControlOutput(True, '', nan, nan, nan, v, u)))
        return decisions, missing
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
