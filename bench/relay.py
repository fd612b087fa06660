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
Bench baseline: a bare relay node, Range in -> Twist out, same QoS as the pursuer.

``RANGEGUIDE_EXECUTOR`` selects its executor as it does the package's nodes'
(``single``: the SingleThreadedExecutor that ``rclpy.spin`` uses; ``events``).
"""

import sys

from geometry_msgs.msg import Twist
from rangeguide_ros.nodes.messages import qos_by_name
from rangeguide_ros.nodes.runtime import make_executor, WAKE_PERIOD
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import Range


class Relay(Node):
    """Answer every range with a Twist carrying it, nothing else."""

    def __init__(self) -> None:
        """Create the topics."""
        super().__init__('relay')
        self._pub = self.create_publisher(Twist, 'cmd_vel', 10)
        self.create_subscription(Range, 'range', self._on_range, qos_by_name('reliable'))

    def _on_range(self, msg: Range) -> None:
        out = Twist()
        out.linear.x = 0.5
        out.angular.z = float(msg.range)
        self._pub.publish(out)


def main() -> None:
    """Spin the relay."""
    rclpy.init(args=sys.argv)
    node = Relay()
    executor = make_executor()
    executor.add_node(node)
    try:
        while True:
            executor.spin_once(timeout_sec=WAKE_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
