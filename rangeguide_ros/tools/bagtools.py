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
Bag tools: ``plot``, ``metrics`` and ``repair`` (no ROS needed).

``plot BAG --out DIR``   figures like the paper's Fig. 1-3, and the metrics table
``metrics BAG``          the metrics as JSON
``repair BAG``           rebuild summary and metadata.yaml of a killed recording
All take ``--d0`` (or ``--params FILE`` to read it) and ``--band``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from ..app.cli import add_out_dir, output_dir_problem, Parser, run_cli
from ..bag.repair import repair_bag
from ..bag.run import read_run
from ..core.errors import UserError
from ..core.metrics import Metrics
from ..params.scenario import load_params_file, settling_band_of

__all__ = ['main_metrics', 'main_plot', 'main_repair', 'metrics_of_bag']


def _parser(prog: str, doc: str) -> Parser:
    parser = Parser(prog=prog, description=doc)
    parser.add_argument('bag', type=Path, help='rosbag2 directory (MCAP)')
    parser.add_argument('--d0', type=float, help='desired range [m] (default: from --params, '
                        'else 2.0)')
    parser.add_argument('--params', type=Path, help='params file the run used')
    parser.add_argument('--band', type=float, help='settling band [m] (default: the --params '
                        "file's tolerance, 0.05 m ideal or 0.10 m noisy sensor; else 0.05)")
    return parser


def _d0(args) -> float:
    params = load_params_file(args.params) if args.params is not None else None
    if args.band is None:
        args.band = 0.05 if params is None else settling_band_of(params)
    if args.d0 is not None:
        d0 = args.d0
    elif params is not None:
        d0 = params['pursuer']['d0']
    else:
        d0 = 2.0
    if not (math.isfinite(d0) and d0 > 0 and math.isfinite(args.band) and args.band > 0):
        raise UserError('--d0 and --band must be finite and > 0')
    return d0


def metrics_of_bag(bag: Path, d0: float, band: float) -> Metrics:
    """Return the closed-loop metrics of a recorded run."""
    return read_run(bag).metrics(d0, band)


def main_metrics(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``metrics``."""
    args = _parser('metrics', 'Closed-loop metrics of a recorded run, as JSON.').parse_args(argv)

    def body() -> int:
        m = metrics_of_bag(args.bag, _d0(args), args.band)
        print(json.dumps(m.as_json_dict(), indent=2))
        return 0
    return run_cli('metrics', body)


def main_plot(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``plot``."""
    parser = _parser('plot', "Figures like the paper's Fig. 1-3 from a recorded run.")
    add_out_dir(parser, 'BAG.png', default=Path('.'))
    args = parser.parse_args(argv)
    if problem := output_dir_problem('--out-dir', args.out):
        parser.error(problem)     # before the bag is read, not after

    def body() -> int:
        d0 = _d0(args)
        run = read_run(args.bag)
        m = run.metrics(d0, args.band)
        # a bag recorded without the pursuer's topics still plots (no u / estimate panels)
        has_cmd = run.cmd_t.size > 0 and run.cmd_t.size == run.est_t.size
        truth = (np.interp(run.t, run.truth_t, run.truth_d_dot)
                 if run.truth_t.size > 1 else None)
        settle = 'never' if math.isinf(m.settle_time) else f'{m.settle_time:.2f} s'
        path = args.out / f'{args.bag.name}.png'
        print(f'{args.bag.name}: settle(+-{m.band} m) {settle}, steady RMS {m.steady_rms:.4f} m, '
              f'max {m.steady_max:.4f} m, mean |psi_dot| {m.mean_abs_psi_dot:.4f} rad/s, '
              f'{m.switches_per_second:.1f} switches/s -> {path}', flush=True)
        from ..app.figures import plot_run, verdict_text   # matplotlib for a figure only
        plot_run(path, title=f'{args.bag.name} (recorded)', verdict=verdict_text(m),
                 t=run.t, pursuer_xy=run.pursuer_xy, target_xy=run.target_xy, d=run.d,
                 d0=d0, band=args.band, u=run.cmd_u if run.cmd_t.size else None,
                 d_dot=truth, d_dot_hat=run.d_dot_hat if has_cmd else None,
                 t_estimate=run.cmd_t if run.cmd_t.size else None)
        return 0
    return run_cli('plot', body)


def main_repair(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``repair``."""
    parser = Parser(prog='repair', description='Rebuild the MCAP summary and metadata.yaml '
                    'of a bag whose recorder was killed.')
    parser.add_argument('bag', type=Path, help='rosbag2 directory (MCAP)')
    args = parser.parse_args(argv)

    def body() -> int:
        report = repair_bag(args.bag)
        per_topic = ', '.join(f'{t} {n}' for t, n in sorted(report.messages.items()))
        if not report.repaired:
            print(f'repair: nothing to repair: {args.bag} is intact ({report.total} messages: '
                  f'{per_topic})')
            return 0
        skipped = sum(n for _, n in report.skipped)
        print(f'repair: kept {report.total} messages ({per_topic}); skipped {skipped} damaged '
              f'of {report.bytes_total} bytes ({report.stopped_by}); original kept as '
              f'{report.damaged.name}')
        return 0
    return run_cli('repair', body)


if __name__ == '__main__':
    sys.exit(main_metrics())
