"""
``check``: which of the paper's conditions a params file meets, and by how much.

Reads the pursuer section (d0, speed, max_turn_rate, gamma, delta and the
target bounds ``target.*``) of a ROS 2 params file; the initial distance comes
from ``--d-init`` or from the plant's and target_sim's initial positions.

Two verdicts. The paper's: Theorem 3.1's conditions, for continuous time and
exact d'. The sampled loop's (:mod:`rangeguide_ros.core.sampled`): the steady
band of |d - d0| predicted for the file's sensor rate, noise, latency,
estimator and plant — the larger of the derived sampling band T A / (2 gamma)
and a quick simulation of the falsifier's adversaries at the declared bounds —
against ``--band`` (default 0.1 m). Exit code 0: both hold; 1: one does not;
2: unusable input. ``--paper-only`` gives the paper's verdict alone.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Any, Mapping, Sequence

from ..cli import Parser, run_cli
from ..core.sampled import predicted_band, SampledVerdict
from ..core.theory import Bounds, check, Report
from ..scenario import load_params_file, pursuer_config_of, scenario_from_params

__all__ = ['bounds_from_params', 'format_report', 'format_sampled', 'main', 'report_dict',
           'sampled_dict']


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


def sampled_dict(v: SampledVerdict) -> dict[str, Any]:
    """Return the sampled-loop verdict as plain data."""
    return {'holds': v.holds, 'band': v.band, 'tolerance': v.tolerance, 'period': v.period,
            'sampling_band': v.sampling, 'simulated_band': v.simulated,
            'worst_target': v.worst_target, 'per_target': v.per_target}


def format_sampled(v: SampledVerdict) -> str:
    """Return the sampled-loop verdict as lines."""
    return '\n'.join([
        f'Sampled loop (sensor period {v.period * 1e3:g} ms): predicted steady band of '
        f'|d - d0| {v.band:.4f} m {"<=" if v.holds else ">"} tolerance {v.tolerance:g} m: '
        + ('holds.' if v.holds else 'does NOT hold.'),
        f'  sampling (derived, T A / (2 gamma)): {v.sampling:.4f} m; simulated worst over '
        f'the adversaries: {v.simulated:.4f} m ({v.worst_target})',
        '  ' + ', '.join(f'{k} {x:.4f}' for k, x in v.per_target.items())])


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
        sampled = None if args.paper_only else predicted_band(
            scenario_from_params(params), bounds, args.band)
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
