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
``montecarlo``: evidence for the theorem, and the empirical region of convergence.

1. For each parameter set (Table I's speeds and two others), N runs from random
   initial poses whose distance meets (6), a quarter each against random
   manoeuvres within the bounds and the three closed-loop adversaries (mimic,
   evasive, cut_inside at full speed): every run the checker approves must
   converge (|d - d0| <= band over the last 30 s). Runs from starts that
   violate (6) are reported apart (the theorem says nothing of them), and so is
   the falsifier's worst case at the same bounds (a search, not a random draw).
2. Over a (v*, gamma) grid, the fraction of M random runs that converge,
   drawn beside the region where the checker approves and ellipse (7).

3. ``montecarlo PARAMS...``: failure rates of the user's own loops. Per params
   file, ``--runs`` runs drawn uniformly from its falsification space (target
   behaviour: the falsifier's manoeuvres and adversaries and the file's own
   target model; start and sensor seed within the bounds the pursuer declares),
   each judged for collision (closer than ``min_separation``), lost (beyond
   ``--lost-band``, 1 m, of d0 in the last 50 s, or never within ``--tolerance``,
   the file's own) and runaway (:mod:`~rangeguide_ros.core.analysis.rates`), each
   rate with its count, N and the exact one-sided 95 % upper bound
   (Clopper-Pearson; of the lost runs, how many never came within the tolerance,
   ``never_within``), and the settling times' distribution (``settle_time``:
   quantiles, how many never settled); then the falsifier's
   worst cases of a short search (``--falsify-runs``), judged the same way and
   reported apart (a search, not a random draw). Exit code 1 if any run of a
   file collides or runs away. Ctrl-C (or SIGTERM) keeps the runs that finished:
   the interrupted file's rates are given over them (``interrupted: true``, no
   falsifier), printed and written to ``--out``; exit 130 (143 after SIGTERM).
   ``--case NAME`` does the same for a case of the scenario matrix
   (:mod:`~rangeguide_ros.evaluation.matrix`, its default estimate: the params
   :func:`~rangeguide_ros.evaluation.matrix.params_of` builds), its row named by
   ``case``.

What it shows (1, 2): on these bounds, for an ideal sensor at 50 Hz with
finite-difference d', no approved run and no adversary found fails. What it
does not: a proof, other estimators or noisy sensors (``falsify`` and
``check`` take those from a params file), or targets beyond the policies
searched.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import json
import math
from pathlib import Path
import re
import sys
import time
from typing import Any, Sequence

import numpy as np

from ..app.cases import write_case
from ..app.cli import add_out_dir, output_dir_problem, Parser, run_cli
from ..app.parallel import add_arguments, Interrupted, Runner
from ..app.progress import Progress
from ..core.analysis.falsify import (batch_outcomes, cross_entropy, least_start_distance,
                                     quick_runs, quick_worst, search_space, SearchSpace)
from ..core.analysis.rates import (batch_verdicts, clopper_pearson_upper, escapable,
                                   Judgement, LOST_BAND, rate_candidates, run_verdict,
                                   RunVerdict)
from ..core.analysis.theory import Bounds, check, condition7_lhs_of
from ..core.errors import UserError
from ..core.files import make_folder, write_atomic
from ..core.guidance.law import GuidanceLaw
from ..core.kinematics import UnicycleLimits, UnicycleState
from ..core.world.batch import POLICIES, simulate_batch
from ..core.world.batch_loop import batch_problem, MIN_BATCH
from ..core.world.sensor import RangeSensorConfig
from ..core.world.simulator import DEFAULT_DURATION, Scenario

__all__ = ['EVIDENCE_SETS', 'Evidence', 'evidence', 'format_evidence', 'lost_split', 'main',
           'random_starts', 'region', 'region_figure', 'scenario_of_bounds',
           'settle_distribution']

# Table I speeds and turn rates with d0 raised so that Theorem 3.1 applies, and two
# sets with other speeds: a faster pursuer, and a target at 40 % of the pursuer's speed.
EVIDENCE_SETS = {
    'maneuver_d0_7': Bounds(0.5, 1.0, 0.15, 0.5, 0.01, 0.3, 0.83, 7.0),
    'maneuver_d0_6_vstar_0.2': Bounds(0.5, 1.0, 0.15, 0.5, 0.0, 0.25, 0.8, 6.0),
    'steady_table_I': Bounds(0.5, 1.0, 0.0, 0.0, 0.0, 0.3, 0.83, 2.0),
    'fast_pursuer_d0_4': Bounds(1.0, 2.0, 0.3, 0.5, 0.05, 0.5, 0.6, 4.0),
    'fast_target_d0_5': Bounds(1.0, 1.5, 0.4, 0.3, 0.02, 0.3, 1.0, 5.0),
}
CHUNK = 100         # runs per task: the unit of work a worker takes
BATCH = 1000        # runs advanced together in one task of the rates (batch_loop): a step
#                     costs ~1.3 ms whatever N beside ~2-4 us a run (noisy_uwb's 1000
#                     runs: 10.3 CPU-s together, 13.6 as two of 500); seconds to two
#                     minutes a task, so Ctrl-C loses little and progress moves
DRAWS_LISTED = 100  # failed draws a rates row names, per failure


@dataclass(frozen=True)
class Evidence:
    """
    Outcome of one parameter set.

    ``runs`` start meeting (6); ``approved`` of them the checker approves and
    ``converged_approved`` of those converge; ``per_policy`` gives (runs,
    converged) per target policy. ``violating_*``: runs from starts that violate
    (6). ``falsified_*``: the falsifier's worst final |d - d0| and its target.
    """

    name: str
    runs: int
    approved: int
    converged_approved: int
    worst_final_error: float
    worst_settle_time: float
    per_policy: dict[str, list[int]] = field(default_factory=dict)
    violating_runs: int = 0
    violating_converged: int = 0
    violating_worst_final_error: float = math.nan
    falsified_worst: float = math.nan
    falsified_target: str = ''


def random_starts(b: Bounds, n: int, rng: np.random.Generator, spread: float = 8.0,
                  violate: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return pursuer (n, 3) and target (n, 4) initial states, and d(0).

    d(0) meets (6) by 5 % or more; with ``violate`` it lies between d0 / 2 and
    the least d(0) that meets (6) instead.
    """
    need = least_start_distance(b)
    need = b.d0 if need is None else need
    if violate:
        d_init = rng.uniform(0.5 * b.d0, need, n)
    else:
        d_init = rng.uniform(1.05 * need, 1.05 * need + spread, n)
    bearing = rng.uniform(-math.pi, math.pi, n)
    pursuer = np.c_[np.zeros(n), np.zeros(n), rng.uniform(-math.pi, math.pi, n)]
    target = np.c_[d_init * np.cos(bearing), d_init * np.sin(bearing),
                   rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, b.vmax1, n)]
    return pursuer, target, d_init


def _chunk(task: tuple[Bounds, int, int, bool, float]) -> dict[str, np.ndarray]:
    """Run one chunk of runs (a top-level function: it runs on workers)."""
    b, n, seed, violate, band = task
    rng = np.random.default_rng(seed)
    pursuer, target, d_init = random_starts(b, n, rng, violate=violate)
    approved = np.array([check(replace(b, d_init=float(x))).holds for x in d_init])
    policy = np.arange(n) % len(POLICIES)
    res = simulate_batch(gamma=b.gamma, delta=b.delta, d0=b.d0, vmax2=b.vmax2, umax2=b.umax2,
                         vmax1=b.vmax1, umax1=b.umax1, amax1=b.amax1, pursuer0=pursuer,
                         target0=target, band=band, seed=seed + 1, policy=policy)
    return {'approved': approved, 'policy': policy, 'converged': res.converged,
            'final_error': res.final_error, 'settle_time': res.settle_time}


def _tasks(b: Bounds, n: int, seed: int, violate: bool, band: float) -> list[tuple]:
    sizes = [min(CHUNK, n - k) for k in range(0, n, CHUNK)]
    return [(b, size, seed + 1000 * i + (500 if violate else 0), violate, band)
            for i, size in enumerate(sizes)]


def _join(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def scenario_of_bounds(b: Bounds, duration: float = DEFAULT_DURATION) -> Scenario:
    """Return the scalar scenario of a parameter set: ideal 50 Hz sensor, finite differences."""
    return Scenario(law=GuidanceLaw(b.d0, b.vmax2, b.umax2, b.gamma, b.delta),
                    pursuer_start=UnicycleState(0.0, 0.0, 0.0),
                    target_start=UnicycleState(-10.0, 0.0, 0.0),
                    target_limits=UnicycleLimits(b.vmax1, b.umax1, b.amax1),
                    estimator='finite_difference', sensor=RangeSensorConfig(rate_hz=50.0),
                    duration=duration)


def evidence(name: str, b: Bounds, n: int, *, seed: int = 0, band: float = 0.1,
             runner: Runner | None = None, falsify_runs: int = 16) -> Evidence:
    """Run n closed loops from starts meeting (6), n // 4 from starts violating it, a search."""
    runner = runner or Runner()
    ok_tasks = _tasks(b, n, seed, False, band)
    bad_tasks = _tasks(b, max(n // 4, 1), seed, True, band) \
        if least_start_distance(b) is not None else []
    parts = runner.run(_chunk, ok_tasks + bad_tasks)
    good = _join(parts[:len(ok_tasks)])
    approved, conv = good['approved'], good['converged']
    per_policy = {p: [int((good['policy'] == i).sum()),
                      int(((good['policy'] == i) & conv).sum())]
                  for i, p in enumerate(POLICIES)}
    out: dict[str, Any] = {}
    if bad_tasks:
        bad = _join(parts[len(ok_tasks):])
        out = {'violating_runs': len(bad['converged']),
               'violating_converged': int(bad['converged'].sum()),
               'violating_worst_final_error': float(bad['final_error'].max())}
    if falsify_runs:
        space = search_space(scenario_of_bounds(b), b, band=band)
        found = quick_worst(space, runner, falsify_runs, seed,
                            Progress(quick_runs(falsify_runs), f'montecarlo {name}: falsifier '
                                     'runs'))
        if found is not None:
            out.update(falsified_worst=found[1].value, falsified_target=found[0].family)
    ok = conv & approved
    return Evidence(name, n, int(approved.sum()), int(ok.sum()),
                    float(good['final_error'][approved].max()) if approved.any() else math.nan,
                    float(good['settle_time'][approved].max()) if approved.any() else math.nan,
                    per_policy, **out)


def region(b: Bounds, *, cells: int = 10, runs: int = 12, seed: int = 0, band: float = 0.1,
           d_init: float = 14.0) -> dict[str, np.ndarray]:
    """Return the convergence fraction on a (v*, gamma) grid, with the checker's verdict."""
    v_stars = np.linspace(0.04, 0.96, cells) * (b.vmax2 - b.vmax1)
    gammas = np.linspace(0.05, 1.2, cells)
    vs, gs = np.meshgrid(v_stars, gammas)
    rng = np.random.default_rng(seed)
    n = vs.size * runs
    bearing = rng.uniform(-math.pi, math.pi, n)
    pursuer = np.c_[np.zeros(n), np.zeros(n), rng.uniform(-math.pi, math.pi, n)]
    target = np.c_[d_init * np.cos(bearing), d_init * np.sin(bearing),
                   rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, b.vmax1, n)]
    g = np.repeat(gs.ravel(), runs)
    res = simulate_batch(gamma=g, delta=np.repeat(vs.ravel(), runs) / g, d0=b.d0,
                         vmax2=b.vmax2, umax2=b.umax2, vmax1=b.vmax1, umax1=b.umax1,
                         amax1=b.amax1, pursuer0=pursuer, target0=target, band=band,
                         seed=seed + 1)
    fraction = res.converged.reshape(-1, runs).mean(axis=1).reshape(vs.shape)
    approved = np.array([check(replace(b, gamma=float(gg), delta=float(v / gg),
                                       d_init=d_init)).holds
                         for v, gg in zip(vs.ravel(), gs.ravel())]).reshape(vs.shape)
    return {'v_star': vs, 'gamma': gs, 'fraction': fraction, 'approved': approved}


def region_figure(b: Bounds, reg: dict[str, np.ndarray], d_init: float = 14.0) -> Any:
    """
    Return the figure of :func:`region`: fraction converged, with what the checker approves.

    Legend: the black contour is the checker's approved boundary, the blue ones
    ellipse (7) at lambda = 2, 4 and infinity.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.lines import Line2D
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    mesh = ax.pcolormesh(reg['v_star'], reg['gamma'], reg['fraction'], shading='nearest',
                         cmap='RdYlGn', vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label='fraction of random runs that converge')
    ax.contour(reg['v_star'], reg['gamma'], reg['approved'].astype(float), levels=[0.5],
               colors='k', linewidths=1.5)
    vv = np.linspace(0.001, b.vmax2 - b.vmax1, 200)
    gg = np.linspace(0.001, reg['gamma'].max(), 200)
    V, G = np.meshgrid(vv, gg)
    styles = ((2.0, ':'), (4.0, '--'), (1e6, '-.'))
    for lam, style in styles:
        lhs = condition7_lhs_of(G, V, lam, vmax1=b.vmax1, vmax2=b.vmax2, umax1=b.umax1,
                                umax2=b.umax2, amax1=b.amax1)
        ax.contour(V, G, lhs - (b.vmax2 - b.vmax1) ** 2, levels=[0], colors='b',
                   linestyles=style, linewidths=1)
    handles = [Line2D([], [], color='k', lw=1.5, label='boundary the checker approves')]
    handles += [Line2D([], [], color='b', ls=style, lw=1,
                       label=f'(7) at lambda = {"inf" if lam > 1e5 else f"{lam:g}"}')
                for lam, style in styles]
    ax.legend(handles=handles, loc='upper right', fontsize=8, framealpha=0.9)
    ax.set(xlabel='v* [m/s]', ylabel='gamma [1/s]',
           title=f'Convergence region: d0 = {b.d0:g} m, d(0) = {d_init:g} m, '
                 f'{DEFAULT_DURATION:g} s runs')
    fig.tight_layout()
    return fig


def _figure(b: Bounds, reg: dict[str, np.ndarray], path: Path) -> Path:
    from ..app.figures import save_figure
    fig = region_figure(b, reg)
    make_folder(path.parent)
    return save_figure(fig, path)


def format_evidence(e: Evidence, band: float) -> str:
    """Return the lines of one parameter set's evidence."""
    policies = ', '.join(f'{p} {c}/{r}' for p, (r, c) in e.per_policy.items())
    lines = [f'{e.name}: {e.runs} runs from starts meeting (6), approved {e.approved}, '
             f'converged among approved {e.converged_approved} ({policies}); worst final '
             f'|d-d0| {e.worst_final_error:.3f} m, worst settle {e.worst_settle_time:.1f} s']
    if e.violating_runs:
        lines.append(f'  starts violating (6), not covered by the theorem: '
                     f'{e.violating_converged}/{e.violating_runs} converged, worst final '
                     f'|d-d0| {e.violating_worst_final_error:.3f} m')
    if e.falsified_target:
        lines.append(f'  falsifier worst case: {e.falsified_worst:.4f} m ({e.falsified_target})'
                     f', {"within" if e.falsified_worst <= band else "BEYOND"} the {band:g} m '
                     'band')
    return '\n'.join(lines)


FAILURES = ('collision', 'lost', 'runaway')


class RatesInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`rates_of`: ``row`` holds the rates of the runs that finished."""

    def __init__(self, row: dict[str, Any] | None) -> None:
        """Keep the partial row (None: no run finished)."""
        super().__init__()
        self.row = row


Source = Path | str
"""What ``rates_of`` draws from: a params file, or a matrix case's name."""


def _params_of(source: Source) -> dict[str, Any]:
    """Return the sections of a params file, or of a matrix case's default estimate."""
    from ..params.scenario import load_params_file
    if isinstance(source, Path):
        return load_params_file(source)
    from ..evaluation.matrix import CASES, params_of
    case = next((c for c in CASES if c.name == source), None)
    if case is None:
        raise UserError(f'--case {source}: no such matrix case (rangeguide_ros.evaluation.'
                        'matrix.CASES names them)')
    return params_of(case, 'default')


def rate_space(path: Source) -> tuple[dict[str, Any], SearchSpace, float]:
    """Return the sections, the space the rates draw from and min_separation of a source."""
    from ..params.pursuer_config import min_separation_of
    from ..params.scenario import bounds_from_params, ParamsFileError, scenario_from_params
    params = _params_of(path)
    try:
        bounds = bounds_from_params(params)
        space = search_space(scenario_from_params(params), bounds)
        limit = min_separation_of(params['pursuer'])
    except UserError as err:
        raise ParamsFileError(f'{path}: {err}') from err
    return params, escapable(space, bounds, limit), limit


def write_draw(path: Source, seed: int, k: int, out: Path) -> Path:
    """
    Write draw ``k`` (from 0) of ``montecarlo PATH --seed SEED`` as a case in ``out``.

    ``out/<stem>_seed<SEED>_draw<k>.yaml`` and its target's command table:
    ``simulate`` of it repeats that run bit for bit (the draws of a seed do not
    depend on ``--runs``: the first k + 1 are the same for any larger count). A
    matrix case's stem is its name with each run of other characters than letters,
    digits and ``.=@-`` made one ``_``.
    """
    params, space, _ = rate_space(path)
    c = rate_candidates(k + 1, seed)[k]
    what = f'Draw {k} of montecarlo --seed {seed}'
    if isinstance(path, Path):
        return write_case(path, space, c, out, f'{path.stem}_seed{seed}_draw{k}', what)
    stem = re.sub(r'[^A-Za-z0-9.=@-]+', '_', path)
    return write_case(f'matrix case {path}', space, c, out, f'{stem}_seed{seed}_draw{k}',
                      what, sections=params)


def rates_of(path: Source, runs: int, runner: Runner, *, seed: int = 0,
             falsify_runs: int = 16, tolerance: float | None = None,
             lost_band: float = LOST_BAND) -> dict[str, Any]:
    """
    Return the failure rates of one params file or matrix case (the module docstring, 3).

    :param tolerance: on |d - d0| [m]; default the file's own (``settling_band_of``).
    :raises RatesInterrupted: on Ctrl-C, with the rates of the runs that finished.
    """
    from ..params.scenario import settling_band_of
    params, space, limit = rate_space(path)
    judgement = Judgement(settling_band_of(params) if tolerance is None else tolerance,
                          lost_band)
    started = time.monotonic()
    candidates = rate_candidates(runs, seed)
    size = runner.chunk_size(runs, BATCH)
    batched = not batch_problem(space.base) and size >= MIN_BATCH
    where = f'{runner.where}, batches of {size}' if batched else runner.where
    label = path.name if isinstance(path, Path) else path
    progress = Progress(runs, f'montecarlo {label} ({where}): runs')
    try:
        if batched:     # batches of runs advanced together (the same verdicts)
            verdicts: list[RunVerdict] = runner.run_batched(
                batch_verdicts, candidates, space, limit, judgement, progress=progress,
                most=BATCH)
        else:
            verdicts = runner.run(run_verdict, candidates, space, limit, judgement,
                                  progress=progress)
    except Interrupted as stop:
        done = [v for v in stop.results if v is not None]
        raise RatesInterrupted(_rates_row(path, done, space, limit, runner, started,
                                          judgement) if done else None) from None
    row = _rates_row(path, verdicts, space, limit, runner, started, judgement)
    row['batched'] = batched
    row['seed'] = seed
    if falsify_runs > 0:
        population = max(2, min(8, falsify_runs))        # the search needs two a generation
        generations = max(falsify_runs // population, 1)
        search = Progress(population * generations + min(8, population * generations),
                          f'montecarlo {label}: falsifier runs')
        try:
            found = cross_entropy(space, lambda b: runner.run_batched(batch_outcomes, b, space,
                                                                      progress=search),
                                  population=population, generations=generations, seed=seed)
            worst = sorted(found.evaluated, key=lambda co: -co[1].value)[:8]
            judged = runner.run_batched(batch_verdicts, [c for c, _ in worst], space, limit,
                                        judgement, progress=search)
        except KeyboardInterrupt:          # the runs are whole: keep them, without the search
            raise RatesInterrupted(row) from None
        row['falsifier'] = {'runs': len(judged),
                            **{name: sum(getattr(v, name) for v in judged)
                               for name in FAILURES},
                            'nearest': min(v.nearest for v in judged)}
    return row


def _rates_row(path: Source, verdicts: list[RunVerdict], space: Any, limit: float,
               runner: Runner, started: float,
               judgement: Judgement = Judgement()) -> dict[str, Any]:
    """Return the rates over ``verdicts``, the runs that finished."""
    runs = len(verdicts)
    row: dict[str, Any] = {('params' if isinstance(path, Path) else 'case'): str(path),
                           'runs': runs, 'min_separation': limit,
                           'start_distances': list(space.r_range),
                           'nearest': min(v.nearest for v in verdicts),
                           'worst_after_settle': max((v.worst_after_settle for v in verdicts
                                                      if math.isfinite(v.worst_after_settle)),
                                                     default=math.nan),
                           'farthest': max(v.farthest for v in verdicts),
                           'where': runner.where, 'wall_s': time.monotonic() - started}
    for name in FAILURES:
        k = sum(getattr(v, name) for v in verdicts)
        row[name] = {'count': k, 'rate': k / runs,
                     'upper95': clopper_pearson_upper(k, runs)}
    # what lost means here, and of the lost runs those never within the tolerance
    row['lost'].update(definition=judgement.describe(), tolerance=judgement.tolerance,
                       band=judgement.lost_band, window=judgement.lost_window,
                       never_within=sum(not v.within for v in verdicts))
    row['settle_time'] = settle_distribution([v.settle_time for v in verdicts],
                                             judgement.settle_hold)
    # which draws failed (their numbers, at most DRAWS_LISTED each): --write-case K
    row['failed_draws'] = {name: [k for k, v in enumerate(verdicts) if getattr(v, name)]
                           [:DRAWS_LISTED] for name in FAILURES}
    return row


def settle_distribution(times: Sequence[float], hold: float) -> dict[str, Any]:
    """Return the settling times' quantiles [s] and how many runs never settled."""
    settled = np.sort(np.array([t for t in times if math.isfinite(t)]))
    out: dict[str, Any] = {'hold': hold, 'settled': int(settled.size),
                           'never': len(times) - int(settled.size)}
    for name, q in (('p50', 0.5), ('p90', 0.9), ('p99', 0.99)):
        out[name] = float(np.quantile(settled, q)) if settled.size else math.nan
    out['max'] = float(settled[-1]) if settled.size else math.nan
    return out


def lost_split(lost: dict[str, Any]) -> str:
    """
    Return '; N never within T m' for a rates row's lost count ('' for none lost).

    A row written under the earlier definition (lost: never settled, or beyond 1 m
    after settling) says so: '; N never settled (earlier definition)'; one before
    that split: '; not split (earlier definition)'.
    """
    if 'definition' in lost:
        return (f'; {lost["never_within"]} never within {lost["tolerance"]:g} m'
                if lost['count'] else '')
    if 'never_settled' in lost:
        split = f'; {lost["never_settled"]} never settled' if lost['count'] else ''
    else:
        split = '; not split' if lost['count'] else ''
    return split + ' (earlier definition)'


def format_rates(row: dict[str, Any]) -> str:
    """Return one file's failure rates in a few lines."""
    parts = [f'{name} {row[name]["count"]}/{row["runs"]} (95 % upper '
             f'{row[name]["upper95"]:.2g}{lost_split(row[name]) if name == "lost" else ""})'
             for name in FAILURES]
    cut = ' (interrupted)' if row.get('interrupted') else ''
    lines = [f'{row.get("params", row.get("case"))}{cut}: ' + ', '.join(parts),
             f'  nearest {row["nearest"]:.3f} m (min_separation {row["min_separation"]:.3f} m),'
             f' worst |d - d0| after settling {row["worst_after_settle"]:.3f} m, farthest '
             f'{row["farthest"]:+.2f} m from the start; starts '
             f'{row["start_distances"][0]:.2f}-{row["start_distances"][1]:.2f} m']
    if 'definition' in row['lost']:
        lines.append(f'  lost: {row["lost"]["definition"]}')
    st = row.get('settle_time')
    if st:
        lines.append(f'  settling ({st["hold"]:g} s within the tolerance): {st["settled"]} of '
                     f'{st["settled"] + st["never"]} runs, p50 {st["p50"]:.1f} s, p90 '
                     f'{st["p90"]:.1f} s, p99 {st["p99"]:.1f} s, max {st["max"]:.1f} s')
    failed = row.get('failed_draws', {})
    if any(failed.values()):
        lines.append('  failed draws (the same --seed, --runs 0 --write-case K --out-dir DIR '
                     'writes one as a case): '
                     + '; '.join(f'{name} ' + ', '.join(map(str, ks[:10]))
                                 + (' ...' if len(ks) > 10 else '')
                                 for name, ks in failed.items() if ks))
    f = row.get('falsifier')
    if f:
        lines.append(f'  falsifier\'s {f["runs"]} worst: ' + ', '.join(
            f'{name} {f[name]}' for name in FAILURES) + f', nearest {f["nearest"]:.3f} m')
    return '\n'.join(lines)


def _rates_main(args: Any) -> int:
    rows = []
    for path in args.params:
        if not path.is_file():
            raise UserError(f'{path}: no such params file')
    sources: list[Source] = [*args.params, *args.case]
    for name in args.case:
        _params_of(name)                  # an unknown name: one line before any run
    if args.runs == 0:                    # only the draws asked for, no sweep
        for path in sources:
            for k in args.write_case:
                print(f'{path}: draw {k} written: {write_draw(path, args.seed, k, args.out)}')
        return 0
    with Runner(args.workers, args.scheduler) as runner:
        for path in sources:
            try:
                rows.append(rates_of(path, args.runs, runner, seed=args.seed,
                                     falsify_runs=args.falsify_runs,
                                     tolerance=args.tolerance, lost_band=args.lost_band))
            except KeyboardInterrupt as stop:
                partial = stop.row if isinstance(stop, RatesInterrupted) else None
                if partial is not None:
                    partial['interrupted'] = True
                    rows.append(partial)
                whole = len(rows) - (partial is not None)
                print(f'montecarlo: interrupted after {whole} params files or cases'
                      + (f' and {partial["runs"]} of {args.runs} runs of {path}'
                         if partial is not None else ''), file=sys.stderr)
                for row in rows:
                    print(format_rates(row))
                _write_rates(args.out, rows)
                return 130
            print(format_rates(rows[-1]), flush=True)
            for k in args.write_case:
                print(f'  draw {k} written: {write_draw(path, args.seed, k, args.out)}')
    _write_rates(args.out, rows)
    bad = [r for r in rows if r['collision']['count'] or r['runaway']['count']
           or (r.get('falsifier') and (r['falsifier']['collision'] or r['falsifier']['runaway']))]
    return 1 if bad else 0


def _write_rates(out: Path | None, rows: list[dict[str, Any]]) -> None:
    """Write the rows to ``out/rates.json`` (when asked and there are any)."""
    if out is not None and rows:
        make_folder(out)
        write_atomic(out / 'rates.json', json.dumps(rows, indent=2))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``montecarlo``."""
    parser = Parser(prog='montecarlo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', nargs='*', type=Path,
                        help='params files: their failure rates (else the built-in evidence)')
    parser.add_argument('--case', action='append', default=[], metavar='NAME',
                        help="a scenario matrix case's failure rates, as for PARAMS "
                        '(repeatable; e.g. s0.05@20/sinusoidal/d0=2/table1/ideal)')
    parser.add_argument('--runs', type=int, default=200, help='runs per parameter set (>= 1; '
                        '0 with --write-case: only write those draws)')
    parser.add_argument('--cells', type=int, default=10, help='grid cells per axis')
    parser.add_argument('--seed', type=int, default=0, help='seed of the draws (0): another '
                        'seed draws other runs (a rerun with the same seed repeats them)')
    parser.add_argument('--falsify-runs', type=int, default=16,
                        help='falsifier runs per parameter set (0: none; else at least 2)')
    parser.add_argument('--tolerance', type=float, metavar='M',
                        help='with PARAMS: a run never within this of d0 [m] is lost '
                        "(default: the file's own, 0.05 ideal sensor, 0.10 noisy)")
    parser.add_argument('--lost-band', type=float, default=LOST_BAND, metavar='M',
                        help='with PARAMS: a run beyond this of d0 [m] in its last 50 s is '
                        f'lost (default {LOST_BAND:g})')
    parser.add_argument('--write-case', type=int, action='append', default=[], metavar='K',
                        help='with PARAMS or --case, and --out-dir: write draw K (from 0) of '
                        'each file or case as a case simulate repeats bit for bit '
                        '(repeatable; the draws of a seed do not depend on --runs)')
    add_out_dir(parser, 'region.png and evidence.json (with PARAMS: rates.json, cases)')
    add_arguments(parser)
    args = parser.parse_args(argv)
    if args.write_case and (not (args.params or args.case) or args.out is None):
        parser.error('--write-case needs PARAMS or --case, and --out-dir')
    if any(k < 0 for k in args.write_case):
        parser.error('--write-case K must be >= 0 (draws count from 0)')
    if args.runs == 0 and not args.write_case:
        parser.error('--runs 0 is for --write-case: only the draws asked for')
    if args.out is not None and (problem := output_dir_problem('--out-dir', args.out)):
        parser.error(problem)
    if args.runs < 0 or args.cells < 2 or args.falsify_runs < 0:
        parser.error('--runs must be >= 1, --cells >= 2 and --falsify-runs >= 0')
    for flag, value in (('--tolerance', args.tolerance), ('--lost-band', args.lost_band)):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            parser.error(f'{flag} must be a length > 0 [m], got {value!r}')
    band = 0.1

    def body() -> int:
        if args.params or args.case:
            return _rates_main(args)
        progress = Progress(len(EVIDENCE_SETS) + (args.out is not None),
                            'montecarlo: parameter sets', every=0.0)
        rows = []
        with Runner(args.workers, args.scheduler) as runner:
            try:
                for name, b in EVIDENCE_SETS.items():
                    rows.append(evidence(name, b, args.runs, runner=runner, band=band,
                                         seed=args.seed, falsify_runs=args.falsify_runs))
                    progress.step()
            except KeyboardInterrupt:
                print(f'montecarlo: interrupted after {len(rows)} parameter sets',
                      file=sys.stderr)
                for e in rows:
                    print(format_evidence(e, band))
                return 130
        for e in rows:
            print(format_evidence(e, band))
        if args.out is not None:
            b = EVIDENCE_SETS['maneuver_d0_7']
            reg = region(b, cells=args.cells, seed=args.seed)
            progress.step()
            print(f'figure: {_figure(b, reg, args.out / "region.png")}')
            write_atomic(args.out / 'evidence.json',
                         json.dumps([e.__dict__ for e in rows], indent=2))
        failed = [e.name for e in rows if e.converged_approved != e.approved
                  or (e.falsified_target and e.falsified_worst > band)]
        return 1 if failed else 0
    return run_cli('montecarlo', body)


if __name__ == '__main__':
    sys.exit(main())
