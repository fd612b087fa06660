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
``make bench``: every benchmark, each figure beside a baseline measured in the same run.

Writes bench/results.json and bench/RESULTS.md. Benchmarks, not tests: nothing
here asserts a timing.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
import timeit

import numpy as np

from rangeguide_ros.app.parallel import Runner
from rangeguide_ros.app.progress import Progress
from rangeguide_ros.core.analysis.falsify import scenario_of, search_space
from rangeguide_ros.core.analysis.optimal import shortest_time_to_circle
from rangeguide_ros.core.analysis.sampled import predicted_band
from rangeguide_ros.core.analysis.theory import check
from rangeguide_ros.core.estimation import make_estimator
from rangeguide_ros.core.guidance.controller import GuidanceController
from rangeguide_ros.core.guidance.law import GuidanceLaw
from rangeguide_ros.core.metrics import compute_metrics
from rangeguide_ros.core.world.batch import simulate_batch
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.evaluation.matrix import (Case, CASES, ESTIMATES, margins, run_case, SEED_SETS,
                                              seeded)
from rangeguide_ros.params.scenario import load_params_file, scenario_from_params
from rangeguide_ros.tools.check import bounds_from_params
from rangeguide_ros.tools.falsify import describe, run_search
from rangeguide_ros.tools.montecarlo import lost_split
import ros_layer   # bench/ is this script's directory

ROOT, CONFIG, EXE = ros_layer.ROOT, ros_layer.CONFIG, ros_layer.EXE
# the default's matrix figures before #25's fail-safe changes (set 0 of today's seeds)
BEFORE_25 = ROOT / 'bench' / 'matrix_before_25.json'
SEEDS = (0, 1, 2)
VARIANTS = {   # name: (estimator, control rate [Hz] or 0 for per sample, boundary layer [m/s])
    'finite_difference': ('finite_difference', 0.0, 0.0),
    'kalman_cv (baseline)': ('kalman_cv', 0.0, 0.0),
    'levant': ('levant', 0.0, 0.0),
    'kalman_turn (default)': ('kalman_turn', 0.0, 0.0),
    'kalman_turn + 100 Hz control': ('kalman_turn', 100.0, 0.0),
}
CHATTER = {   # name: (boundary layer phi [m/s], conditional integrator k_i [1/s])
    'sign law': (0.0, 0.0), 'phi 0.05': (0.05, 0.0), 'phi 0.3': (0.3, 0.0),
    'phi 0.03, k_i 2 (precise sensor)': (0.03, 2.0), 'phi 0.3, k_i 3 (UWB sensor)': (0.3, 3.0),
}
CHATTER_CASES = ('ideal50/sinusoidal/d0=2/table1/lag0.1', 'ideal50/sinusoidal/d0=2/table1/lag0.2',
                 'ideal50/evasive/d0=2/table1/lag0.2', 's0.05@20/sinusoidal/d0=2/table1/lag0.1',
                 's0.05@20/sinusoidal/d0=2/table1/lag0.2', 's0.05@20/steady/d0=2/table1/lag0.1')


def _params(name: str, *, steady: bool, noise: float | None = None, rate: float | None = None,
            variant: tuple = ('kalman_cv', 0.0, 0.0), seed: int = 0) -> dict:
    p = load_params_file(CONFIG / f'{name}.yaml')
    est, control, phi = variant
    p['pursuer'] = dict(p['pursuer'], estimator=est, control_rate=control, boundary_layer=phi)
    if noise is not None:
        p['plant'] = dict(p['plant'], **{'sensor.noise_std': noise})
        p['pursuer']['range_noise_std'] = max(noise, 1e-3)
    if rate is not None:
        p['plant']['sensor.rate'] = rate
    if steady:
        p['target_sim'] = dict(p['target_sim'], model='stationary', max_speed=0.0,
                               max_turn_rate=0.0, initial_speed=0.0)
        p['pursuer'].update({'target.max_speed': 0.0, 'target.max_turn_rate': 0.0})
    p['plant'] = dict(p['plant'], seed=seed)
    return p


def _run(p: dict, band: float) -> dict:
    sc = scenario_from_params(p)
    r = simulate(sc)
    m = compute_metrics(r.t, r.d, sc.law.d0, r.pursuer[:, :2], r.target[:, :2], r.u,
                        band=band, window=50.0)
    t_opt = shortest_time_to_circle(sc.pursuer_start.x, sc.pursuer_start.y,
                                    sc.pursuer_start.theta, sc.target_start.x,
                                    sc.target_start.y, sc.law.d0, sc.law.speed,
                                    sc.law.max_turn_rate)
    return {'settle_time': m.settle_time, 't_opt': t_opt, 'rms': m.steady_rms,
            'max': m.steady_max, 'switch_rate': m.switches_per_second,
            'tv_rate': m.total_variation / m.duration}


def _mean(rows: list[dict]) -> dict:
    out = {}
    for k in rows[0]:
        vals = [r[k] for r in rows]
        out[k] = math.inf if any(math.isinf(v) for v in vals) else float(np.mean(vals))
    return out


def quality() -> list[dict]:
    """Closed-loop quality: paper scenarios, then noisy sensors, per estimator variant."""
    rows = []
    for name, steady in (('paper_steady', True), ('paper_steady_fast', True),
                         ('paper_maneuver', False)):
        r = _run(_params(name, steady=steady), 0.05)
        rows.append({'case': f'{name} (ideal, 50 Hz)', 'variant': 'kalman_cv', **r,
                     'ratio_to_optimal': r['settle_time'] / r['t_opt'] if steady else None})
    for steady in (True, False):
        for noise in (0.01, 0.05, 0.10):
            for rate in (20.0, 50.0):
                for vname, variant in VARIANTS.items():
                    res = _mean([_run(_params('noisy_uwb', steady=steady, noise=noise, rate=rate,
                                              variant=variant, seed=s), 0.10) for s in SEEDS])
                    rows.append({'case': f'{"steady" if steady else "manoeuvring"} sigma={noise} '
                                         f'{rate:.0f} Hz', 'variant': vname, **res,
                                 'ratio_to_optimal': res['settle_time'] / res['t_opt']
                                 if steady else None})
    return rows


FIELDS = ('steady_rms', 'steady_max', 'settle_time', 'switches_per_second')
METRICS = tuple(f'{k}_{field}' for k in ESTIMATES for field in FIELDS)


def _matrix_run(task: tuple[Case, int]) -> dict:
    """One case on one seed set: its metrics, bar margins and d' bounds."""
    case, offset = task
    r = run_case(seeded(case, offset))
    m = r.metrics
    return {'seed': r.case.seed,
            **{f'{k}_{field}': getattr(m[k], field) for k in ESTIMATES for field in FIELDS},
            'margins': {bar: [margin, figures] for bar, (margin, figures) in margins(r).items()},
            'rates': {k: [b.estimate_rms, b.bound_rms, b.accel_std] for k, b in r.rates.items()},
            'turn_rates': {k: [b.estimate_rms, b.bound_rms, b.accel_std]
                           for k, b in r.turn_rates.items()}}


def _across_sets(case: Case, runs: list[dict]) -> dict:
    """
    One case over its seed sets: mean figures (the mean set), the worst set's, the bars.

    A bar holds only if it holds on every set; a miss names its worst seed with that
    run's figures, exact-d' floor and d' bound (Singer prior).
    """
    about = {'case': case.name, 'noisy': case.noisy, 'sigma': case.sigma}
    row = {**about, 'seeds': [r['seed'] for r in runs], 'sets': [{**about, **r} for r in runs]}
    row.update(_mean([{key: r[key] for key in METRICS} for r in runs]))
    row.update({f'worst_{key}': max(r[key] for r in runs) for key in METRICS})
    for prior in ('rates', 'turn_rates'):
        row[prior] = {k: [float(np.mean([r[prior][k][i] for r in runs])) for i in range(3)]
                      for k in runs[0][prior]}
        row[f'worst_{prior}_ratio'] = {k: max(r[prior][k][0] / r[prior][k][1] for r in runs)
                                       for k in runs[0][prior]}
    row['margins'], row['failed'] = {}, {}
    bars = dict.fromkeys(bar for r in runs for bar in r['margins'])   # a bar may apply on
    for bar in bars:                                                 # some sets only
        judged = [r for r in runs if bar in r['margins']]
        worst = max(judged, key=lambda r: r['margins'][bar][0])
        margin, figures = worst['margins'][bar]
        row['margins'][bar] = margin
        if margin > 1.0:
            missed = sum(r['margins'][bar][0] > 1.0 for r in judged)
            bound = worst['rates'].get('default')
            row['failed'][bar] = (
                f'{figures} (worst seed {worst["seed"]}, missed on {missed} of {len(judged)} '
                f'sets; floor RMS {worst["floor_steady_rms"]:.4f}'
                + ('' if bound is None else f", d' RMS {bound[0]:.4f} / PCRB {bound[1]:.4f}")
                + ')')
    return row


def matrix() -> list[dict]:
    """
    Run the scenario matrix on every seed set (exact-d' floor, kalman_cv, the default).

    Two processes; one row per case over :data:`SEED_SETS`.
    """
    tasks = [(case, offset) for case in CASES for offset in SEED_SETS]
    progress = Progress(len(tasks), 'bench: matrix runs (case x seed set)')
    out = []
    with multiprocessing.get_context('spawn').Pool(2) as pool:
        for run in pool.imap(_matrix_run, tasks):
            out.append(run)
            progress.step()
    n = len(SEED_SETS)
    return [_across_sets(case, out[i * n:(i + 1) * n]) for i, case in enumerate(CASES)]


def _chatter_run(arg: tuple) -> dict:
    name, label, (phi, ki) = arg
    case = next(c for c in CASES if c.name == name)
    m = run_case(case, ('default',), {'boundary_layer': phi, 'layer_integral': ki}
                 ).metrics['default']
    return {'case': name, 'setting': label, 'rms': m.steady_rms, 'max': m.steady_max,
            'switch_rate': m.switches_per_second, 'tv_rate': m.total_variation / m.duration}


def chattering() -> list[dict]:
    """Sign law against boundary layers on the lagged plant (the default estimator)."""
    jobs = [(n, label, s) for n in CHATTER_CASES for label, s in CHATTER.items()]
    with multiprocessing.get_context('spawn').Pool(2) as pool:
        return pool.map(_chatter_run, jobs)


def cpu_per_update() -> dict:
    """Microseconds per estimator + law update, each against finite_difference."""
    law = GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83)
    out = {}
    for name in ('finite_difference', 'kalman_cv', 'levant', 'kalman_turn'):
        c = GuidanceController(law, make_estimator(name))
        state = {'t': 0.0}

        def one() -> None:
            state['t'] += 0.05
            c.on_range(state['t'], 5.0 + 0.1 * math.sin(state['t']))
        n = 3000
        out[name] = min(timeit.repeat(one, number=n, repeat=3)) / n * 1e6
    base = out['finite_difference']
    return {k: {'us': v, 'ratio_to_finite_difference': v / base} for k, v in out.items()}


def simulator_speed() -> dict:
    """Offline simulator speed (simulated s per wall s) and batch Monte Carlo throughput."""
    sc = scenario_from_params(_params('paper_maneuver', steady=False))
    t0 = time.perf_counter()
    simulate(sc)
    scalar_wall = time.perf_counter() - t0
    n = 200
    rng = np.random.default_rng(0)
    p0 = np.c_[np.zeros(n), np.zeros(n), rng.uniform(-np.pi, np.pi, n)]
    t_0 = np.c_[np.full(n, -12.0), np.zeros(n), rng.uniform(-np.pi, np.pi, n), np.full(n, 0.15)]
    t0 = time.perf_counter()
    simulate_batch(gamma=0.3, delta=0.83, d0=2.0, vmax2=0.5, umax2=1.0, vmax1=0.15, umax1=0.5,
                   amax1=0.0, pursuer0=p0, target0=t_0)
    batch_wall = time.perf_counter() - t0
    out = {'scalar_sim_s_per_wall_s': 150.0 / scalar_wall,
           'scalar_runs_per_s': 1.0 / scalar_wall,
           'batch_runs_per_s': n / batch_wall,
           'batch_over_scalar': (n / batch_wall) / (1.0 / scalar_wall)}
    files = {prefix: {f'{prefix}_{k}': v for k, v in batch_loop_speed(name=name).items()}
             for prefix, name in (('noisy', 'noisy_uwb.yaml'),
                                  ('multipath', 'uwb_multipath.yaml'),
                                  ('robot', 'robot.yaml'), ('lagged', 'lagged_uwb.yaml'))}
    return {**out, **batch_loop_speed(), **files['noisy'], **files['multipath'],
            **files['robot'], **files['lagged'], **turning_batch_speed()}


def batch_loop_speed(duration: float = 60.0, name: str = 'fast_target.yaml') -> dict:
    """
    Time the rates' runs of a file: 1000 together (batch_loop), one at a time.

    Together, a run that leaves the batch's path is simulated alone, as montecarlo does
    (:func:`~rangeguide_ros.core.analysis.rates.scenario_verdicts`). The equivalence on the
    large set: every verdict of the first 100 runs together equals the scalar one's.
    """
    from rangeguide_ros.core.analysis.rates import (escapable, judge_run, Judgement,
                                                    rate_candidates, scenario_verdicts)
    from rangeguide_ros.core.world.batch_loop import run_batch
    from rangeguide_ros.params.pursuer_config import min_separation_of
    params = load_params_file(ROOT / 'config' / name, {'plant': {'duration': duration}})
    bounds = bounds_from_params(params)
    space = escapable(search_space(scenario_from_params(params), bounds), bounds,
                      min_separation_of(params['pursuer']))
    scenarios = [scenario_of(space, c) for c in rate_candidates(1000, 0)]
    limit, judgement = min_separation_of(params['pursuer']), Judgement()
    t0 = time.perf_counter()
    alone = [judge_run(simulate(sc), limit, judgement) for sc in scenarios[:100]]
    scalar = len(alone) / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    together = scenario_verdicts(scenarios, limit, judgement)
    batch = len(scenarios) / (time.perf_counter() - t0)
    same = sum(repr(a) == repr(b) for a, b in zip(alone, together))    # NaN == NaN here
    off = int(run_batch(scenarios[:200], tolerance=0.05, hold=10.0, window=50.0)
              .off_path.sum())
    return {'batch_loop_runs_per_s': batch, 'batch_loop_scalar_runs_per_s': scalar,
            'batch_loop_over_scalar': batch / scalar, 'batch_loop_duration_s': duration,
            'batch_loop_off_of_200': off, 'batch_loop_same_verdicts_of_100': same}


def turning_batch_speed(n: int = 1000, steps: int = 400) -> dict:
    """Time kalman_turn per reading: N filters as one batch against the scalar filter."""
    from rangeguide_ros.core.estimation.turning import TurnAwareKalman
    from rangeguide_ros.core.estimation.turning_batch import BatchTurnKalman
    rng = np.random.default_rng(0)
    t = np.arange(steps) / 20.0
    z = 2.0 + 0.1 * np.sin(t / 3.0)[None, :] + 0.05 * rng.standard_normal((n, steps))
    u = np.where(rng.random((n, steps)) < 0.5, -1.0, 1.0)
    scalar = TurnAwareKalman(measurement_std=0.05)
    t0 = time.perf_counter()
    for k in range(steps):
        scalar.update(float(t[k]), float(z[0, k]))
        scalar.set_ego(float(t[k]), 0.5, float(u[0, k]))
    per_scalar = (time.perf_counter() - t0) / steps
    batch = BatchTurnKalman([TurnAwareKalman(measurement_std=0.05) for _ in range(n)])
    t0 = time.perf_counter()
    for k in range(steps):
        batch.update(float(t[k]), z[:, k])
        batch.command(0.5, u[:, k])
    per_batch = (time.perf_counter() - t0) / (steps * n)
    return {'turning_scalar_us_per_reading': per_scalar * 1e6,
            'turning_batch_us_per_run_reading': per_batch * 1e6,
            'turning_batch_over_scalar': per_scalar / per_batch, 'turning_batch_runs': n}


def _space_of(path: Path):
    params = load_params_file(path)
    bounds = bounds_from_params(params)
    return params, bounds, search_space(scenario_from_params(params), bounds)


def falsifier_cost() -> dict:
    """Falsifier cost (simulated s per wall s) in one process and on 2 workers; the fast case."""
    _, _, space = _space_of(ROOT / 'config' / 'paper_maneuver.yaml')
    out: dict = {}
    for workers in (1, 2):
        with Runner(workers) as runner:
            t0 = time.perf_counter()
            res, _ = run_search(space, runner, population=16, generations=2, seed=0,
                                label=f'bench falsify x{workers}')
            wall = time.perf_counter() - t0
        out[f'workers_{workers}'] = {
            'runs': len(res.evaluated), 'wall_s': wall,
            'sim_s_per_wall_s': len(res.evaluated) * space.base.duration / wall,
            'worst': res.best[1].value}
    out['speedup'] = out['workers_1']['wall_s'] / out['workers_2']['wall_s']
    out['same_result'] = out['workers_1']['worst'] == out['workers_2']['worst']
    _, _, fast = _space_of(ROOT / 'config' / 'fast_target.yaml')
    with Runner(2) as runner:
        t0 = time.perf_counter()
        res, _ = run_search(fast, runner, population=16, generations=8, seed=0,
                            label='bench falsify fast_target')
        wall = time.perf_counter() - t0
    c, o = res.best
    out['fast_target'] = {'runs': len(res.evaluated), 'wall_s': wall,
                          **describe(fast, c, o)}
    return out


def theory_per_config() -> list[dict]:
    """For every shipped config: both verdicts of check and the worst case a short search finds."""
    rows = []
    for path in sorted((ROOT / 'config').glob('*.yaml')):
        params, bounds, space = _space_of(path)
        sampled = predicted_band(space.base, bounds)
        with Runner(2) as runner:
            t0 = time.perf_counter()
            res, _ = run_search(space, runner, population=8, generations=2, seed=0,
                                label=f'bench falsify {path.stem}')
            wall = time.perf_counter() - t0
        c, o = res.best
        rows.append({'config': path.stem, 'paper_holds': check(bounds).holds,
                     'band': sampled.band, 'sampling_band': sampled.sampling,
                     'simulated_band': sampled.simulated, 'sampled_holds': sampled.holds,
                     'worst': o.value, 'worst_family': c.family, 'settle': o.settle_time,
                     'starts_meet_6': space.meets_6, 'runs': len(res.evaluated),
                     'wall_s': wall})
    return rows


def round_trip(count: int = 1000, block: int = 50) -> dict:
    """
    Range published -> command received: pursuer vs a bare relay (same QoS, same run).

    Both run at once as separate processes on their own domains; the pings
    (100 Hz) alternate between them in blocks of ``block``, so machine-load
    drift hits both alike. (CPU per message: :func:`ros_layer.cpu_per_message`.)
    """
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.executors import SingleThreadedExecutor
    from rangeguide_ros.nodes.messages import qos_by_name
    from sensor_msgs.msg import Range
    relay, pursuer = ros_layer.RELAY, ros_layer.PURSUER
    # each node on both executors (RANGEGUIDE_EXECUTOR): the package's default, events,
    # and the SingleThreadedExecutor that rclpy.spin uses
    commands = {f'{name} ({ex})': (cmd, ex) for name, cmd in (('relay', relay),
                                                              ('pursuer', pursuer))
                for ex in ('single', 'events')}
    rigs = {}
    # The drivers run here on core 0, both nodes under test on core 1: neither gets a
    # better seat than the other (unpinned, the p50 ratio swung 0.98-1.33 between runs).
    pinned = len(os.sched_getaffinity(0)) >= 2
    previous = os.sched_getaffinity(0)
    if pinned:
        os.sched_setaffinity(0, {min(previous)})
    node_cpu = {max(previous)}
    for k, (name, (cmd, executor)) in enumerate(commands.items()):
        domain = 84 + k
        proc = subprocess.Popen(cmd, env=ros_layer.env(domain, executor),
                                stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL,
                                preexec_fn=(lambda: os.sched_setaffinity(0, node_cpu))
                                if pinned else None)
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node(f'driver_{k}', context=context)
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)
        got = []
        node.create_subscription(Twist, 'cmd_vel', got.append, 10)
        pub = node.create_publisher(Range, 'range', qos_by_name('reliable'))
        rigs[name] = {'proc': proc, 'context': context, 'node': node, 'ex': ex, 'got': got,
                      'pub': pub, 'rtt': [], 'i': 0}
    for rig in rigs.values():
        while rig['pub'].get_subscription_count() < 1 or rig['node'].count_publishers(
                'cmd_vel') < 1:
            rig['ex'].spin_once(timeout_sec=0.05)
    time.sleep(0.5)

    def ping(rig: dict) -> None:
        i = rig['i']
        rig['i'] += 1
        msg = Range(range=5.0 + 0.01 * (i % 100), min_range=0.05, max_range=100.0)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 20_000_000, 1_000_000_000)
        n0 = len(rig['got'])
        t0 = time.perf_counter()
        rig['pub'].publish(msg)
        while len(rig['got']) == n0:
            rig['ex'].spin_once(timeout_sec=1.0)
        rig['rtt'].append(time.perf_counter() - t0)
        # pace at 100 Hz, about the sensor rate: each ping finds the node idle, as a range
        # from a real sensor would (back to back, a ping would also time the previous
        # message's belief topics, which go out after the command)
        time.sleep(0.01)

    for rig in rigs.values():            # warm-up
        for _ in range(50):
            ping(rig)
        rig['rtt'].clear()
    for _ in range(count // block):
        for rig in rigs.values():
            for _ in range(block):
                ping(rig)
    results = {}
    for name, rig in rigs.items():
        rtt = np.array(rig['rtt']) * 1e6
        results[name] = {'p50_us': float(np.percentile(rtt, 50)),
                         'p99_us': float(np.percentile(rtt, 99)), 'pings': int(rtt.size)}
    for rig in rigs.values():
        rig['node'].destroy_node()
        rclpy.try_shutdown(context=rig['context'])
        rig['proc'].send_signal(signal.SIGINT)
        rig['proc'].wait(timeout=10)
    if pinned:
        os.sched_setaffinity(0, previous)
    results['pinned_cpus'] = pinned
    results['ratios'] = {}
    for label, (a, b) in RATIOS.items():
        results['ratios'][label] = {
            k: results[a][k] / results[b][k] for k in ('p50_us', 'p99_us')}
    return results


# round-trip ratios: (node, baseline) of round_trip's rigs
RATIOS = {'pursuer (events) / relay (single)': ('pursuer (events)', 'relay (single)'),
          'pursuer (events) / relay (events)': ('pursuer (events)', 'relay (events)'),
          'pursuer (single) / relay (single)': ('pursuer (single)', 'relay (single)')}


def _fmt(v) -> str:
    if v is None:
        return '-'
    if isinstance(v, float):
        return 'never' if math.isinf(v) else f'{v:.4g}'
    return str(v)


def _matrix_lines(rows: list[dict]) -> list[str]:
    n_sets = len(rows[0]['sets'])
    lines = ['', '## Scenario matrix', '',
             f'{len(rows)} cases of rangeguide_ros/evaluation/matrix.py (150 s, 250 s from 30 m; '
             'steady '
             "state: the last 50 s), each run three ways: floor = the loop fed the true d' "
             '(and the measured d) at the sensor rate; kalman_cv; default = kalman_turn '
             '(told the target bounds and the noise sigma; on lagged plants it reads the '
             'drifting odometry and is told the turn lag). Each case runs on '
             f'{n_sets} seed sets (rangeguide_ros.evaluation.matrix.SEED_SETS: seed offsets '
             f'{", ".join(str(r["seed"] - rows[0]["seeds"][0]) for r in rows[0]["sets"])}; '
             'other sensor noise, fault and target draws); the table gives the mean over '
             'the sets and the worst set. RMS / max of d - d0 [m]; settle '
             'within 0.05 m [s]. Bars (rangeguide_ros.evaluation.matrix.verdicts), each '
             'holding only if it holds on every set: ideal sensor: RMS '
             'within 10 % or 5 mm of kalman_cv and settle within 10 %; noisy: RMS 3x below '
             'kalman_cv, and within 2.5x of the floor for sigma <= 0.05 m; where the floor '
             "holds 0.05 m max, the default holds 0.15 m. Noisy rows: the d' RMS error of "
             "the default's decisions over the last 50 s (on lagged plants predicted one lag "
             'ahead) against the posterior Cramer-Rao bound of the same path '
             '(rangeguide_ros.core.analysis.pcrb: a target accelerating as hard at random, Singer '
             "model with the per-axis RMS acceleration a [m/s^2] of the run's target, tau "
             '5 s; own pose known exactly), and after it the ratio under a second prior, '
             'turn (a unicycle whose speed and turn rate are random walks, densities matched '
             "to the run's own changes over 5 s): it knows more of a smoothly turning target, "
             'so its bound is lower and the ratio higher. Where the target does not '
             'accelerate (steady, straight: a ~ 0) the bound knows it and the estimators are '
             'not told.', '',
             '| case | floor RMS | kalman_cv RMS | default RMS (mean; worst set) | '
             'default max (mean; worst set) | kalman_cv / default | default / floor | '
             'settle kalman_cv | settle default | '
             "default d' RMS / PCRB [m/s]: Singer (mean set; worst set); turn | bars missed |",
             '|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        rate = r['rates'].get('default')
        turn = r['turn_rates'].get('default')
        lines.append(
            f'| {r["case"]} | {r["floor_steady_rms"]:.4f} | {r["kalman_cv_steady_rms"]:.4f} | '
            f'{r["default_steady_rms"]:.4f}; {r["worst_default_steady_rms"]:.4f} | '
            f'{r["default_steady_max"]:.4f}; {r["worst_default_steady_max"]:.4f} | '
            f'{r["kalman_cv_steady_rms"] / r["default_steady_rms"]:.2f}x | '
            f'{r["default_steady_rms"] / r["floor_steady_rms"]:.2f}x | '
            f'{_fmt(r["kalman_cv_settle_time"])} | {_fmt(r["default_settle_time"])} | '
            + ('-' if rate is None else f'{rate[0]:.4f} / {rate[1]:.4f} = '
               f'{rate[0] / rate[1]:.2f}x; {r["worst_rates_ratio"]["default"]:.2f}x '
               f'(a {rate[2]:.3f})'
               + ('' if turn is None else f'; {turn[0] / turn[1]:.2f}x')) + ' | '
            + ('; '.join(f'{k}: {v}' for k, v in r['failed'].items()) or '-') + ' |')
    runs = [run for r in rows for run in r['sets']]        # every case on every seed set
    noisy = [r for r in runs if r['noisy']]
    ideal = [r for r in runs if not r['noisy']]

    gain = min(noisy, key=lambda r: r['kalman_cv_steady_rms'] / r['default_steady_rms'])
    floor_ratio = max((r for r in noisy if r['sigma'] <= 0.05),
                      key=lambda r: r['default_steady_rms'] / r['floor_steady_rms'])
    ideal_ratio = max(ideal, key=lambda r: r['default_steady_rms'] / r['kalman_cv_steady_rms'])
    lines += ['', f'Worst run of each column (every case on every seed set: {len(runs)} runs '
              'of each estimate):', '',
              '| column | worst | case (seed) |', '|---|---|---|']
    for key, label in (('floor_steady_rms', 'floor RMS'), ('kalman_cv_steady_rms',
                                                           'kalman_cv RMS'),
                       ('default_steady_rms', 'default RMS'),
                       ('default_steady_max', 'default max')):
        r = max(runs, key=lambda x: x[key])
        lines.append(f'| {label} [m] | {r[key]:.4f} | {_named(r)} |')
    lines += [f'| kalman_cv / default, noisy (smallest gain) | '
              f'{gain["kalman_cv_steady_rms"] / gain["default_steady_rms"]:.2f}x | '
              f'{_named(gain)} |',
              f'| default / floor, sigma <= 0.05 m (largest) | '
              f'{floor_ratio["default_steady_rms"] / floor_ratio["floor_steady_rms"]:.2f}x | '
              f'{_named(floor_ratio)} |',
              f'| default / kalman_cv, ideal sensor (largest) | '
              f'{ideal_ratio["default_steady_rms"] / ideal_ratio["kalman_cv_steady_rms"]:.2f}x | '
              f'{_named(ideal_ratio)} |']
    lines += _bound_lines(noisy)
    lines += _against_lines(rows)
    missed = [r for r in rows if r['failed']]
    per_set = [sum(any(run['margins'][bar][0] > 1.0 for bar in run['margins'])
                   for run in (r['sets'][k] for r in rows)) for k in range(n_sets)]
    lines += ['', f'Cases missing a bar on at least one of the {n_sets} seed sets: '
              f'{len(missed)} of {len(rows)} (on each set: '
              f'{", ".join(str(k) for k in per_set)})'
              + (': ' + ', '.join(r['case'] for r in missed) if missed else '') + '.']
    if missed:
        lines += ['', '| case | bar | worst set |', '|---|---|---|']
        lines += [f'| {r["case"]} | {bar} | {text} |' for r in missed
                  for bar, text in r['failed'].items()]
    return lines


def _against_lines(rows: list[dict], worse: float = 1.05) -> list[str]:
    """Return the default against its figures before #25 (:data:`BEFORE_25`), per group."""
    base = json.loads(BEFORE_25.read_text())
    lines = ['', '### The default against the matrix before #25', '',
             f'Source: {base["source"]}. Ratio now / before of the default\'s RMS and max of '
             'd - d0 over the last 50 s: on set 0 (the same draws as before) and on the mean '
             'of the seed sets (against the one set before); geometric mean over the group, '
             f'its largest, and the cases more than {100 * (worse - 1):.0f} % worse.', '',
             '| group | figure | cases | set 0: geometric mean; largest | mean of the sets: '
             f'geometric mean; largest | more than {100 * (worse - 1):.0f} % worse (set 0; '
             'mean of the sets) |', '|---|---|---|---|---|---|']
    for noisy, group in ((False, 'ideal sensor'), (True, 'noisy sensor')):
        for key in ('steady_rms', 'steady_max'):
            ratios = []
            for r in rows:
                was = base['cases'].get(r['case'], {}).get(key)
                if r['noisy'] != noisy or not was:
                    continue
                mean = sum(s[f'default_{key}'] for s in r['sets']) / len(r['sets'])
                ratios.append((r['sets'][0][f'default_{key}'] / was, mean / was, r['case']))
            geo = [math.exp(sum(math.log(x[k]) for x in ratios) / len(ratios)) for k in (0, 1)]
            big = [max(x[k] for x in ratios) for k in (0, 1)]
            over = [sum(x[k] > worse for x in ratios) for k in (0, 1)]
            named = ', '.join(f'{c} {a:.2f}x' for a, _, c in sorted(ratios, reverse=True)
                              if a > worse)
            lines.append(f'| {group} | {key.replace("steady_", "")} | {len(ratios)} | '
                         f'{geo[0]:.3f}; {big[0]:.3f} | {geo[1]:.3f}; {big[1]:.3f} | '
                         f'{over[0]}; {over[1]}' + (f': {named}' if named else '') + ' |')
    return lines


def _named(run: dict) -> str:
    return f'{run["case"]} ({run["seed"]})'


def _bound_ratio(row: dict, estimate: str = 'default', prior: str = 'rates') -> float:
    rms, bound, _ = row[prior][estimate]
    return rms / bound


ACCELERATING = 0.005     # [m/s^2] per-axis RMS acceleration of a target that manoeuvres


def _bound_lines(noisy: list[dict]) -> list[str]:
    """Worst-case rows of the d' error against the PCRB (all noisy; accelerating targets)."""
    if not all('rates' in r for r in noisy):
        return []
    turning = [r for r in noisy if r['rates']['default'][2] >= ACCELERATING]
    out = []
    priors = [('rates', 'Singer')] + ([('turn_rates', 'turn')]
                                      if all('turn_rates' in r for r in noisy) else [])
    for label, group in (('noisy', noisy), ('noisy, accelerating target', turning)):
        for estimate in ('default', 'kalman_cv'):
            for key, prior in priors:
                worst = max(group, key=lambda r: _bound_ratio(r, estimate, key))
                best = min(group, key=lambda r: _bound_ratio(r, estimate, key))
                out.append(f"| {estimate} d' RMS / PCRB ({prior} prior), {label} "
                           f'(largest; smallest) | {_bound_ratio(worst, estimate, key):.2f}x; '
                           f'{_bound_ratio(best, estimate, key):.2f}x | '
                           f'{_named(worst)}; {_named(best)} |')
    return out


def _chatter_lines(rows: list[dict]) -> list[str]:
    lines = ['', '## Chattering on a lagged actuator', '',
             'The default estimator on lagged plants (rangeguide_ros/evaluation/matrix.py '
             'PLANTS), the sign law against boundary layers sat(sigma / phi), with and without '
             'the conditional integrator k_i (layer_integral). Switches: sign changes of u per '
             'second; TV: total variation of u per second [rad/s^2].', '',
             '| case | setting | RMS [m] | max [m] | RMS / sign law | switches/s | TV(u)/s |',
             '|---|---|---|---|---|---|---|']
    sign = {r['case']: r['rms'] for r in rows if r['setting'] == 'sign law'}
    for r in rows:
        lines.append(f'| {r["case"]} | {r["setting"]} | {r["rms"]:.4f} | {r["max"]:.4f} | '
                     f'{r["rms"] / sign[r["case"]]:.2f} | {r["switch_rate"]:.2f} | '
                     f'{r["tv_rate"]:.3f} |')
    return lines


def _theory_lines(results: dict) -> list[str]:
    f = results['falsifier']
    one, two, fast = f['workers_1'], f['workers_2'], f['fast_target']
    lines = ['## Theory tools', '',
             'Falsifier cost: `falsify config/paper_maneuver.yaml`, 2 generations of 16 runs '
             '(150 s each, kalman_turn) from the same seed.', '',
             '| where | runs | wall [s] | simulated s / wall s | worst found [m] |',
             '|---|---|---|---|---|',
             f'| one process (baseline) | {one["runs"]} | {one["wall_s"]:.1f} | '
             f'{one["sim_s_per_wall_s"]:.0f} | {one["worst"]:.6f} |',
             f'| 2 worker processes | {two["runs"]} | {two["wall_s"]:.1f} | '
             f'{two["sim_s_per_wall_s"]:.0f} | {two["worst"]:.6f} |',
             f'| ratio | | {f["speedup"]:.2f}x faster | | '
             f'{"same" if f["same_result"] else "DIFFERENT"} result |', '',
             f'`falsify config/fast_target.yaml` (the default search, 16 x 8, 2 workers): worst '
             f'final |d - d0| **{fast["value"]:.4f} m** ({fast["family"]}, gain '
             f'{fast["settings"].get("gain", float("nan")):.2f} 1/s, offset '
             f'{fast["settings"].get("offset", float("nan")):+.4f} rad, speed '
             f'{fast["settings"].get("speed_fraction", float("nan")):.3f} vmax_1; start '
             f'{fast["start_distance"]:.1f} m, meets (6)) after {fast["runs"]} runs of 3000 s '
             f'in {fast["wall_s"]:.0f} s.', '',
             "Every shipped config: `check` (the paper's verdict; the sampled loop's "
             'predicted band: the larger of the derived T A / (2 gamma) and the simulated '
             'adversaries; tolerance 0.1 m) and the worst final |d - d0| a short search '
             '(2 generations of 8, 2 workers) finds.', '',
             '| config | paper | sampled band [m] (derived / simulated) | sampled | '
             'worst found [m] | target | starts meet (6) |', '|---|---|---|---|---|---|---|']
    for r in results['theory']:
        lines.append(f'| {r["config"]} | {"holds" if r["paper_holds"] else "fails"} | '
                     f'{r["band"]:.4f} ({r["sampling_band"]:.4f} / {r["simulated_band"]:.4f}) | '
                     f'{"holds" if r["sampled_holds"] else "fails"} | {r["worst"]:.4f} | '
                     f'{r["worst_family"]} | {"yes" if r["starts_meet_6"] else "no"} |')
    return lines + ['']


def write(results: dict) -> None:
    """Write bench/results.json and bench/RESULTS.md."""
    (ROOT / 'bench' / 'results.json').write_text(json.dumps(results, indent=2, default=str))
    q = results['quality']
    lines = ['# Benchmark results', '', f'Produced by `make bench` on {results["machine"]}.',
             'Every figure is beside its baseline from the same run.', '']
    if results.get('rerun_only'):
        lines += [f'Sections rerun alone after the full run: {", ".join(results["rerun_only"])}.',
                  '']
    lines += [
             '## Closed-loop quality', '',
             'Settle: time after which |d - d0| stays within 0.05 m (ideal) / 0.10 m (noisy); '
             'ratio: settle time / time-optimal bound (shortest arc + straight path to the d0 '
             'circle at vmax_2, steady target only). RMS / max of d - d0 over the last 50 s of '
             '150 s; noisy rows: mean of seeds ' + ', '.join(map(str, SEEDS)) + '.', '',
             '| case | variant | settle [s] | t_opt [s] | ratio | RMS [m] | max [m] | '
             'switches/s | TV(u)/s [rad/s^2] |', '|---|---|---|---|---|---|---|---|---|']
    for r in q:
        lines.append(f'| {r["case"]} | {r["variant"]} | {_fmt(r["settle_time"])} | '
                     f'{_fmt(r["t_opt"])} | {_fmt(r["ratio_to_optimal"])} | {_fmt(r["rms"])} | '
                     f'{_fmt(r["max"])} | {_fmt(r["switch_rate"])} | {_fmt(r["tv_rate"])} |')
    base = {r['case']: r['rms'] for r in q if r['variant'] == 'kalman_cv (baseline)'}
    lines += ['', '### Estimator goal (noisy_uwb: sigma = 0.05 m, 20 Hz)', '',
              '| target | variant | RMS [m] | kalman_cv RMS [m] | improvement |',
              '|---|---|---|---|---|']
    for r in q:
        if 'sigma=0.05 20 Hz' in r['case'] and r['variant'] != 'kalman_cv (baseline)':
            b = base[r['case']]
            lines.append(f'| {r["case"].split()[0]} | {r["variant"]} | {r["rms"]:.4f} | '
                         f'{b:.4f} | {b / r["rms"]:.2f}x |')
    lines += _matrix_lines(results['matrix']) + _chatter_lines(results['chattering'])
    c = results['cpu_per_update']
    lines += ['', '## Cost', '',
              '| estimator + law | us per update | ratio to finite_difference |',
              '|---|---|---|']
    lines += [f'| {k} | {v["us"]:.1f} | {v["ratio_to_finite_difference"]:.2f} |'
              for k, v in c.items()]
    s = results['simulator']
    lines += ['', '| speed | value | baseline | ratio |', '|---|---|---|---|',
              f'| offline simulator (sim s / wall s) | {s["scalar_sim_s_per_wall_s"]:.0f} | '
              f'real time 1 | {s["scalar_sim_s_per_wall_s"]:.0f} |',
              f'| batch Monte Carlo (runs / s, 150 s runs) | {s["batch_runs_per_s"]:.1f} | '
              f'scalar simulator {s["scalar_runs_per_s"]:.2f} | {s["batch_over_scalar"]:.0f} |']
    if 'batch_loop_runs_per_s' in s:
        lines.append(f'| the rates of fast_target.yaml, 1000 runs together (batch_loop, the '
                     f'same decisions; runs / s, {s["batch_loop_duration_s"]:.0f} s runs) | '
                     f'{s["batch_loop_runs_per_s"]:.1f} | one at a time '
                     f'{s["batch_loop_scalar_runs_per_s"]:.2f} (verdicts the same: '
                     f'{s.get("batch_loop_same_verdicts_of_100", "?")} of 100) | '
                     f'{s["batch_loop_over_scalar"]:.0f} |')
    rows = (('noisy', 'noisy_uwb.yaml (kalman_turn, each run its own noisy sensor streams)'),
            ('multipath', 'uwb_multipath.yaml (correlated errors and spikes: refused spikes '
             'skipped on the path)'),
            ('robot', "robot.yaml (its simulation's exact odometry the filter's input)"),
            ('lagged', 'lagged_uwb.yaml (lagged drives, drifting odometry at 50 Hz the '
             "filter's input, the turn lag told, the layer's integrator)"))
    for key, what in rows:
        if f'{key}_batch_loop_runs_per_s' not in s:
            continue
        lines.append(f"| the rates of {what}, 1000 together, the runs that leave the batch's "
                     f'path ({s[f"{key}_batch_loop_off_of_200"]} of 200) simulated alone; '
                     f'runs / s, {s[f"{key}_batch_loop_duration_s"]:.0f} s runs | '
                     f'{s[f"{key}_batch_loop_runs_per_s"]:.1f} | one at a time '
                     f'{s[f"{key}_batch_loop_scalar_runs_per_s"]:.2f} (verdicts the same: '
                     f'{s.get(f"{key}_batch_loop_same_verdicts_of_100", "?")} of 100) | '
                     f'{s[f"{key}_batch_loop_over_scalar"]:.0f} |')
    if 'turning_batch_us_per_run_reading' in s:
        lines.append(f'| kalman_turn per reading, {s["turning_batch_runs"]} filters as one '
                     f'batch (turning_batch, the same bits; us a run) | '
                     f'{s["turning_batch_us_per_run_reading"]:.2f} | the scalar filter '
                     f'{s["turning_scalar_us_per_reading"]:.1f} | '
                     f'{s["turning_batch_over_scalar"]:.0f} |')
    lines += ['']
    lines += ros_layer.lines(results)
    lines += _theory_lines(results)
    lines += _rates_lines()
    (ROOT / 'bench' / 'RESULTS.md').write_text('\n'.join(lines))


RATES = ROOT / 'bench' / 'rates'    # montecarlo --out-dir bench/rates/<name>: its rates.json


def _rates_lines() -> list[str]:
    """Return the committed failure-rate runs (``montecarlo PARAMS --out-dir bench/rates/X``)."""
    rows = [row for path in sorted(RATES.glob('*/rates.json'))
            for row in json.loads(path.read_text())]
    if not rows:
        return []
    lines = ['## Failure rates (montecarlo)', '',
             "Runs drawn from each file's falsification space (target behaviour, start, "
             'noise seed), judged by rangeguide_ros.core.analysis.rates; counts with the exact '
             'one-sided '
             '95 % upper bound (Clopper-Pearson). Lost: beyond 1 m of d0 in the last 50 s, '
             "or never within the file's own tolerance (how many never came within it "
             'beside the count); a row marked "earlier definition" counted runs beyond 1 m '
             'after settling (|d - d0| <= 0.1 m for 10 s), or that never settled, and drew '
             "no file's own target model. Each run: `montecarlo PARAMS --runs N "
             '--workers W --out-dir bench/rates/NAME` (not part of `make bench`: hours at N = '
             '10 000).', '',
             '| params | runs | collisions | lost | runaways | nearest [m] | farthest [m] | '
             'wall [s] | where |', '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        cells = [f'{r[k]["count"]} ({r[k]["upper95"]:.2g})'
                 for k in ('collision', 'lost', 'runaway')]
        cells[1] += lost_split(r['lost'])
        runs = f'{r["runs"]} (interrupted)' if r.get('interrupted') else f'{r["runs"]}'
        lines.append(f'| {r.get("params") or "case " + r["case"]} | {runs} | ' + ' | '.join(cells)
                     + f' | {r["nearest"]:.3f} | {r["farthest"]:+.2f} | '
                     f'{r.get("wall_s", math.nan):.0f} | {r.get("where", "?")} |')
    return lines + ['']


SECTIONS = (('cpu_per_update', cpu_per_update), ('simulator', simulator_speed),
            ('round_trip', round_trip), ('cpu_per_message', ros_layer.cpu_per_message),
            ('overload', ros_layer.overload), ('recorder', ros_layer.recorder_throughput),
            ('trio', ros_layer.trio_rtf), ('profiles', ros_layer.profiles),
            ('quality', quality), ('matrix', matrix), ('chattering', chattering),
            ('falsifier', falsifier_cost), ('theory', theory_per_config))


def main() -> None:
    """Run every section (or, with ``--only a,b``, those, keeping the rest) and write."""
    t0 = time.perf_counter()
    results = {'machine': f'{os.cpu_count()} cores, Python {sys.version.split()[0]}'}
    sections = SECTIONS
    if len(sys.argv) == 3 and sys.argv[1] == '--only':   # development: rerun a few
        names = sys.argv[2].split(',')
        unknown = set(names) - {n for n, _ in SECTIONS}
        if unknown:
            raise SystemExit(f'bench: no section {", ".join(sorted(unknown))}')
        results = json.loads((ROOT / 'bench' / 'results.json').read_text())
        sections = tuple((n, f) for n, f in SECTIONS if n in names)
        # every section rerun since the last full run, not only this time's
        results['rerun_only'] = [n for n, _ in SECTIONS
                                 if n in names or n in results.get('rerun_only', ())]
    progress = Progress(len(sections), 'bench: sections', every=0.0)
    for name, run in sections:
        print(f'bench: {name} ...', file=sys.stderr, flush=True)
        results[name] = run()
        progress.step()
    results['bench_wall_s'] = time.perf_counter() - t0
    write(results)
    print((ROOT / 'bench' / 'RESULTS.md').read_text())
    print(f'bench took {results["bench_wall_s"]:.0f} s')


if __name__ == '__main__':
    main()
