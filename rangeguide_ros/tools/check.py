"""
``check``: which of the paper's conditions a params file meets, and by how much.

Reads the pursuer section (d0, speed, max_turn_rate, gamma, delta and the
target bounds ``target.*``) of a ROS 2 params file; the initial distance comes
from ``--d-init`` or from the plant's and target_sim's initial positions.
Exit code 0: the theorem's conditions hold for some lambda; 1: they do not;
2: unusable input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Any, Mapping, Sequence

from ..cli import Parser, run_cli
from ..core.theory import Bounds, check, Report
from ..scenario import load_params_file, pursuer_config_of

__all__ = ['bounds_from_params', 'format_report', 'main', 'report_dict']


def bounds_from_params(params: Mapping[str, Mapping[str, Any]],
                       d_init: float | None = None) -> Bounds:
    """Return the theory inputs of resolved node parameters (see :func:`load_params_file`)."""
    if d_init is None and 'plant' in params and 'target_sim' in params:
        pl, tg = params['plant'], params['target_sim']
        d_init = math.hypot(pl['initial_x'] - tg['initial_x'], pl['initial_y'] - tg['initial_y'])
    return pursuer_config_of(params).bounds(d_init)


def report_dict(r: Report) -> dict[str, Any]:
    """Return a report as plain data (JSON: non-finite numbers become null)."""
    def num(x: float) -> float | None:
        return x if math.isfinite(x) else None
    return {
        'theorem': r.theorem, 'holds': r.holds, 'summary': r.summary,
        'lambda': num(r.lam), 'lambda_range': [num(r.lambda_range[0]), num(r.lambda_range[1])],
        'omega': num(r.omega), 'v_star': r.bounds.v_star, 'R2': r.bounds.r2,
        'd_star': num(r.d_star), 'psi_dot_bound': num(r.psi_dot_bound),
        'conditions': [{'name': c.name, 'meaning': c.meaning, 'value': num(c.value),
                        'relation': c.relation, 'bound': num(c.bound), 'margin': num(c.margin),
                        'holds': c.holds} for c in r.conditions],
    }


def format_report(r: Report) -> str:
    """Return the report as a table a control engineer can read."""
    b = r.bounds
    lines = [f'{r.theorem}: vmax2 = {b.vmax2:g} m/s, umax2 = {b.umax2:g} rad/s, target bounds '
             f'vmax1 = {b.vmax1:g} m/s, umax1 = {b.umax1:g} rad/s, amax1 = {b.amax1:g} m/s^2',
             f'  gamma = {b.gamma:g} 1/s, delta = {b.delta:g} m, v* = {b.v_star:.4g} m/s, '
             f'd0 = {b.d0:g} m, d(0) = '
             + ('unknown' if b.d_init is None else f'{b.d_init:.4g} m'),
             f'  R2 = {b.r2:.4g} m, omega = {r.omega:.4g}, d* = {r.d_star:.4g} m '
             f'(Lemma 4.2, at lambda = {r.lam:.4g})', '',
             f'  {"condition":<7} {"value":>11} {"":1} {"bound":>11} {"margin":>11}  '
             'holds  meaning']
    for c in r.conditions:
        lines.append(f'  {c.name:<7} {c.value:>11.4g} {c.relation:1} {c.bound:>11.4g} '
                     f'{c.margin:>11.4g}  {"yes" if c.holds else "NO ":<5}  {c.meaning}')
    lines += ['', r.summary]
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``check``."""
    parser = Parser(prog='check', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', type=Path, help='ROS 2 params file')
    parser.add_argument('--d-init', type=float, help='initial distance d(0) [m]')
    parser.add_argument('--json', action='store_true', help='print JSON')
    args = parser.parse_args(argv)

    def body() -> int:
        report = check(bounds_from_params(load_params_file(args.params), args.d_init))
        print(json.dumps(report_dict(report), indent=2) if args.json else format_report(report))
        return 0 if report.holds else 1
    return run_cli('check', body)


if __name__ == '__main__':
    sys.exit(main())
