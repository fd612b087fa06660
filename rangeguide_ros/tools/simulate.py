"""
``simulate``: run params files through the offline core simulator.

Prints a metrics table (or JSON) and, with ``--figures DIR``, writes one PNG per
file like the paper's Fig. 1-3. Exit code 0 on success, 2 for unusable input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from .figures import plot_run
from ..cli import Parser, run_cli
from ..core.estimation import ESTIMATORS
from ..core.kinematics import range_and_rate, UnicycleState
from ..core.metrics import Metrics
from ..core.simulator import SimResult, simulate
from ..scenario import scenario_from_file

__all__ = ['main', 'metrics_of', 'run_file', 'true_range_rate']


def metrics_of(result: SimResult, band: float) -> Metrics:
    """Return the metrics of a run, steady state over its last 50 s (or last third)."""
    return result.metrics(band)


def true_range_rate(result: SimResult) -> np.ndarray:
    """Return the true d' [m/s] of a run, from both robots' states (x, y, theta, v)."""
    return range_and_rate(UnicycleState(*result.pursuer.T), UnicycleState(*result.target.T))[1]


def run_file(path: Path, band: float, figures: Path | None,
             estimator: str | None = None) -> tuple[SimResult, Metrics]:
    """Simulate one params file (optionally with another estimator); write its figure."""
    scenario = scenario_from_file(path, None if estimator is None
                                  else {'pursuer': {'estimator': estimator}})
    result = simulate(scenario)
    metrics = metrics_of(result, band)
    if figures is not None:
        plot_run(figures / f'{path.stem}.png', title=f'{path.stem} (offline simulation)',
                 t=result.t, pursuer_xy=result.pursuer[:, :2], target_xy=result.target[:, :2],
                 d=result.d, d0=result.scenario.law.d0, band=band, u=result.u,
                 d_dot=true_range_rate(result), d_dot_hat=result.d_dot_hat)
    return result, metrics


def _table(rows: list[tuple[str, Metrics]]) -> str:
    head = (f'{"scenario":<22}{"settle[s]":>10}{"rms[m]":>9}{"max[m]":>9}'
            f'{"|psi_dot|":>10}{"switch/s":>9}')
    lines = [head, '-' * len(head)]
    for name, m in rows:
        settle = 'never' if math.isinf(m.settle_time) else f'{m.settle_time:.2f}'
        lines.append(f'{name:<22}{settle:>10}{m.steady_rms:>9.4f}{m.steady_max:>9.4f}'
                     f'{m.mean_abs_psi_dot:>10.4f}{m.switches_per_second:>9.1f}')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``simulate`` executable."""
    parser = Parser(prog='simulate', description=__doc__.splitlines()[0])
    parser.add_argument('params', nargs='+', type=Path, help='ROS 2 params file(s)')
    parser.add_argument('--band', type=float, default=0.05,
                        help='settling band on |d - d0| [m] (default 0.05)')
    parser.add_argument('--figures', type=Path, help='write <params stem>.png here')
    parser.add_argument('--json', action='store_true', help='print metrics as JSON')
    parser.add_argument('--estimator', choices=tuple(ESTIMATORS),
                        help='override the pursuer estimator')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.band) and args.band > 0):
        parser.error(f'--band must be > 0, got {args.band}')

    def body() -> int:
        rows = [(path.stem, run_file(path, args.band, args.figures, args.estimator)[1])
                for path in args.params]
        if args.json:
            print(json.dumps({name: m.as_json_dict() for name, m in rows}, indent=2))
        else:
            print(_table(rows))
            if args.figures is not None:
                print(f'figures written to {args.figures}/')
        return 0
    return run_cli('simulate', body)


if __name__ == '__main__':
    sys.exit(main())
