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
A storm, then a dead range: how soon the robot.yaml pursuer stops (#43's bars).

    python bench/hostile.py [--runs 5] [--hogs 2]

Per run: a real-time pursuer (``config/robot.yaml``, reliable range QoS) follows
50 Hz ranges; a second process then sets ``gamma`` at 300 Hz (valid values,
alternating) or publishes odometry stamped an hour ahead at 1 kHz; 3 s later the
ranges stop. The figure is the wall time from the last range sent to the first
stop command received, beside ``--hogs`` busy processes (``yes``); the bar is
``range_timeout`` (0.5 s) + 0.1 s. Also the pursuer's log lines over the run. A
benchmark, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time

import ros_layer   # bench/ is this script's directory

STORM = """
import sys, time
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
rclpy.init()
node = rclpy.create_node('storm')
client = node.create_client(SetParameters, '/pursuer/set_parameters')
client.wait_for_service(60)
sent, start = 0, time.monotonic()
while time.monotonic() - start < float(sys.argv[1]):
    value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                           double_value=0.3 + 0.001 * (sent % 2))
    client.call_async(SetParameters.Request(parameters=[Parameter(name='gamma', value=value)]))
    sent += 1
    while time.monotonic() < start + sent / 300.0:
        rclpy.spin_once(node, timeout_sec=max(0.0, start + sent / 300.0 - time.monotonic()))
"""

FLOOD = """
import sys, time
import rclpy
from nav_msgs.msg import Odometry
from rangeguide_ros.nodes.messages import seconds_to_stamp
rclpy.init()
node = rclpy.create_node('flood')
pub = node.create_publisher(Odometry, 'odom', 10)
start, sent = time.monotonic(), 0
while time.monotonic() - start < float(sys.argv[1]):
    msg = Odometry()
    msg.header.stamp = seconds_to_stamp(time.time() + 3600.0)
    msg.pose.pose.orientation.w = 1.0
    pub.publish(msg)
    sent += 1
    while time.monotonic() < start + sent / 1000.0:
        pass
"""


def one_run(kind: str, domain: int) -> dict:
    """Run one storm; return the stop latency [s] and the pursuer's log lines."""
    pursuer = subprocess.Popen(
        [str(ros_layer.EXE / 'pursuer'), '--ros-args', '--params-file',
         str(ros_layer.CONFIG / 'robot.yaml'), '-p', 'range_qos:=reliable'],
        env=ros_layer.env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    driver = ros_layer.Driver(domain, stamped=True)
    driver.base_ns = time.time_ns()
    driver.wait_for_peer()
    sent = ros_layer._stream(driver, 50, 2.0, ros_layer.wavy)
    storm = subprocess.Popen([sys.executable, '-c', STORM if kind == 'parameters' else FLOOD,
                              '10'], env=ros_layer.env(domain))
    ros_layer._stream(driver, 50, 3.0, ros_layer.wavy, first=sent)
    last = time.monotonic()
    driver.answers.clear()
    while time.monotonic() < last + 5.0 and not any(
            m.twist.linear.x == 0.0 for _, m in driver.answers):
        driver.ex.spin_once(timeout_sec=0.005)
    stop = next((t for t, m in driver.answers if m.twist.linear.x == 0.0), math.nan)
    storm.wait(30)
    driver.close()
    pursuer.send_signal(2)
    _, err = pursuer.communicate(timeout=30)
    return {'stop_after_s': stop - last, 'log_lines': len(err.splitlines())}


def main() -> int:
    """Run the storms, print one line each and the worst."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=5)
    parser.add_argument('--hogs', type=int, default=2)
    args = parser.parse_args()
    hogs = ros_layer._yes(args.hogs)
    try:
        for kind in ('parameters', 'odometry an hour ahead'):
            stops = []
            for k in range(args.runs):
                r = one_run(kind, 96 + k % 4)
                stops.append(r['stop_after_s'])
                print(f'{kind} storm, run {k + 1}: stop {r["stop_after_s"]:.3f} s after the '
                      f'last range, {r["log_lines"]} log lines', flush=True)
            print(f'{kind}: worst {max(stops):.3f} s over {args.runs} runs beside {args.hogs} '
                  'busy processes (bar: 0.600 s)', flush=True)
    finally:
        for h in hogs:
            h.kill()
    return 0


if __name__ == '__main__':
    sys.exit(main())
