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

"""Live regression: ``replay`` drives a running ``pursuer`` over DDS from a reference bag."""

import signal
import subprocess
import time

from conftest import CONFIG, DdsPeer, executable, isolate_dds, node_env, ROOT
from geometry_msgs.msg import TwistStamped
import pytest
from rangeguide_ros.bag.storage import deserialize, read_bag
from std_msgs.msg import Empty

pytestmark = pytest.mark.slow  # node processes over DDS

EXE = executable('')


def test_replayed_ranges_make_the_live_pursuer_repeat_the_recorded_commands():
    """
    Every recorded command of the first 75 s comes back from a live pursuer fed the ranges.

    Lossless on a loaded machine by construction: the checker echoes each command
    it hears on ``guidance/checked`` and the replay awaits that echo, so neither the
    pursuer nor the checker ever has more than one message in flight; the replay
    publishes ``/clock`` and the pursuer runs on it (as with ``ros2 bag play
    --clock``), so a replay stalled by the load is a paused simulation, not a
    silence the steady-clock watchdog would act on. The first 75 s of the 150 s bag
    (``--duration``): the approach, the entry into the sliding mode (about 51 s) and
    24 s on it; the whole bag is regressed offline (test_reference_bags.py).
    """
    domain = isolate_dds(30)
    env = node_env(domain)
    bag = ROOT / 'bags' / 'paper_maneuver'
    recorded, window = {}, 75.01       # [s]: off the 50 Hz grid, no tie at its edge
    for _, msgtype, _, data in read_bag(bag, ['/guidance/command']):
        m = deserialize(data, msgtype)
        if m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 > window:
            break
        recorded[(m.header.stamp.sec, m.header.stamp.nanosec)] = (m.twist.linear.x,
                                                                  m.twist.angular.z)
    peer = DdsPeer('checker', domain)
    node, executor = peer.node, peer.executor
    live = {}
    heard = []
    echo = node.create_publisher(Empty, 'guidance/checked', 10)

    def on_command(m: TwistStamped) -> None:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        heard.append(key)
        live[key] = (m.twist.linear.x, m.twist.angular.z)
        echo.publish(Empty())
    node.create_subscription(TwistStamped, 'guidance/command', on_command, 10)
    pursuer = subprocess.Popen([str(EXE / 'pursuer'), '--ros-args', '--params-file',
                                str(CONFIG / 'paper_maneuver.yaml'),
                                '-p', 'use_sim_time:=true'], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    replay = None
    try:
        deadline = time.monotonic() + 20
        while node.count_publishers('guidance/command') < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        replay = subprocess.Popen([str(EXE / 'replay'), str(bag), '--topics', '/range',
                                   '--clock', '--rate', '0', '--wait-for-subscribers', '1',
                                   '--duration', str(window),
                                   '--await-reply', 'guidance/checked'], env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 180
        while replay.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.02)
        out, err = replay.communicate(timeout=10)
        assert replay.returncode == 0, err
        assert 'no reply' not in err, err[-2000:]
        same = sum(live.get(k) == v for k, v in recorded.items())
        if same != len(recorded) or len(heard) != len(recorded):
            pursuer.send_signal(signal.SIGINT)
            log = pursuer.communicate(timeout=10)[1]
            pytest.fail(f'{same} of {len(recorded)} commands repeated, {len(heard)} heard; '
                        f'pursuer log:\n{log[-3000:]}')
    finally:
        if pursuer.poll() is None:
            pursuer.send_signal(signal.SIGINT)
            pursuer.wait(timeout=10)
        if replay is not None and replay.poll() is None:
            replay.kill()
        peer.close()
