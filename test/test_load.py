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
Load: a sustained range stream into a pursuer process and a recorder process.

Only properties that hold at any machine load are asserted: every command is
finite and within the pursuer's bounds, the recorder writes every message it
received (the counts it reports equal the messages in the bag), and the
pursuer's memory stays bounded. How many messages arrive, and how late, depends
on the machine: those figures are ``make bench`` (bench/RESULTS.md, "Load").
"""

import math
from pathlib import Path
import re
import signal
import subprocess
import time

from conftest import DdsPeer, executable, isolate_dds, node_env
from geometry_msgs.msg import Twist
import pytest
from rangeguide_ros.bag.storage import read_bag
from rangeguide_ros.nodes.messages import qos_by_name
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Range

pytestmark = pytest.mark.slow  # node processes under a sustained stream

EXE = executable('')
RATE, SECONDS = 1000, 10


def _rss_kib(pid: int) -> int:
    text = Path(f'/proc/{pid}/status').read_text()
    return int(re.search(r'VmRSS:\s+(\d+) kB', text).group(1))


def test_sustained_stream_commands_stay_bounded_and_recorder_writes_what_it_received(
        tmp_path):
    domain = isolate_dds(5)
    env = node_env(domain)
    bag = tmp_path / 'load'
    pursuer = subprocess.Popen([str(EXE / 'pursuer'), '--ros-args', '-p', 'range_qos:=reliable',
                                '-p', 'range_timeout:=60.0'], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    recorder = subprocess.Popen([str(EXE / 'recorder'), '--ros-args', '-p', f'path:={bag}',
                                 '-p', 'topics:=[range, cmd_vel]'], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peer = DdsPeer('load', domain)
    node, ex = peer.node, peer.executor
    replies = []
    node.create_subscription(Twist, 'cmd_vel', lambda m: replies.append(
        (m.linear.x, m.angular.z)), QoSProfile(history=HistoryPolicy.KEEP_LAST,
                                               depth=RATE * SECONDS,
                                               reliability=ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(Range, 'range', qos_by_name('reliable'))
    try:
        deadline = time.monotonic() + 60
        while (pub.get_subscription_count() < 2 or node.count_publishers('cmd_vel') < 1
               or node.count_subscribers('cmd_vel') < 2) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 2, 'pursuer and recorder never subscribed'
        rss = [_rss_kib(pursuer.pid)]
        start = time.monotonic()
        for i in range(RATE * SECONDS):
            msg = Range(range=5.0 + 0.001 * (i % 1000), min_range=0.05, max_range=100.0)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 10 ** 9)
            pub.publish(msg)
            if i % 5 == 0:                   # paced in 5 ms steps
                ex.spin_once(timeout_sec=0.0)
                while time.monotonic() < start + (i + 1) / RATE:
                    ex.spin_once(timeout_sec=0.001)
            if i % RATE == RATE - 1:
                rss.append(_rss_kib(pursuer.pid))
        for _ in range(100):                 # take in what has arrived (no count asserted)
            ex.spin_once(timeout_sec=0.01)
        assert pursuer.poll() is None, pursuer.communicate()[1][-2000:]
        assert replies, 'the pursuer answered nothing'
        # every command finite and within bounds: speed 0.5 m/s, |u| <= umax = 1 rad/s
        assert all(math.isfinite(v) and math.isfinite(u) and v in (0.0, 0.5) and abs(u) <= 1.0
                   for v, u in replies)
        # bounded memory: the queues are bounded, so the footprint must not creep
        assert max(rss) - rss[0] < 50 * 1024, rss
        # the recorder's counts agree with its bag whenever it stops: no drain needed
        recorder.send_signal(signal.SIGINT)
        _, err = recorder.communicate(timeout=60)
        assert recorder.returncode == 0, err[-2000:]
        counts = {t: (int(a), int(b)) for t, a, b in re.findall(
            r'(/\w+): received (\d+), written (\d+)', err)}
        assert set(counts) == {'/range', '/cmd_vel'}, err[-2000:]
        in_bag = {'/range': 0, '/cmd_vel': 0}
        for topic, *_ in read_bag(bag):
            in_bag[topic] += 1
        for topic, (received, written) in counts.items():
            assert received == written == in_bag[topic] > 0, (
                topic, received, written, in_bag[topic])
    finally:
        for p in (pursuer, recorder):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        peer.close()
