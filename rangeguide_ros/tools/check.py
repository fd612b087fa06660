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
``check``: which of the paper's conditions a params file meets, and by how much.

Reads the pursuer section (d0, speed, max_turn_rate, gamma, delta and the
target bounds ``target.*``) of a ROS 2 params file; the initial distance comes
from ``--d-init`` or from the plant's and target_sim's initial positions.

Two verdicts. The paper's: Theorem 3.1's conditions, for continuous time and
exact d'. The sampled loop's (:mod:`rangeguide_ros.core.analysis.sampled`): the steady
band of |d - d0| for the file's sensor rate, noise, latency, estimator and
plant — the larger of the derived sampling band T A / (2 gamma) and the worst
of the *tested* adversaries (the falsifier's fixed set at the declared bounds,
one noise seed each: an estimate, not an upper bound; ``falsify`` searches and
``montecarlo PARAMS`` gives failure rates) — against ``--band`` (default 0.1 m).
Exit code 0: both hold; 1: one does not; 2: unusable input. ``--paper-only``
gives the paper's verdict alone.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Sequence

from ..app.cli import Parser, run_cli
from ..app.progress import Progress
from ..app.reports import format_report, format_sampled, report_dict, sampled_dict
from ..core.analysis.sampled import CHECK_TARGETS, predicted_band, seeds_of
from ..core.analysis.theory import check
from ..params.scenario import bounds_from_params, load_params_file, scenario_from_params

__all__ = ['bounds_from_params', 'format_report', 'format_sampled', 'main', 'report_dict',
           'sampled_dict']


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``check``."""
    parser = Parser(prog='check', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', type=Path, help='ROS 2 params file')
    parser.add_argument('--d-init', type=float, help='initial distance d(0) [m]')
    parser.add_argument('--band', type=float, default=0.1,
                        help='tolerance on the steady |d - d0| of the sampled loop [m] (0.1)')
    parser.add_argument('--paper-only', action='store_true',
                        help="the paper's verdict alone (no sampled-loop simulation)")
    parser.add_argument('--json', action='store_true', help='print JSON')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.band) and args.band > 0):
        parser.error(f'--band must be > 0, got {args.band}')

    def body() -> int:
        params = load_params_file(args.params)
        bounds = bounds_from_params(params, args.d_init)
        report = check(bounds)
        sampled = None
        if not args.paper_only:
            base = scenario_from_params(params)
            progress = Progress(len(CHECK_TARGETS) * seeds_of(base),
                                "check: the sampled loop's runs")
            sampled = predicted_band(base, bounds, args.band, on_run=progress.step)
        if args.json:
            data = report_dict(report)
            if sampled is not None:
                data['sampled'] = sampled_dict(sampled)
            print(json.dumps(data, indent=2))
        else:
            print(format_report(report))
            if sampled is not None:
                print('\n' + format_sampled(sampled))
        return 0 if report.holds and (sampled is None or sampled.holds) else 1
    return run_cli('check', body)


if __name__ == '__main__':
    sys.exit(main())
