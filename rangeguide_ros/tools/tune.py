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
``tune``: propose gamma and delta that meet the paper's conditions and converge fastest.

Candidates (v*, gamma) on a grid are kept when the conditions hold for some
lambda with a 5 % margin on (7) / (11); the most promising by a simple time
estimate are simulated (the params file's own loop: estimator, sensor, plant)
against a set of target manoeuvres within the bounds, beside the file's current
gains when the conditions hold for them (all the candidates' runs advanced
together where the batch engine takes them: the same settling times, bit for
bit), and the one with the shortest worst-case settling time wins — so a
proposal is never slower than the current gains over the same targets. Before
it is proposed, the falsifier searches it (``falsify``'s adversaries and
starts) and a candidate whose worst final |d - d0| leaves the band is passed
over. ``--write`` saves the params file with
the proposal.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import json
import math
from pathlib import Path
import sys
from typing import Any, Sequence

import numpy as np

from ..app.cli import output_file_problem, Parser, run_cli
from ..app.parallel import add_arguments, Runner
from ..app.progress import Progress
from ..app.reports import format_report
from ..core.analysis.falsify import quick_runs, quick_worst, search_space
from ..core.analysis.theory import Bounds, check, Report
from ..core.files import write_atomic
from ..core.metrics import settle_time
from ..core.world.batch_loop import BatchRuns, each_run
from ..core.world.simulator import Scenario, simulate
from ..params.safeyaml import dump_yaml, load_yaml_file
from ..params.scenario import bounds_from_params, load_params_file, scenario_from_params

__all__ = ['MANEUVERS', 'Proposal', 'main', 'propose']

# (model, settings) of the target manoeuvres a proposal is simulated against.
MANEUVERS: tuple[tuple[str, dict[str, Any]], ...] = (
    ('straight', {}), ('constant_turn', {'turn_fraction': 1.0}),
    ('constant_turn', {'turn_fraction': -1.0}), ('sinusoidal', {'period': 30.0}),
    ('evasive', {}), ('random', {}),
)
MARGIN = 0.05


@dataclass(frozen=True)
class Proposal:
    """
    The tuned gains, their worst simulated settling time and the condition report.

    ``current``: the file's own gains were the fastest. ``falsified_worst``: the
    falsifier's worst final |d - d0| for these gains, and its target.
    """

    gamma: float
    delta: float
    v_star: float
    settle_time: float
    per_maneuver: dict[str, float]
    report: Report
    current: bool = False
    falsified_worst: float = math.nan
    falsified_target: str = ''
    current_settle_time: float = math.nan


def _acceptable(r: Report) -> bool:
    return r.holds and all(c.margin >= MARGIN * abs(c.bound) for c in r.conditions
                           if c.name in ('(7)', '(11)'))


def _estimate(b: Bounds, band: float) -> float:
    d_init = b.d_init if b.d_init is not None else 10.0 * b.d0
    far = max(0.0, abs(d_init - b.d0) - b.delta)
    return math.pi / b.umax2 + far / b.v_star + math.log(max(b.delta / band, 1.0)) / b.gamma


def _maneuvers(base: Scenario, b: Bounds) -> list[tuple[str, Scenario]]:
    """Return the runs a candidate's gains are simulated in: (maneuver name, scenario)."""
    law = dataclasses.replace(base.law, gamma=b.gamma, delta=b.delta)
    cases = [('stationary', {})] if b.steady else list(MANEUVERS)
    return [(model + (f'{settings["turn_fraction"]:+g}' if 'turn_fraction' in settings
                      else ''),
             dataclasses.replace(base, law=law, target_model=model, target_settings=settings))
            for model, settings in cases]


def _settle_times(band: float, scenarios: Sequence[Scenario]) -> list[float]:
    """
    Return each run's settling time within ``band`` [m] of d0 (:func:`settle_time`).

    The runs are advanced together where they can be (batch_loop: the same figures,
    bit for bit), else simulated one by one. A top-level function: a worker takes a
    batch.
    """
    def from_batch(runs: BatchRuns, k: int, _: Scenario) -> float:
        assert runs.steady is not None
        return float(runs.steady.settle_time[k])

    def alone(sc: Scenario) -> float:
        r = simulate(sc)
        return settle_time(r.t, r.d - sc.law.d0, band)
    return each_run(scenarios, from_batch, alone, tolerance=band, hold=0.0, window=50.0,
                    band=band)


def _falsified(base: Scenario, b: Bounds, band: float, runs: int,
               runner: Runner) -> tuple[float, str]:
    """Return the falsifier's worst final |d - d0| for gains ``b`` and its target."""
    law = dataclasses.replace(base.law, gamma=b.gamma, delta=b.delta)
    space = search_space(dataclasses.replace(base, law=law), b, band=band)
    progress = Progress(quick_runs(runs), f'tune: falsifier runs on gamma {b.gamma:.3g}, '
                        f'delta {b.delta:.3g}')
    found = quick_worst(space, runner, runs, progress=progress)
    return (found[1].value, found[0].family) if found is not None else (math.nan, '')


def propose(params: dict, *, d_init: float | None = None, band: float = 0.05,
            grid: int = 14, simulate_best: int = 6, falsify_runs: int = 16,
            runner: Runner | None = None) -> Proposal | None:
    """
    Return the best proposal for resolved node parameters (None: no candidate qualifies).

    The file's current gains compete when the conditions hold for them; candidates
    go to the falsifier fastest first, and the first whose worst case stays in the
    band is proposed (``falsify_runs`` = 0 skips the falsifier).
    """
    runner = runner or Runner()
    base_b = bounds_from_params(params, d_init)
    base = scenario_from_params(params)
    limit = base_b.vmax2 - base_b.vmax1
    candidates = []
    for v_star in np.linspace(0.05, 0.98, grid) * limit:
        for gamma in np.geomspace(0.02, 5.0, grid):
            b = dataclasses.replace(base_b, gamma=float(gamma), delta=float(v_star / gamma))
            r = check(b)
            if _acceptable(r):
                candidates.append((_estimate(b, band), b, r, False))
    candidates.sort(key=lambda c: c[0])
    chosen = candidates[:simulate_best]
    current = check(base_b)
    if current.holds:
        chosen.append((0.0, base_b, current, True))
    if not chosen:
        return None
    runs = [(i, name, sc) for i, (_, b, _, _) in enumerate(chosen)
            for name, sc in _maneuvers(base, b)]
    progress = Progress(len(runs), f"tune: the {len(chosen)} candidates' runs")
    times = runner.run_batched(_settle_times, [sc for _, _, sc in runs], band,
                               progress=progress)
    per: list[dict[str, float]] = [{} for _ in chosen]
    for (i, name, _), t in zip(runs, times):
        per[i][name] = t
    settles = [(max(m.values()), m) for m in per]
    ranked = sorted(zip(chosen, settles), key=lambda cs: (cs[1][0], not cs[0][3]))
    current_settle = next((w for (_, _, _, cur), (w, _) in zip(chosen, settles) if cur),
                          math.nan)
    for (_, b, r, is_current), (worst, times) in ranked:
        worst_found, target = (math.nan, '') if falsify_runs == 0 else _falsified(
            base, b, band, falsify_runs, runner)
        if falsify_runs and not worst_found <= band:
            continue
        return Proposal(b.gamma, b.delta, b.v_star, worst, times, r, is_current,
                        worst_found, target, current_settle)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tune``."""
    parser = Parser(prog='tune', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', type=Path, help='params file with the bounds, d0 and poses')
    parser.add_argument('--d-init', type=float, help='initial distance d(0) [m]')
    parser.add_argument('--band', type=float, default=0.05, help='settling band [m]')
    parser.add_argument('--write', type=Path, help='write the params file with the proposal')
    parser.add_argument('--json', action='store_true')
    parser.add_argument('--falsify-runs', type=int, default=16,
                        help='falsifier runs that check a proposal (0: no check)')
    add_arguments(parser)
    args = parser.parse_args(argv)
    if args.falsify_runs < 0:
        parser.error('--falsify-runs must be >= 0')
    if not (math.isfinite(args.band) and args.band > 0.0):
        parser.error(f'--band must be a finite distance > 0 [m], got {args.band}')
    if args.d_init is not None and not (math.isfinite(args.d_init) and args.d_init > 0.0):
        parser.error(f'--d-init must be a finite distance > 0 [m], got {args.d_init}')
    if args.write is not None and (problem := output_file_problem('--write', args.write,
                                                                  (args.params,))):
        parser.error(problem)

    def body() -> int:
        params = load_params_file(args.params)
        current = bounds_from_params(params, args.d_init)
        with Runner(args.workers, args.scheduler) as runner:
            try:
                prop = propose(params, d_init=args.d_init, band=args.band, runner=runner,
                               falsify_runs=args.falsify_runs)
            except KeyboardInterrupt:
                print('tune: interrupted before a proposal was checked', file=sys.stderr)
                return 130
            if prop is None:
                print('tune: no (v*, gamma) meets the conditions for these bounds and '
                      'distances (or passes the falsifier); raise d0 or d(0), or a faster '
                      'pursuer', file=sys.stderr)
                return 1
        if args.json:
            print(json.dumps({'gamma': prop.gamma, 'delta': prop.delta, 'v_star': prop.v_star,
                              'worst_settle_time': prop.settle_time,
                              'per_maneuver': prop.per_maneuver, 'current': prop.current,
                              'current_worst_settle_time': prop.current_settle_time,
                              'falsified_worst': prop.falsified_worst,
                              'falsified_target': prop.falsified_target}, indent=2))
        else:
            print(f'proposal: gamma = {prop.gamma:.4g} 1/s, delta = {prop.delta:.4g} m '
                  f'(v* = {prop.v_star:.4g} m/s)'
                  + (': the current gains, none found faster' if prop.current else ''))
            print(f'  simulated worst settling time (+-{args.band} m): {prop.settle_time:.2f} s '
                  + ', '.join(f'{k} {v:.1f} s' for k, v in prop.per_maneuver.items()))
            cur = ('not admissible (the conditions fail)' if math.isnan(prop.current_settle_time)
                   else f'{prop.current_settle_time:.2f} s worst')
            print(f'  current gamma = {current.gamma:.4g}, delta = {current.delta:.4g}: {cur}')
            if prop.falsified_target:
                print(f'  falsifier: worst final |d - d0| {prop.falsified_worst:.4f} m '
                      f'({prop.falsified_target}), within the {args.band:g} m band')
            print(format_report(prop.report))
        if args.write:
            tree = load_yaml_file(args.params)      # the size-limited reader, as for every input
            key = next((k for k in tree if str(k).rsplit('/', 1)[-1] == 'pursuer'), '/**/pursuer')
            section = tree.setdefault(key, {}).setdefault('ros__parameters', {})
            section['gamma'], section['delta'] = float(prop.gamma), float(prop.delta)
            write_atomic(args.write, dump_yaml(tree, sort_keys=False))
            print(f'written: {args.write}')
        return 0
    return run_cli('tune', body)


if __name__ == '__main__':
    sys.exit(main())
