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
The seed spread behind two test bands, so a band is a stated margin, not one figure.

    python bench/seed_spread.py [--workers N] [--seeds N]

- the fault rows of rangeguide_ros.evaluation.faults (test_robustness,
  docs/reliability.md), each alone and all at once:
  paper_maneuver.yaml with the fault; the largest |d - d0| after 90 s per sensor seed.
- the d' error of the default estimator against the PCRB on the four Table I
  cases of rangeguide_ros.evaluation.matrix.NEAR_THE_BOUND, per case seed; kalman_cv's
  ratio beside it.

Prints mean, standard deviation and worst over the seeds, and mean + 4 sd (the
robustness band) or mean + 3 sd (the bound ratio) of the widest case.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from rangeguide_ros.app.parallel import Runner
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.evaluation.faults import FAULT_ROWS, SETTLED_AFTER, with_fault
from rangeguide_ros.evaluation.matrix import CASES, NEAR_THE_BOUND, run_case
from rangeguide_ros.params.scenario import scenario_from_file


def fault_row(job: tuple[str, int]) -> float:
    """Return the largest |d - d0| [m] after 90 s of a fault row with a sensor seed."""
    name, seed = job
    sc = with_fault(scenario_from_file('config/paper_maneuver.yaml'), FAULT_ROWS[name], seed)
    r = simulate(sc)
    return float(np.abs(r.d[r.t >= SETTLED_AFTER] - 2.0).max())


def bound_ratios(job: tuple[str, int]) -> tuple[float, float]:
    """Return (default, kalman_cv) d' RMS error / PCRB of a matrix case with a seed."""
    name, seed = job
    case = next(c for c in CASES if c.name == name)
    r = run_case(dataclasses.replace(case, seed=seed))
    return r.rates['default'].ratio, r.rates['kalman_cv'].ratio


def _task(job: tuple) -> object:
    return fault_row(job[1]) if job[0] == 'faults' else bound_ratios(job[1])


def _spread(values: np.ndarray) -> str:
    return (f'mean {values.mean():.3f} sd {values.std(ddof=1):.3f} worst {values.max():.3f}')


def main() -> None:
    """Run the seeds and print the spreads."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--seeds', type=int, default=30, help='fault seeds (ratio: a third)')
    args = parser.parse_args()
    ratio_seeds = max(args.seeds // 3, 2)
    jobs = [('faults', (n, s)) for n in FAULT_ROWS for s in range(args.seeds)]
    jobs += [('ratio', (n, s)) for n in NEAR_THE_BOUND for s in range(ratio_seeds)]
    with Runner(args.workers) as runner:
        out = runner.run(_task, jobs)
    for k, (name, row) in enumerate(FAULT_ROWS.items()):
        v = np.array(out[k * args.seeds:(k + 1) * args.seeds])
        print(f'{name}, {args.seeds} seeds, max |d - d0| after 90 s [m]: {_spread(v)}; '
              f'mean + 4 sd {v.mean() + 4 * v.std(ddof=1):.3f} (test band {row.band:g})')
    ratios = out[len(FAULT_ROWS) * args.seeds:]
    widest = 0.0
    for k, name in enumerate(NEAR_THE_BOUND):
        mine = ratios[k * ratio_seeds:(k + 1) * ratio_seeds]
        default = np.array([d for d, _ in mine])
        widest = max(widest, default.mean() + 3 * default.std(ddof=1))
        print(f'{name}, {ratio_seeds} seeds, default / PCRB: {_spread(default)}; '
              f'kalman_cv / PCRB at least {min(c for _, c in mine):.2f}')
    print(f'widest mean + 3 sd of the default / PCRB: {widest:.3f}')


if __name__ == '__main__':
    main()
