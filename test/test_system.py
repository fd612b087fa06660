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
The three executables from the colcon install space, as separate processes, over DDS.

Simulated time in lockstep, each run on its own DDS domain; an independent
observer in this process computes d from the two odometry topics.
"""

from pathlib import Path
import signal
import subprocess
import time

from conftest import CONFIG, DdsPeer, executable, isolate_dds, node_env
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rangeguide_ros.core.stamps import pair_by_stamp, to_seconds
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Range

# three node processes over DDS; the two manoeuvre runs are made once, for the tests of
# one xdist worker (those that read them are grouped); the other tests go anywhere
pytestmark = pytest.mark.slow
SHARED = pytest.mark.xdist_group('system')

EXE = executable('')
RATE = 50.0             # [Hz] of the sensor in both files: a run of T s has 50 T + 1 steps


# The observer keeps every message it counts: a run has 7501 of each topic, and its
# history holds more than that, so a slow or descheduled observer process queues them in
# DDS instead of losing any (the lockstep run itself never waits for the observer).
HISTORY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10_000,
                     reliability=ReliabilityPolicy.RELIABLE)


class Observer:
    """Records both odometries (paired by stamp), ranges and commands."""

    def __init__(self, node):
        self.node = node
        self.pursuer, self.target, self.ranges, self.cmds = {}, {}, [], []
        key = lambda m: to_seconds(m.header.stamp.sec, m.header.stamp.nanosec)  # noqa: E731
        self.node.create_subscription(Odometry, 'pursuer/odom', lambda m: self.pursuer.__setitem__(
            key(m), (m.pose.pose.position.x, m.pose.pose.position.y)), HISTORY)
        self.node.create_subscription(Odometry, 'target/odom', lambda m: self.target.__setitem__(
            key(m), (m.pose.pose.position.x, m.pose.pose.position.y)), HISTORY)
        self.node.create_subscription(Range, 'range', lambda m: self.ranges.append(
            (key(m), m.range)), HISTORY)
        self.node.create_subscription(Twist, 'cmd_vel', lambda m: self.cmds.append(
            (m.linear.x, m.angular.z)), HISTORY)

    def distance(self):
        t, p, q = pair_by_stamp(self.pursuer, self.target)
        return np.array(t), np.hypot(*(p - q).T)


def run_trio(params: Path, offset: int, duration: float):
    """Run pursuer, target_sim, plant for ``duration`` simulated s; return what was seen."""
    steps = round(duration * RATE) + 1
    domain = isolate_dds(offset)
    env = node_env(domain)
    peer = DdsPeer('observer', domain)
    executor, obs = peer.executor, Observer(peer.node)
    args = ['--ros-args', '--params-file', str(params), '-p', 'use_sim_time:=true']
    # The observer reads range and pursuer/odom too: the plant waits for both readers, and
    # starts only after the observer has seen the other two nodes' publishers.
    extra = {'plant': ['-p', 'min_range_subscribers:=2', '-p', 'min_odom_subscribers:=2',
                       '-p', f'duration:={duration}']}

    def start(name):
        return subprocess.Popen([str(EXE / name)] + args + extra.get(name, []), env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    procs = {name: start(name) for name in ('pursuer', 'target_sim')}
    try:
        deadline = time.monotonic() + 30
        while (obs.node.count_publishers('target/odom') < 1
               or obs.node.count_publishers('cmd_vel') < 1) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        procs['plant'] = start('plant')
        deadline = time.monotonic() + 240
        while procs['plant'].poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # what is still in flight: wait until every range has its command and each topic
        # its last message, or until the counts stop changing (a generous deadline)
        deadline, last, quiet = time.monotonic() + 60, None, time.monotonic()
        while time.monotonic() < deadline:
            counts = (len(obs.ranges), len(obs.cmds), len(obs.pursuer), len(obs.target))
            if counts[1] >= counts[0] and min(counts) >= steps:
                break
            if counts != last:
                last, quiet = counts, time.monotonic()
            elif time.monotonic() - quiet > 10.0:
                break
            executor.spin_once(timeout_sec=0.05)
        assert procs['plant'].returncode == 0, procs['plant'].communicate()[1][-2000:]
        n_cmds = len(obs.cmds)
        stopped = {}
        for name, sig in (('pursuer', signal.SIGINT), ('target_sim', signal.SIGTERM)):
            procs[name].send_signal(sig)   # each ends by itself: a hang meets the deadline
            start = time.monotonic()
            while procs[name].poll() is None and time.monotonic() - start < 60:
                executor.spin_once(timeout_sec=0.02)
            stopped[name] = (procs[name].poll(), time.monotonic() - start)
        deadline = time.monotonic() + 30    # the pursuer's stop command, sent as it ends
        while len(obs.cmds) <= n_cmds and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        for _ in range(5):                  # and nothing after it
            executor.spin_once(timeout_sec=0.02)
        logs = {name: p.communicate(timeout=5) for name, p in procs.items()}
        return obs, stopped, logs, n_cmds
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
        peer.close()


@pytest.fixture(scope='session')
def maneuver_runs():
    # the paper's manoeuvre converges by 55 s (offline: |d - d0| <= 0.023 m from then on):
    # 80 s hold the band from 60 s on; the second run, for determinism, is the first 12 s
    # (the approach at full speed, the first turns: 601 steps of every topic)
    return [run_trio(CONFIG / 'paper_maneuver.yaml', offset, duration)
            for offset, duration in ((11, 80.0), (12, 12.0))]


def test_steady_target_over_dds():
    obs, stopped, logs, _ = run_trio(CONFIG / 'paper_steady.yaml', 10, 70.0)
    t, d = obs.distance()
    assert t[-1] == pytest.approx(70.0) and t.size == 3501
    assert np.abs(d[t >= 60.0] - 2.0).max() <= 0.05


@SHARED
def test_maneuvering_target_over_dds(maneuver_runs):
    obs = maneuver_runs[0][0]
    t, d = obs.distance()
    assert t[-1] == pytest.approx(80.0) and t.size == 4001
    assert np.abs(d[t >= 60.0] - 2.0).max() <= 0.10


@SHARED
def test_two_runs_are_identical(maneuver_runs):
    # the same file, seeds and lockstep clock: the 12 s run is the 80 s run's beginning,
    # every range and every command of it
    (a, *_, na), (b, *_, nb) = maneuver_runs
    assert len(a.ranges) == na == 4001 and len(b.ranges) == nb == 601
    assert a.ranges[:nb] == b.ranges
    assert a.cmds[:nb] == b.cmds[:nb]


@SHARED
def test_signals_end_nodes_cleanly_and_pursuer_stops_the_robot(maneuver_runs):
    obs, stopped, logs, n_cmds = maneuver_runs[0]
    for name, (code, seconds) in stopped.items():   # ended by itself, cleanly
        assert code == 0, (name, seconds, logs[name][1][-2000:])
    for name, (out, err) in logs.items():
        assert 'Traceback' not in err, (name, err[-2000:])
    assert len(obs.cmds) == n_cmds + 1 and obs.cmds[-1] == (0.0, 0.0)


def test_a_lagged_base_with_drifting_odometry_live(tmp_path):
    # config/lagged_uwb.yaml in the one-process trio: the pursuer reads the plant's drifting
    # wheel odometry (remapped to its odom) and holds the band the offline loop holds; the
    # first 100 s of its 150 (offline, the last 50 s of them hold 0.056 m, of 150 s 0.051)
    import dataclasses
    from rangeguide_ros.core.world.simulator import simulate
    from rangeguide_ros.params.scenario import scenario_from_file
    from rangeguide_ros.tools.simulate import metrics_of
    domain = isolate_dds(13)
    out = tmp_path / 'metrics.json'
    run = subprocess.run([str(EXE / 'trio'), '--metrics-json', str(out), '--ros-args',
                          '--params-file', str(CONFIG / 'lagged_uwb.yaml'),
                          '-p', 'use_sim_time:=true', '-p', 'duration:=100.0'],
                         env=node_env(domain),
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert 'first odometry on /pursuer/wheel_odom' in run.stderr
    import json
    live = json.loads(out.read_text())
    scenario = dataclasses.replace(scenario_from_file(CONFIG / 'lagged_uwb.yaml'), duration=100.0)
    offline = metrics_of(simulate(scenario), 0.05)
    assert live['duration'] == pytest.approx(100.0)
    assert live['steady_rms'] <= 0.08 and offline.steady_rms <= 0.08
    assert live['steady_rms'] == pytest.approx(offline.steady_rms, rel=0.3)
