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
Profile the pursuer's work per range reading, in process (``make bench``: ``profiles``).

A PursuerNode (default parameters, reliable range) gets 12 000 readings of a
1 kHz stream straight into its subscription callback; 2 000 warm it up, 5 000
are timed, 5 000 run under cProfile. Prints ``us_per_reading`` and the five
largest own-time rows as ``row CALLS TOTTIME SHARE FUNCTION``.
"""

import cProfile
import pstats
import time

from rangeguide_ros.nodes.pursuer import PursuerNode
import rclpy
from ros_layer import top_rows   # bench/ is this script's directory
from sensor_msgs.msg import Range


def main() -> None:
    """Feed the readings, time them, profile them, print the rows."""
    rclpy.init(args=['profile', '--ros-args', '-p', 'range_qos:=reliable',
                     '-p', 'range_timeout:=60.0', '--log-level', 'error'])
    node = PursuerNode()
    base = node.get_clock().now().nanoseconds - 20 * 10 ** 9
    msgs = []
    for i in range(12_000):
        msg = Range(range=5.0 + 0.001 * (i % 1000), min_range=0.05, max_range=100.0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(base + i * 10 ** 6, 10 ** 9)
        msgs.append(msg)
    for msg in msgs[:2000]:
        node._on_range(msg)
    t0 = time.perf_counter()
    for msg in msgs[2000:7000]:
        node._on_range(msg)
    print(f'us_per_reading {(time.perf_counter() - t0) / 5000 * 1e6:.2f}')
    prof = cProfile.Profile()
    prof.enable()
    for msg in msgs[7000:]:
        node._on_range(msg)
    prof.disable()
    for row in top_rows(pstats.Stats(prof)):
        print(f'row {row["calls"]} {row["tottime_s"]:.4f} {row["share"]:.4f} {row["function"]}')
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
