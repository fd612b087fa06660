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
``simulate``: run params files through the offline core simulator.

Prints a metrics table (or JSON) and, with ``--figures DIR``, writes one PNG per
file like the paper's Fig. 1-3. With ``--rate-bound`` it also gives the d' error
of the decisions over the last 50 s and the posterior Cramer-Rao bound of the
run's path (:mod:`~rangeguide_ros.core.analysis.pcrb`; noisy sensors only). Exit code 0
on success, 2 for unusable input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from ..app.cli import add_out_dir, output_dir_problem, Parser, run_cli
from ..core.analysis.pcrb import PRIORS, rate_bound_of, RateBound
from ..core.estimation import ESTIMATORS
from ..core.metrics import Metrics
from ..core.world.simulator import SimResult, simulate
from ..params.scenario import scenario_from_file, settling_band

__all__ = ['main', 'metrics_of', 'run_file', 'true_range_rate']


def metrics_of(result: SimResult, band: float) -> Metrics:
    """Return the metrics of a run, steady state over its last 50 s (or last third)."""
    return result.metrics(band)


def true_range_rate(result: SimResult) -> np.ndarray:
    """Return the true d' [m/s] of a run, from both robots' states (x, y, theta, v)."""
    return result.true_rate()


def run_file(path: Path, band: float | None, figures: Path | None,
             estimator: str | None = None) -> tuple[SimResult, Metrics]:
    """
    Simulate one params file (optionally with another estimator); write its figure.

    :param band: the settling band [m] (None: the file's tolerance, ``settling_band``).
    """
    scenario = scenario_from_file(path, None if estimator is None
                                  else {'pursuer': {'estimator': estimator}})
    if band is None:
        band = settling_band(scenario.sensor.noise_std)
    result = simulate(scenario)
    metrics = metrics_of(result, band)
    if figures is not None:
        from ..app.figures import plot_run, verdict_text   # matplotlib only for a figure
        plot_run(figures / f'{path.stem}.png', title=f'{path.stem} (offline simulation)',
                 verdict=verdict_text(metrics),
                 t=result.t, pursuer_xy=result.pursuer[:, :2], target_xy=result.target[:, :2],
                 d=result.d, d0=result.scenario.law.d0, band=band, u=result.u,
                 d_dot=true_range_rate(result), d_dot_hat=result.d_dot_hat)
    return result, metrics


def _table(rows: list[tuple[str, Metrics, tuple[RateBound, ...]]]) -> str:
    bounds = any(b for _, _, b in rows)
    head = (f'{"scenario":<22}{"settle[s]":>10}{"rms[m]":>9}{"max[m]":>9}'
            f'{"|psi_dot|":>10}{"switch/s":>9}')
    if bounds:
        head += f'{"rate rms":>10}{"Singer":>9}{"ratio":>7}{"turn":>9}{"ratio":>7}'
    lines = [head, '-' * len(head)]
    for name, m, b in rows:
        settle = 'never' if math.isinf(m.settle_time) else f'{m.settle_time:.2f}'
        line = (f'{name:<22}{settle:>10}{m.steady_rms:>9.4f}{m.steady_max:>9.4f}'
                f'{m.mean_abs_psi_dot:>10.4f}{m.switches_per_second:>9.1f}')
        if b:
            line += f'{b[0].estimate_rms:>10.4f}' + ''.join(
                f'{x.bound_rms:>9.4f}{x.ratio:>7.2f}' for x in b)
        lines.append(line)
    if bounds:
        lines.append("rate rms: d' error of the decisions [m/s]; the PCRB and the ratio to it "
                     'under two target priors (last 50 s): Singer (accelerating as hard at '
                     'random) and turn (speed and turn rate random walks changing as much)')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``simulate`` executable."""
    parser = Parser(prog='simulate', description=__doc__.splitlines()[0])
    parser.add_argument('params', nargs='+', type=Path, help='ROS 2 params file(s)')
    parser.add_argument('--band', type=float,
                        help="settling band on |d - d0| [m] (default: each file's tolerance, "
                        '0.05 m with an ideal sensor, 0.10 m with a noisy one)')
    add_out_dir(parser, 'a figure per params file (PARAMS stem.png)', old='--figures')
    parser.add_argument('--json', action='store_true', help='print metrics as JSON')
    parser.add_argument('--estimator', choices=tuple(ESTIMATORS),
                        help='override the pursuer estimator')
    parser.add_argument('--rate-bound', action='store_true',
                        help="also give the d' error and its posterior Cramer-Rao bound "
                             '(noisy sensors)')
    parser.add_argument('--accel-time', type=float, default=5.0,
                        help="correlation time of the bound's target acceleration, and "
                             "the turn-rate prior's matching horizon [s] (default 5)")
    args = parser.parse_args(argv)
    if args.out is not None and (problem := output_dir_problem('--out-dir', args.out)):
        parser.error(problem)
    if args.band is not None and not (math.isfinite(args.band) and args.band > 0):
        parser.error(f'--band must be > 0, got {args.band}')
    if not (math.isfinite(args.accel_time) and args.accel_time > 0):
        parser.error(f'--accel-time must be > 0, got {args.accel_time}')

    def body() -> int:
        rows = []
        for path in args.params:
            result, metrics = run_file(path, args.band, args.out, args.estimator)
            bound = (tuple(rate_bound_of(result, accel_time=args.accel_time, prior=prior)
                           for prior in PRIORS) if args.rate_bound else ())
            rows.append((path.stem, metrics, bound))
        if args.json:
            print(json.dumps({name: {**m.as_json_dict(), **({} if not b else {
                'rate_rms': b[0].estimate_rms, 'rate_bound': b[0].bound_rms,
                'bound_accel_std': b[0].accel_std, 'bound_accel_time': b[0].accel_time,
                'rate_bound_turn': b[1].bound_rms, 'bound_turn_density': b[1].accel_std})}
                for name, m, b in rows}, indent=2))
        else:
            print(_table(rows))
            if args.out is not None:
                print(f'figures written to {args.out}/')
        return 0
    return run_cli('simulate', body)


if __name__ == '__main__':
    sys.exit(main())
