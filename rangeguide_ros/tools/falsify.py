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
``falsify``: search the declared target bounds for a counterexample to a params file.

Maximises the final |d - d0| (largest over the last 50 s; ``--objective
settle``: the settling time; ``--objective nearest``: how far inside d0 the
range falls, a search for a collision) of the user's own closed loop — estimator, sensor
rate and noise, latency, actuator lag, as ``simulate`` runs it — over target
manoeuvres within the pursuer's declared ``target.*`` bounds (piecewise
commands and the closed-loop adversaries mimic, evasive, cut_inside), start
poses (meeting condition (6) when the theorem applies, and never nearer than
the escape distance of :func:`~rangeguide_ros.core.analysis.rates.escape_distance`, from
which no constant-speed range-only pursuer can promise ``min_separation``) and
sensor noise seeds,
with the cross-entropy method (:mod:`rangeguide_ros.core.analysis.falsify`). The worst
case is written as a params file plus the target's command table
(``--out DIR``): ``simulate`` and the live trio replay it exactly, so a
counterexample becomes a regression case. Whatever the objective, the report
also gives the nearest approach and the largest growth of the range over every
run of the search, with the runs that came closer than the pursuer's
``min_separation`` or ran away (the range beyond its start plus 5 m). Exit 0;
1 when a run came closer than ``min_separation`` or ran away; 2 for unusable
input; 130 after Ctrl-C, 143 after SIGTERM (the worst case so far is still printed
and written).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
import time
from typing import Any, Sequence

from ..app.cases import write_case
from ..app.cli import add_out_dir, output_dir_problem, Parser, run_cli
from ..app.parallel import add_arguments, Interrupted, Runner
from ..app.progress import Progress
from ..core.analysis.falsify import (batch_outcomes, Candidate, cross_entropy, OBJECTIVES,
                                     Outcome, outcome_of, scenario_of, search_space,
                                     SearchResult, SearchSpace)
from ..core.analysis.rates import escapable, RUNAWAY_MARGIN
from ..core.errors import UserError
from ..core.world.simulator import simulate
from ..params.pursuer_config import min_separation_of
from ..params.scenario import (bounds_from_params, load_params_file, scenario_from_file,
                               scenario_from_params)

__all__ = ['describe', 'main', 'run_search']


def run_search(space: SearchSpace, runner: Runner, *, population: int = 16,
               generations: int = 8, seed: int = 0, budget: float | None = None,
               label: str = 'falsify') -> tuple[SearchResult, bool]:
    """
    Search the space; return every evaluated candidate, and whether Ctrl-C ended it.

    Stops after ``generations``, or after the first generation that ends past
    ``budget`` wall seconds. The result depends on ``seed``, not on the runner.
    """
    progress = Progress(population * generations, f'{label} ({runner.where}): runs')
    result = SearchResult()
    start = time.monotonic()

    def evaluate_many(batch: Sequence[Candidate]) -> list[Outcome]:
        try:
            outcomes = runner.run_batched(batch_outcomes, batch, space, progress=progress)
        except Interrupted as stopped:     # keep the runs of this generation that finished
            result.evaluated.extend((c, o) for c, o in zip(batch, stopped.results)
                                    if o is not None)
            raise
        result.evaluated.extend(zip(batch, outcomes))
        result.generations += 1
        return outcomes

    def stop(_: SearchResult) -> bool:
        return budget is not None and time.monotonic() - start >= budget
    try:
        cross_entropy(space, evaluate_many, population=population, generations=generations,
                      seed=seed, stop=stop)
    except KeyboardInterrupt:
        return result, True
    return result, False


def describe(space: SearchSpace, c: Candidate, o: Outcome) -> dict[str, Any]:
    """Return the worst case as plain data (what it is, where it starts, its value)."""
    sc = scenario_of(space, c)
    settings = {k: v for k, v in sc.target_settings.items()
                if not isinstance(v, list)}
    return {
        'value': o.value, 'objective': space.objective, 'final_error': o.final_error,
        'settle_time': o.settle_time if math.isfinite(o.settle_time) else None,
        'steady_rms': o.steady_rms, 'family': c.family, 'settings': settings,
        'start': {'pursuer': [sc.pursuer_start.x, sc.pursuer_start.y, sc.pursuer_start.theta],
                  'target': [sc.target_start.x, sc.target_start.y, sc.target_start.theta,
                             sc.target_start.v]},
        'start_distance': math.hypot(sc.target_start.x, sc.target_start.y),
        'starts_meet_6': space.meets_6, 'sensor_seed': c.seed,
    }


def _report(space: SearchSpace, result: SearchResult, params_path: Path,
            out: Path | None, as_json: bool, interrupted: bool,
            min_separation: float) -> bool:
    """Print (and write) the worst case; return whether a run collided or ran away."""
    best = result.best
    if best is None:
        print('falsify: interrupted before any run finished', file=sys.stderr)
        return False
    c, o = best
    info = describe(space, c, o)
    outcomes = [oc for _, oc in result.evaluated]
    nearest = min(oc.nearest for oc in outcomes)
    farthest = max(oc.farthest for oc in outcomes)
    closer = sum(oc.nearest < min_separation for oc in outcomes)
    runaways = sum(oc.farthest > RUNAWAY_MARGIN for oc in outcomes)
    info.update({'runs': len(result.evaluated), 'generations': result.generations,
                 'interrupted': interrupted, 'min_separation': min_separation,
                 'nearest_of_all': nearest, 'farthest_growth_of_all': farthest,
                 'closer_than_min_separation': closer, 'runaways': runaways,
                 'start_distances': list(space.r_range)})
    if as_json:         # the result is printed whether or not the case can be written
        try:
            _write(params_path, space, c, out, info)
        finally:
            print(json.dumps(info, indent=2))
        return bool(closer or runaways)
    unit = 's' if space.objective == 'settle' else 'm'
    what = {'final': 'largest |d - d0| over the last 50 s', 'settle': 'settling time',
            'nearest': 'd0 minus the nearest approach'}[space.objective]
    print(f'worst found after {info["runs"]} runs ({result.generations} generations'
          f'{", interrupted" if interrupted else ""}): {what} {o.value:.6f} {unit}')
    print(f'  target {c.family} {info["settings"] or ""}, start distance '
          f'{info["start_distance"]:.3f} m ('
          + ('meets (6)' if space.meets_6 else 'the theorem does not apply: (6) not asked')
          + f'), sensor seed {c.seed}; steady RMS {o.steady_rms:.4f} m, settle '
          + ('never' if info['settle_time'] is None else f'{o.settle_time:.2f} s'))
    lo, hi = space.r_range
    print(f'  every run (starts {lo:.2f}-{hi:.2f} m): nearest approach {nearest:.3f} m '
          f'({closer} closer than min_separation {min_separation:g} m), largest growth of '
          f'the range {farthest:.3f} m ({runaways} beyond {RUNAWAY_MARGIN:g} m: runaway)')
    if out is not None:
        sys.stdout.flush()
        _write(params_path, space, c, out, info)
        print(f'  written: {info["written"]} (simulate gives {info["replayed_value"]:.6f} '
              f'{unit})')
    return bool(closer or runaways)


def _write(params_path: Path, space: SearchSpace, c: Candidate, out: Path | None,
           info: dict[str, Any]) -> None:
    """Write the worst case to ``out`` (if given) and note it in ``info`` (or why not)."""
    if out is None:
        return
    try:
        path = write_case(params_path, space, c, out, f'{params_path.stem}_worst',
                          'Worst case falsify found')
    except UserError as err:
        info['write_error'] = str(err)
        raise
    again = outcome_of(space, simulate(scenario_from_file(path))).value
    info.update({'written': str(path), 'replayed_value': again})


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``falsify``."""
    parser = Parser(prog='falsify', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', type=Path, help='ROS 2 params file')
    parser.add_argument('--budget', type=float, help='stop after the generation that passes '
                        'this many wall seconds')
    parser.add_argument('--generations', type=int, default=8, help='at most this many (8)')
    parser.add_argument('--population', type=int, default=16, help='runs per generation (16)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the search (0)')
    parser.add_argument('--objective', choices=OBJECTIVES, default='final',
                        help='final |d - d0| (default), settling time, or nearest approach')
    parser.add_argument('--band', type=float, default=0.05, help='settling band [m] (0.05)')
    add_out_dir(parser, 'the worst case (PARAMS_worst.yaml and its command table .csv)')
    parser.add_argument('--json', action='store_true', help='print JSON')
    add_arguments(parser)
    args = parser.parse_args(argv)
    if args.out is not None and (problem := output_dir_problem('--out-dir', args.out)):
        parser.error(problem)
    if args.population < 2 or args.generations < 1:
        parser.error('--population must be >= 2 and --generations >= 1')
    if args.budget is not None and not (math.isfinite(args.budget) and args.budget > 0):
        parser.error(f'--budget must be > 0, got {args.budget}')
    if not (math.isfinite(args.band) and args.band > 0):
        parser.error(f'--band must be > 0, got {args.band}')

    def body() -> int:
        params = load_params_file(args.params)
        bounds = bounds_from_params(params)
        limit = min_separation_of(params['pursuer'])
        space = escapable(search_space(scenario_from_params(params), bounds,
                                       objective=args.objective, band=args.band), bounds, limit)
        with Runner(args.workers, args.scheduler) as runner:
            result, interrupted = run_search(space, runner, population=args.population,
                                             generations=args.generations, seed=args.seed,
                                             budget=args.budget)
        if interrupted:
            print('falsify: interrupted; the worst case so far:', file=sys.stderr)
        failed = _report(space, result, args.params, args.out, args.json, interrupted,
                         limit)
        return 130 if interrupted else 1 if failed else 0
    return run_cli('falsify', body)


if __name__ == '__main__':
    sys.exit(main())
