"""Live regression: ``replay`` drives a running ``pursuer`` over DDS from a reference bag."""

import signal
import subprocess
import time

from conftest import CONFIG, executable, isolate_dds, node_env, ROOT
from geometry_msgs.msg import TwistStamped
import pytest
from rangeguide_ros.bag.storage import deserialize, read_bag
import rclpy
from rclpy.executors import SingleThreadedExecutor

pytestmark = pytest.mark.slow  # node processes over DDS

EXE = executable('')


def test_replayed_ranges_make_the_live_pursuer_repeat_the_recorded_commands():
    domain = isolate_dds(30)
    env = node_env(domain)
    bag = ROOT / 'bags' / 'paper_maneuver'
    recorded = {}
    for _, msgtype, _, data in read_bag(bag, ['/guidance/command']):
        m = deserialize(data, msgtype)
        recorded[(m.header.stamp.sec, m.header.stamp.nanosec)] = (m.twist.linear.x,
                                                                  m.twist.angular.z)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(domain))
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node('checker', context=context)
    executor.add_node(node)
    live = {}
    node.create_subscription(TwistStamped, 'guidance/command', lambda m: live.__setitem__(
        (m.header.stamp.sec, m.header.stamp.nanosec), (m.twist.linear.x, m.twist.angular.z)),
        10_000)     # deeper than the 7501 commands it counts: a slow checker loses none
    pursuer = subprocess.Popen([str(EXE / 'pursuer'), '--ros-args', '--params-file',
                                str(CONFIG / 'paper_maneuver.yaml')], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    replay = None
    try:
        deadline = time.monotonic() + 20
        while node.count_publishers('guidance/command') < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # paced by the pursuer's replies: lossless however busy the machine is
        replay = subprocess.Popen([str(EXE / 'replay'), str(bag), '--topics', '/range',
                                   '--rate', '0', '--wait-for-subscribers', '1',
                                   '--await-reply', 'guidance/command'], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while replay.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.02)
        out, err = replay.communicate(timeout=10)
        assert replay.returncode == 0, err
        same = sum(live.get(k) == v for k, v in recorded.items())
        assert 'no reply' not in err, err[-2000:]
        assert same == len(recorded), f'{same} of {len(recorded)} commands repeated'
    finally:
        pursuer.send_signal(signal.SIGINT)
        pursuer.wait(timeout=10)
        if replay is not None and replay.poll() is None:
            replay.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
