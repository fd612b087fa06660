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
``make bench``, the ROS layer: CPU per message, overload, recorder, lockstep speed, profiles.

Each function returns a dict for ``bench/results.json``; every figure has its
baseline from the same run (a bare relay node, the SingleThreadedExecutor, the
sender's own count). CPU is read from ``/proc/PID/task/*/schedstat`` (every
thread of the process, in nanoseconds), not from the 10 ms ticks of
``/proc/PID/stat``.
"""

from __future__ import annotations

import glob
import math
import os
from pathlib import Path
import pstats
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'
INSTALL = ROOT / '.ws' / 'install'
EXE = INSTALL / 'rangeguide_ros' / 'lib' / 'rangeguide_ros'
RELAY = [sys.executable, str(ROOT / 'bench' / 'relay.py')]
PURSUER = [str(EXE / 'pursuer'), '--ros-args', '-p', 'range_qos:=reliable',
           '-p', 'range_timeout:=60.0']
NODES = {'relay (single)': (RELAY, 'single'), 'relay (events)': (RELAY, 'events'),
         'pursuer (single)': (PURSUER, 'single'), 'pursuer (events)': (PURSUER, 'events')}
# CPU ratios: (node, baseline)
CPU_RATIOS = {'pursuer (events) / relay (events)': ('pursuer (events)', 'relay (events)'),
              'pursuer (events) / relay (single)': ('pursuer (events)', 'relay (single)'),
              'pursuer (single) / relay (single)': ('pursuer (single)', 'relay (single)')}


def env(domain: int, executor: str | None = None) -> dict:
    """Environment of a node process under test: own domain, localhost only."""
    site = next((INSTALL / 'rangeguide_ros' / 'lib').glob('python3*/site-packages'))
    out = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=f'{site}:{ROOT}:{os.environ.get("PYTHONPATH", "")}')
    if executor is not None:
        out['RANGEGUIDE_EXECUTOR'] = executor
    return out


def cpu_seconds(pid: int) -> float:
    """CPU time of every thread of process ``pid`` [s] (schedstat: nanoseconds)."""
    total = 0
    for path in glob.glob(f'/proc/{pid}/task/*/schedstat'):
        try:
            total += int(Path(path).read_text().split()[0])
        except (OSError, ValueError, IndexError):
            pass            # a thread that ended meanwhile
    return total * 1e-9


class Driver:
    """An rclpy context of the bench's own on one domain: publishes range, counts answers."""

    base_ns = 0     # stamp of reading 0 [ns]

    def __init__(self, domain: int, *, stamped: bool = False) -> None:
        """Create the node, its range publisher and its command subscription."""
        import rclpy
        from geometry_msgs.msg import Twist, TwistStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rangeguide_ros.nodes.messages import qos_by_name
        from sensor_msgs.msg import Range
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node('bench_driver', context=self.context)
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)
        self.Range = Range
        self.answers: list[tuple[float, object]] = []    # (arrival, message)
        keep_all = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200_000,
                              reliability=ReliabilityPolicy.RELIABLE)
        topic, kind = ('guidance/command', TwistStamped) if stamped else ('cmd_vel', Twist)
        self.node.create_subscription(
            kind, topic, lambda m: self.answers.append((time.monotonic(), m)), keep_all)
        self.diagnostics: dict[str, str] = {}
        from diagnostic_msgs.msg import DiagnosticArray
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.pub = self.node.create_publisher(Range, 'range', qos_by_name('reliable'))
        self._topic = topic

    def _on_diag(self, msg) -> None:
        for status in msg.status:
            if status.name.endswith(': guidance'):
                self.diagnostics = {kv.key: kv.value for kv in status.values}

    def wait_for_peer(self) -> None:
        """Spin until the node under test is matched both ways, then 1 s more."""
        while (self.pub.get_subscription_count() < 1
               or self.node.count_publishers(self._topic) < 1):
            self.ex.spin_once(timeout_sec=0.05)
        self.spin(1.0)

    def spin(self, seconds: float) -> None:
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def reading(self, i: int, rate: int, value: float):
        """Return reading ``i`` of a ``rate`` Hz stream (stamps i / rate from a base)."""
        msg = self.Range(range=value, min_range=0.05, max_range=100.0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.base_ns + i * 10 ** 9 // rate,
                                                                10 ** 9)
        return msg

    def close(self) -> None:
        """End the context."""
        import rclpy
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _start(cmd: list[str], domain: int, executor: str | None = None) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env(domain, executor), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def wavy(i: int) -> float:
    """Return reading ``i`` of a range near 5 m that moves slowly (the real-time benches')."""
    return 5.0 + 0.01 * math.sin(i / 50)


def _stream(driver: Driver, rate: int, seconds: float, value, sent_at: list | None = None,
            first: int = 0) -> int:
    """
    Publish ``rate`` Hz for ``seconds``, each reading at its due time; return the count.

    :param first: the number of the first reading (a stream that goes on from another).
    """
    start = time.monotonic()
    i = 0
    while True:
        now = time.monotonic() - start
        if now >= seconds:
            return i
        due = int(now * rate) + 1
        while i < due:
            driver.pub.publish(driver.reading(first + i, rate, value(first + i)))
            if sent_at is not None:
                sent_at.append(time.monotonic())
            i += 1
        driver.ex.spin_once(timeout_sec=min(0.002, 0.5 / rate))


def cpu_per_message(rates: tuple[int, ...] = (50, 1000), seconds: float = 10.0) -> dict:
    """
    CPU of each node process per range message at each rate, against the bare relay.

    Every node runs as its own process on its own domain, one after the other,
    on the same input: ``rate`` Hz of reliable ranges for ``seconds``. Idle CPU
    (2 s before the stream) is reported apart; the share includes it.
    """
    out: dict = {}
    for r, rate in enumerate(rates):
        rows = {}
        for k, (name, (cmd, executor)) in enumerate(NODES.items()):
            domain = 70 + 4 * r + k
            proc = _start(cmd, domain, executor)
            driver = Driver(domain)
            driver.base_ns = 10 ** 9
            driver.wait_for_peer()
            c0, w0 = cpu_seconds(proc.pid), time.monotonic()
            driver.spin(2.0)
            idle = (cpu_seconds(proc.pid) - c0) / (time.monotonic() - w0)
            c0, w0 = cpu_seconds(proc.pid), time.monotonic()
            sent = _stream(driver, rate, seconds, lambda i: 5.0 + 0.001 * (i % 1000))
            share = (cpu_seconds(proc.pid) - c0) / (time.monotonic() - w0)
            driver.spin(0.5)
            rows[name] = {'share': share, 'idle_share': idle, 'sent': sent,
                          'answered': len(driver.answers),
                          'us_per_message': share / rate * 1e6}
            driver.close()
            _stop(proc)
        rows['ratios'] = {label: rows[a]['share'] / rows[b]['share']
                          for label, (a, b) in CPU_RATIOS.items()}
        out[f'{rate} Hz'] = rows
    out['seconds'] = seconds
    return out


def _yes(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen(['yes'], stdout=subprocess.DEVNULL) for _ in range(n)]


def overload(rate: int = 1000, seconds: int = 60, hogs: int = 2) -> dict:
    """
    Command lag at ``rate`` Hz with ``hogs`` CPU-bound processes beside the node.

    Lag: arrival of a command minus the send time of the reading it answers
    (the pursuer's ``guidance/command`` carries that reading's stamp; the relay's
    ``cmd_vel`` carries the reading's value, which numbers it). Per 10 s window
    and overall: p50 / p99; the pursuer's ``stale_dropped`` from its diagnostics.
    """
    out: dict = {'rate_hz': rate, 'seconds': seconds, 'cpu_bound_processes': hogs}
    for k, (name, cmd, stamped) in enumerate((('relay (events)', RELAY, False),
                                              ('pursuer (events)', PURSUER, True))):
        domain = 80 + k
        proc = _start(cmd, domain, 'events')
        driver = Driver(domain, stamped=stamped)
        driver.base_ns = driver.node.get_clock().now().nanoseconds
        driver.wait_for_peer()
        hog = _yes(hogs)
        sent_at: list[float] = []
        start = time.monotonic()
        try:
            sent = _stream(driver, rate, seconds,
                           (lambda i: 5.0 + 0.001 * (i % 1000)) if stamped
                           else (lambda i: 1.0 + 1e-5 * i), sent_at)
        finally:
            for h in hog:
                h.kill()
                h.wait()
        driver.spin(2.0)
        lag, when = [], []
        for arrived, msg in driver.answers:
            if stamped:
                ns = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec - driver.base_ns
                i = round(ns * rate / 10 ** 9)
            else:
                i = round((msg.angular.z - 1.0) / 1e-5)
            if 0 <= i < len(sent_at):
                lag.append(arrived - sent_at[i])
                when.append(sent_at[i] - start)
        lag_ms, when = np.array(lag) * 1e3, np.array(when)
        windows = []
        for w0 in range(0, seconds, 10):
            sel = lag_ms[(when >= w0) & (when < w0 + 10)]
            windows.append({'from_s': w0, 'p50_ms': float(np.percentile(sel, 50)) if sel.size
                            else None, 'p99_ms': float(np.percentile(sel, 99)) if sel.size
                            else None, 'answered': int(sel.size)})
        diag = driver.diagnostics
        out[name] = {'sent': sent, 'answered': len(driver.answers),
                     'p50_ms': float(np.percentile(lag_ms, 50)),
                     'p99_ms': float(np.percentile(lag_ms, 99)),
                     'max_ms': float(lag_ms.max()), 'windows': windows,
                     'stale_dropped': int(diag['stale_dropped']) if 'stale_dropped' in diag
                     else None,
                     'received': int(diag['received']) if 'received' in diag else None}
        driver.close()
        _stop(proc)
    return out


def recorder_throughput(rate: int = 10_000, seconds: float = 10.0) -> dict:
    """Send ``rate`` Hz of Range messages to the recorder; count sent, received, written."""
    domain = 83
    tmp = Path(tempfile.mkdtemp(prefix='rangeguide_rec_'))
    recorder = subprocess.Popen([str(EXE / 'recorder'), '--ros-args', '-p',
                                 f'path:={tmp / "bag"}', '-p', 'topics:=[range]'],
                                env=env(domain), stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Range
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('bench_recorder_driver', context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    pub = node.create_publisher(Range, 'range', QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    while pub.get_subscription_count() < 1:
        ex.spin_once(timeout_sec=0.05)
    time.sleep(1.0)
    # the messages are built beforehand: the sender must not be the bottleneck
    raw = []
    for i in range(int(rate * seconds)):
        msg = Range(range=5.0, min_range=0.05, max_range=100.0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 10 ** 9 // rate, 10 ** 9)
        raw.append(serialize_message(msg))
    c0 = cpu_seconds(recorder.pid)
    start = time.monotonic()
    for i, data in enumerate(raw):
        pub.publish(data)
        if i % 100 == 99:
            while time.monotonic() < start + (i + 1) / rate:
                time.sleep(0.0002)
    wall = time.monotonic() - start
    time.sleep(1.0)
    cpu = cpu_seconds(recorder.pid) - c0
    recorder.send_signal(signal.SIGINT)
    _, err = recorder.communicate(timeout=60)
    counts = {t: [int(a), int(b)] for t, a, b in re.findall(
        r'(/\w+): received (\d+), written (\d+)', err)}
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    received, written = counts.get('/range', [0, 0])
    size = sum(p.stat().st_size for p in (tmp / 'bag').glob('*.mcap'))
    return {'rate_hz': rate, 'sent': len(raw), 'send_wall_s': wall,
            'achieved_rate_hz': len(raw) / wall, 'received': received, 'written': written,
            'recorder_cpu_share': cpu / (wall + 1.0), 'bag_bytes': size}


def _plant_rtf(text: str) -> float | None:
    m = re.search(r'in \d+ steps and ([0-9.]+) s of wall time from the first step', text)
    return 150.0 / float(m.group(1)) if m else None


def _median_run(runs: list[dict]) -> dict:
    """Return the run of median stepping RTF, with the spread of all of them."""
    ranked = sorted(runs, key=lambda r: r['stepping_rtf'] or 0.0)
    mid = dict(ranked[len(ranked) // 2])
    mid['stepping_rtf_runs'] = [r['stepping_rtf'] for r in runs]
    return mid


def trio_rtf(repeats: int = 3) -> dict:
    """
    Lockstep real-time factor on paper_maneuver (150 s): one process and three.

    ``stepping``: simulated time / wall time from the plant's first step to its
    last (the plant's own steady clock); ``process``: simulated time / wall time
    of the whole command, start-up and discovery included. Each is run
    ``repeats`` times, interleaved; the median run is reported with all RTFs.
    """
    params = ['--params-file', str(CONFIG / 'paper_maneuver.yaml'), '-p', 'use_sim_time:=true']
    runs: dict[str, list[dict]] = {}
    for _ in range(repeats):
        for executor in ('single', 'events'):
            t0 = time.perf_counter()
            run = subprocess.run([str(EXE / 'trio'), '--ros-args', *params],
                                 env=env(89, executor), capture_output=True, text=True,
                                 timeout=600)
            wall = time.perf_counter() - t0
            text = run.stderr + run.stdout
            rms = re.search(r'steady RMS = ([0-9.]+) m', text)
            runs.setdefault(f'one process ({executor})', []).append({
                'wall_s': wall, 'process_rtf': 150.0 / wall, 'stepping_rtf': _plant_rtf(text),
                'ok': run.returncode == 0, 'steady_rms': float(rms.group(1)) if rms else None})
        peers = [subprocess.Popen([str(EXE / name), '--ros-args', *params],
                                  env=env(90, 'events'), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
                 for name in ('pursuer', 'target_sim')]
        t0 = time.perf_counter()
        run = subprocess.run([str(EXE / 'plant'), '--ros-args', *params],
                             env=env(90, 'events'), capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - t0
        for p in peers:
            _stop(p)
        runs.setdefault('three processes (events)', []).append({
            'wall_s': wall, 'process_rtf': 150.0 / wall,
            'stepping_rtf': _plant_rtf(run.stderr + run.stdout), 'ok': run.returncode == 0,
            'steady_rms': None})
    out = {name: _median_run(r) for name, r in runs.items()}
    out['repeats'] = repeats
    return out


def top_rows(stats: pstats.Stats, n: int = 5) -> list[dict]:
    """Return the ``n`` largest own-time rows of a profile: function, calls, seconds, share."""
    rows = []
    total = stats.total_tt
    for (path, line, func), (_, calls, tottime, cumtime, _) in sorted(
            stats.stats.items(), key=lambda kv: -kv[1][2])[:n]:
        where = func if path == '~' else f'{Path(path).name}:{line}({func})'
        rows.append({'function': where, 'calls': calls, 'tottime_s': tottime,
                     'share': tottime / total})
    return rows


PROFILE_TRIO = """
import cProfile, sys
from rangeguide_ros.nodes import trio
params, out = sys.argv[1], sys.argv[2]
sys.argv = ['trio', '--ros-args', '--params-file', params, '-p', 'use_sim_time:=true']
cProfile.run('trio.main(sys.argv)', out)
"""


def profiles() -> dict:
    """Profile the lockstep trio and the pursuer per reading: five largest own times each."""
    out_path = Path(tempfile.mkdtemp(prefix='rangeguide_prof_')) / 'trio.prof'
    subprocess.run([sys.executable, '-c', PROFILE_TRIO, str(CONFIG / 'paper_maneuver.yaml'),
                    str(out_path)],
                   env=env(91, 'events'), capture_output=True, text=True, timeout=600)
    trio = top_rows(pstats.Stats(str(out_path))) if out_path.exists() else []
    run = subprocess.run([sys.executable, str(ROOT / 'bench' / 'profile_pursuer.py')],
                         env=env(92, 'events'), capture_output=True, text=True, timeout=600)
    pursuer = []
    us = None
    for line in run.stdout.splitlines():
        if line.startswith('us_per_reading '):
            us = float(line.split()[1])
        elif line.startswith('row '):
            _, calls, tottime, share, where = line.split(' ', 4)
            pursuer.append({'function': where, 'calls': int(calls),
                            'tottime_s': float(tottime), 'share': float(share)})
    return {'trio': trio, 'pursuer': pursuer, 'pursuer_us_per_reading': us}


def _f(v, fmt: str = '.2f') -> str:
    return '-' if v is None else format(v, fmt)


def lines(results: dict) -> list[str]:
    """Return the ROS-layer part of ``bench/RESULTS.md``."""
    out = ['## ROS layer', '']
    rt = results.get('round_trip')
    if rt:
        out += ['Round trip: range published -> cmd_vel received, 1000 pings at 100 Hz '
                'alternating in blocks of 50 between the two processes (both running, own '
                'domains; drivers pinned to one core, the nodes to the other).', '',
                '| node (separate process, reliable QoS) | RTT p50 [us] | RTT p99 [us] |',
                '|---|---|---|']
        out += [f'| {k} | {rt[k]["p50_us"]:.0f} | {rt[k]["p99_us"]:.0f} |'
                for k in rt if ' (' in k]
        out += [f'| ratio {label} | {r["p50_us"]:.2f} | {r["p99_us"]:.2f} |'
                for label, r in rt['ratios'].items()]
    cpu = results.get('cpu_per_message')
    if cpu:
        out += ['', f'CPU per message: each node alone as its own process, {cpu["seconds"]:g} s '
                'of reliable ranges at each rate; share = CPU seconds of all its threads '
                '(schedstat) per wall second, idle (no input, measured just before) included. '
                'The bare relay answers each range with a Twist and does nothing else.', '',
                '| rate | node | CPU share | idle share | us per message | sent | answered |',
                '|---|---|---|---|---|---|---|']
        for rate, rows in ((k, v) for k, v in cpu.items() if k.endswith('Hz')):
            out += [f'| {rate} | {name} | {r["share"]:.4f} | {r["idle_share"]:.4f} | '
                    f'{r["us_per_message"]:.0f} | {r["sent"]} | {r["answered"]} |'
                    for name, r in rows.items() if name != 'ratios']
            out += [f'| {rate} | ratio {label} | {v:.2f} | | | | |'
                    for label, v in rows['ratios'].items()]
    ov = results.get('overload')
    if ov:
        out += ['', f'Overload: {ov["rate_hz"]} Hz of reliable ranges for {ov["seconds"]} s with '
                f'{ov["cpu_bound_processes"]} CPU-bound processes (`yes`) beside the node; lag = '
                'arrival of a command - sending of the reading it answers; '
                "`stale_dropped` from the pursuer's diagnostics (readings judged but answered "
                'by a newer one). The relay answers every reading in order.', '',
                '| node | sent | answered | stale_dropped | lag p50 [ms] | lag p99 [ms] | '
                'lag max [ms] | p99 first 10 s [ms] | p99 last 10 s [ms] |',
                '|---|---|---|---|---|---|---|---|---|']
        for name in ('relay (events)', 'pursuer (events)'):
            r = ov[name]
            w = r['windows']
            out.append(f'| {name} | {r["sent"]} | {r["answered"]} | {_f(r["stale_dropped"], "d")} '
                       f'| {r["p50_ms"]:.2f} | {r["p99_ms"]:.2f} | {r["max_ms"]:.1f} | '
                       f'{_f(w[0]["p99_ms"])} | {_f(w[-1]["p99_ms"])} |')
    rec = results.get('recorder')
    if rec:
        out += ['', f'Recorder: {rec["sent"]} Range messages sent at {rec["rate_hz"]} Hz '
                f'(achieved {rec["achieved_rate_hz"]:.0f} Hz) to the recorder alone, reliable.',
                '', '| sent | received | written | recorder CPU share | bag bytes |',
                '|---|---|---|---|---|',
                f'| {rec["sent"]} | {rec["received"]} | {rec["written"]} | '
                f'{rec["recorder_cpu_share"]:.3f} | {rec["bag_bytes"]} |']
    trio = results.get('trio')
    if trio:
        out += ['', 'Lockstep simulated time, paper_maneuver (150 s at 50 Hz): stepping = '
                "simulated s / wall s from the plant's first step to its last; process = "
                'simulated s / wall s of the whole command (start-up and discovery included). '
                'Three processes: pursuer, target_sim and plant each on its own. Each run '
                f'{trio["repeats"]} times, interleaved: the median run, and every stepping RTF.',
                '', '| run | wall [s] | RTF stepping | RTF process | stepping RTF of each run '
                '| steady RMS [m] |', '|---|---|---|---|---|---|']
        out += [f'| {name} | {r["wall_s"]:.1f} | {_f(r["stepping_rtf"], ".1f")} | '
                f'{r["process_rtf"]:.1f} | '
                + ', '.join(_f(v, '.1f') for v in r['stepping_rtf_runs'])
                + f' | {_f(r["steady_rms"], ".4f")} |'
                for name, r in trio.items() if name != 'repeats']
        one, single = trio['one process (events)'], trio['one process (single)']
        if one['stepping_rtf'] and single['stepping_rtf']:
            out.append(f'| ratio events / single (stepping) | | '
                       f'{one["stepping_rtf"] / single["stepping_rtf"]:.2f} | | | |')
    prof = results.get('profiles')
    if prof:
        out += ['', 'Profiles (cProfile, five largest own times): the one-process lockstep trio '
                'on paper_maneuver, and the pursuer per range reading in process '
                f'({_f(prof["pursuer_us_per_reading"], ".1f")} us per reading unprofiled).', '',
                '| profile | function | calls | own time [s] | share |', '|---|---|---|---|---|']
        for which in ('trio', 'pursuer'):
            out += [f'| {which} | `{r["function"]}` | {r["calls"]} | {r["tottime_s"]:.3f} | '
                    f'{r["share"]:.3f} |' for r in prof[which]]
    return out + ['']
