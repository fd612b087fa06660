"""Load: a 1 kHz range stream for 60 s into a pursuer process and a recorder process."""

import re
import signal
import subprocess
import time

from conftest import executable, isolate_dds, node_env
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from rangeguide_ros.nodes.messages import qos_by_name
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Range

EXE = executable('')
RATE, SECONDS = 1000, 60


def test_1khz_for_60_s_without_backlog_growth_and_every_message_recorded(tmp_path, capsys):
    domain = isolate_dds(40)
    env = node_env(domain)
    bag = tmp_path / 'load'
    pursuer = subprocess.Popen([str(EXE / 'pursuer'), '--ros-args', '-p', 'range_qos:=reliable',
                                '-p', 'range_timeout:=60.0'], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    recorder = subprocess.Popen([str(EXE / 'recorder'), '--ros-args', '-p', f'path:={bag}',
                                 '-p', 'topics:=[range, cmd_vel]'], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(domain))
    node = rclpy.create_node('load', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    replies = []
    node.create_subscription(Twist, 'cmd_vel', lambda m: replies.append(1), 1000)
    recorder_counts = {}

    def on_diag(msg):
        for status in msg.status:
            if status.name.endswith('recorder'):
                recorder_counts.update({kv.key: kv.value for kv in status.values})
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    pub = node.create_publisher(Range, 'range', qos_by_name('reliable'))
    try:
        deadline = time.monotonic() + 30
        while (pub.get_subscription_count() < 2 or node.count_publishers('cmd_vel') < 1
               or node.count_subscribers('cmd_vel') < 2) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        lag = []
        start = time.monotonic()
        for i in range(RATE * SECONDS):
            msg = Range(range=5.0 + 0.001 * (i % 1000), min_range=0.05, max_range=100.0)
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 10 ** 9)
            pub.publish(msg)
            if i % 5 == 0:                   # paced in 5 ms steps: a 1 kHz stream, not bursts
                ex.spin_once(timeout_sec=0.0)
                while time.monotonic() < start + (i + 1) / RATE:
                    ex.spin_once(timeout_sec=0.001)
            if i % RATE == RATE - 1:
                lag.append(i + 1 - len(replies))
        deadline = time.monotonic() + 20
        while len(replies) < RATE * SECONDS and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - start
        with capsys.disabled():
            print(f'\nload: {RATE * SECONDS} ranges in {wall:.1f} s, {len(replies)} commands; '
                  f'lag per second (sent - answered): max {max(lag)}, last 10 s {lag[-10:]}')
        assert len(replies) == RATE * SECONDS
        # no backlog growth: the lag stays bounded and does not trend up
        assert max(lag) <= 1000
        assert max(lag[-20:]) <= max(lag[:20]) + 200
        # the recorder reports its counts in /diagnostics: let it take in the tail first
        done = f'{RATE * SECONDS}/{RATE * SECONDS}'
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (
                recorder_counts.get('/range received/written') == done
                and recorder_counts.get('/cmd_vel received/written') == done):
            ex.spin_once(timeout_sec=0.1)
        recorder.send_signal(signal.SIGINT)
        _, err = recorder.communicate(timeout=30)
        match = {t: re.search(rf'{t}: received (\d+), written (\d+)', err)
                 for t in ('/range', '/cmd_vel')}
        for topic, m in match.items():
            assert m is not None, err[-2000:]
            assert int(m.group(1)) == int(m.group(2)) == RATE * SECONDS, (topic, m.group(0))
    finally:
        for p in (pursuer, recorder):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
