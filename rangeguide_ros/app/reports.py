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

"""How the tools print and serialise the theory's verdicts (``check``, ``tune``)."""

from __future__ import annotations

import math
from typing import Any

from ..core.analysis.sampled import SampledVerdict
from ..core.analysis.theory import Report

__all__ = ['format_report', 'format_sampled', 'report_dict', 'sampled_dict']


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
        f'Sampled loop (sensor period {v.period * 1e3:g} ms): steady band of |d - d0| '
        f'{v.band:.4f} m {"<=" if v.holds else ">"} tolerance {v.tolerance:g} m: '
        + ('holds on the tested adversaries.' if v.holds else 'does NOT hold.'),
        f'  sampling (derived, T A / (2 gamma)): {v.sampling:.4f} m; worst of the '
        f'{len(v.per_target)} tested adversaries (one seed each, not an upper bound): '
        f'{v.simulated:.4f} m ({v.worst_target})',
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
