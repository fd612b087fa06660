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
The paper's sufficient conditions, as numbers: value, bound, margin, holds.

Implements, exactly as restated in ``shared/reference/guidance_law.md``:
omega (4), R2, d* (Lemma 4.2), Assumption 2.1, (5), (6), (7) of Theorem 3.1,
Corollary 3.1 with (11) for a steady target, and the predicted circulation
rates (Proposition 3.1, Corollary 3.1). The free number lambda >= 1 (> 1 when
umax_1 = 0) enters (5), (6) and (7): (7) holds above a lower bound on lambda,
(5) and (6) below upper bounds, so the conditions hold for some lambda exactly
when that interval is not empty. All quantities in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from ..validate import nonnegative, positive

__all__ = ['Bounds', 'Condition', 'Report', 'check', 'condition7_lhs', 'condition7_lhs_of',
           'd_init_bound', 'lambda_interval', 'omega']


@dataclass(frozen=True)
class Bounds:
    """
    Everything the conditions depend on.

    :param vmax2: pursuer speed [m/s]; :param umax2: pursuer turn rate [rad/s];
    :param vmax1, umax1, amax1: target bounds [m/s, rad/s, m/s^2];
    :param gamma: [1/s]; :param delta: [m]; :param d0: desired range [m];
    :param d_init: initial distance d(0) [m], or None if unknown.
    """

    vmax2: float
    umax2: float
    vmax1: float
    umax1: float
    amax1: float
    gamma: float
    delta: float
    d0: float
    d_init: float | None = None

    def __post_init__(self) -> None:
        """Refuse values without physical meaning."""
        for name in ('vmax2', 'umax2', 'gamma', 'delta', 'd0'):
            positive(name, getattr(self, name))
        for name in ('vmax1', 'umax1', 'amax1'):
            nonnegative(name, getattr(self, name))
        if self.d_init is not None:
            positive('d_init', self.d_init)

    @property
    def v_star(self) -> float:
        """v_star = gamma * delta [m/s]."""
        return self.gamma * self.delta

    @property
    def r2(self) -> float:
        """Minimal turning radius R2 = vmax2 / umax2 [m]."""
        return self.vmax2 / self.umax2

    @property
    def steady(self) -> bool:
        """Tell if the target stands still, vmax1 = umax1 = amax1 = 0: Corollary 3.1."""
        return self.vmax1 == 0 and self.umax1 == 0 and self.amax1 == 0


def omega(v_star: float, vmax1: float, vmax2: float) -> float:
    """
    Return omega of (4); NaN unless v_star + vmax1 < vmax2.

    >>> omega(0.3, 0.0, 0.5)
    0.0
    """
    if not v_star + vmax1 < vmax2:
        return math.nan
    s = math.sqrt((vmax2 ** 2 - (vmax1 + v_star) ** 2) * (vmax2 ** 2 - (vmax1 - v_star) ** 2))
    num = (vmax2 ** 2 - v_star ** 2 - vmax1 ** 2) - s
    den = (vmax2 ** 2 + v_star ** 2 - vmax1 ** 2) - s
    return math.sqrt(max(num, 0.0) / den) if den > 0 else math.nan


def condition7_lhs(b: Bounds, lam: float) -> float:
    """Left side of (7) at lambda [m^2/s^2]."""
    return float(condition7_lhs_of(b.gamma, b.v_star, lam, vmax1=b.vmax1, vmax2=b.vmax2,
                                   umax1=b.umax1, umax2=b.umax2, amax1=b.amax1))


def condition7_lhs_of(gamma: Any, v_star: Any, lam: float, *, vmax1: float, vmax2: float,
                      umax1: float, umax2: float, amax1: float) -> Any:
    """
    Left side of (7) for gains ``gamma`` [1/s] and ``v_star`` [m/s], floats or arrays.

    ((amax1 + gamma (vmax1 + vmax2)) / (umax2 - (umax2 - umax1) / lambda))^2 + v*^2,
    and +inf where the denominator is not positive. (7) holds where it is below
    (vmax2 - vmax1)^2.
    """
    denom = umax2 - (umax2 - umax1) / lam
    if denom <= 0:
        return np.full(np.shape(gamma), math.inf) if np.ndim(gamma) else math.inf
    return ((amax1 + np.asarray(gamma) * (vmax1 + vmax2)) / denom) ** 2 \
        + np.asarray(v_star) ** 2


def _lambda7(b: Bounds) -> float:
    """Smallest lambda above which (7) holds (inf if none; 1 if all lambda >= 1 do)."""
    rhs = (b.vmax2 - b.vmax1) ** 2 - b.v_star ** 2
    if rhs <= 0:
        return math.inf
    a_over_b = (b.amax1 + b.gamma * (b.vmax1 + b.vmax2)) / math.sqrt(rhs)
    room = b.umax2 - a_over_b
    if room <= 0:
        return math.inf
    if b.umax2 == b.umax1:
        return 1.0
    return max(1.0, (b.umax2 - b.umax1) / room)


def _k(b: Bounds, w: float) -> float:
    """umax2 (omega + 1)^2 / (umax2 - umax1): the lambda coefficient in (5), (6), d*."""
    return b.umax2 * (w + 1.0) ** 2 / (b.umax2 - b.umax1)


def _c6(b: Bounds) -> float:
    return 3.0 * (1.0 + math.pi * b.vmax1 / (b.vmax2 - b.vmax1))


def d_init_bound(b: Bounds, lam: float) -> float:
    """
    Right side of (6) at lambda: the initial distance d(0) must exceed it [m].

    R2 [3 (1 + pi vmax1 / (vmax2 - vmax1)) + umax2 (omega + 1)^2 lambda / (umax2 - umax1)];
    needs umax2 > umax1.
    """
    w = omega(b.v_star, b.vmax1, b.vmax2)
    return b.r2 * (_c6(b) + _k(b, 0.0 if math.isnan(w) else w) * lam)


def lambda_interval(b: Bounds) -> tuple[float, float]:
    """
    Return the open interval (lo, hi) of lambda where (5), (6) and (7) all hold.

    Empty when lo >= hi. Assumption 2.1 is not part of it (it has no lambda).
    """
    lo = _lambda7(b)
    w = omega(b.v_star, b.vmax1, b.vmax2)
    if not (b.umax2 > b.umax1 and b.vmax2 > b.vmax1) or math.isnan(w):
        return lo, -math.inf
    k = _k(b, w)
    hi = b.d0 / (b.r2 * k)
    if b.d_init is not None:
        hi = min(hi, (b.d_init / b.r2 - _c6(b)) / k)
    return max(lo, 1.0), hi


@dataclass(frozen=True)
class Condition:
    """One inequality ``value <relation> bound``; ``margin`` > 0 when it holds."""

    name: str
    meaning: str
    value: float
    relation: str
    bound: float

    @property
    def margin(self) -> float:
        """Return how far the inequality holds (negative: by how much it fails)."""
        return self.value - self.bound if self.relation == '>' else self.bound - self.value

    @property
    def holds(self) -> bool:
        """Tell if the strict inequality holds."""
        return self.margin > 0 and math.isfinite(self.margin)


@dataclass(frozen=True)
class Report:
    """The result of :func:`check`."""

    bounds: Bounds
    theorem: str
    lam: float
    lambda_range: tuple[float, float]
    omega: float
    d_star: float
    conditions: list[Condition] = field(default_factory=list)
    psi_dot_bound: float = math.nan
    summary: str = ''

    @property
    def holds(self) -> bool:
        """Tell whether every condition is met, at the lambda reported."""
        return all(c.holds for c in self.conditions)


def check(b: Bounds) -> Report:
    """
    Evaluate every condition and explain the outcome in words.

    lambda is chosen inside the feasible interval when there is one (its
    geometric middle), else at the smallest value that meets (7), so that the
    distance conditions (5), (6) show the distances they would need; when no
    lambda meets (7), at the largest one that (5) and (6) allow.
    """
    lo, hi = lambda_interval(b)
    if lo < hi:
        lam = math.sqrt(lo * hi) if math.isfinite(hi) else 2.0 * lo
    elif math.isfinite(lo):
        lam = lo * (1.0 + 1e-9) if lo > 1.0 or b.umax1 == 0 else lo
    elif math.isfinite(hi) and hi > 1.0:
        lam = hi * (1.0 - 1e-9)   # (7)/(11) fail for every lambda: show them at the largest
    else:                         # lambda the distance conditions allow
        lam = 2.0
    if b.umax1 == 0 and lam <= 1.0:
        lam = 1.0 + 1e-9
    w = omega(b.v_star, b.vmax1, b.vmax2)
    w_eff = 0.0 if math.isnan(w) else w
    conds = [
        Condition('A2.1a', 'pursuer turns faster: umax2 > umax1', b.umax2, '>', b.umax1),
        Condition('A2.1b', 'pursuer faster: vmax2 > vmax1 + amax1/umax2', b.vmax2, '>',
                  b.vmax1 + b.amax1 / b.umax2),
    ]
    if b.umax2 > b.umax1:
        k = _k(b, w_eff)
        d_star = b.r2 * k * lam
        need_d0 = b.r2 * k * lam
        conds.append(Condition(
            '(5)', f'd0 > R2 umax2 (w+1)^2 lambda/(umax2-umax1), lambda={lam:.3g}',
            b.d0, '>', need_d0))
        if b.d_init is not None:
            conds.append(Condition('(6)', f'd(0) > R2 [3(1 + pi vmax1/(vmax2-vmax1)) + ...], '
                                   f'lambda={lam:.3g}', b.d_init, '>', d_init_bound(b, lam)))
    else:
        d_star = math.nan
    if b.steady:
        rhs = b.vmax2 ** 2
        lhs = (b.r2 / (1 - 1 / lam)) ** 2 * b.gamma ** 2 + b.v_star ** 2
        conds.append(Condition('(11)', f'R2^2/(1-1/lambda)^2 gamma^2 + v*^2 < vmax2^2, '
                               f'lambda={lam:.3g}', lhs, '<', rhs))
        theorem = 'Corollary 3.1 (steady target)'
        psi = b.vmax2 / b.d0
    else:
        conds.append(Condition('(7)', '((amax1+gamma(vmax1+vmax2))/(umax2-(umax2-umax1)/lambda))'
                               f'^2 + v*^2 < (vmax2-vmax1)^2, lambda={lam:.3g}',
                               condition7_lhs(b, lam), '<', (b.vmax2 - b.vmax1) ** 2))
        theorem = 'Theorem 3.1'
        psi = (b.vmax2 - b.vmax1) / b.d0
    report = Report(b, theorem, lam, (lo, hi), w, d_star, conds, psi)
    return Report(b, theorem, lam, (lo, hi), w, d_star, conds, psi, _summary(report))


def _summary(r: Report) -> str:
    b = r.bounds
    lo, hi = r.lambda_range
    failed = [c for c in r.conditions if not c.holds]
    a21 = [c for c in failed if c.name.startswith('A2.1')]
    if a21:
        return (f'{r.theorem} does not apply: Assumption 2.1 fails ('
                + '; '.join(f'{c.meaning}: margin {c.margin:.3g}' for c in a21) + ').')
    if not failed:
        circ = ('|psi_dot| -> vmax2/d0' if b.steady else '|psi_dot| eventually >= '
                '(vmax2-vmax1)/d0')
        return (f'{r.theorem} holds for every lambda in ({lo:.3g}, {hi:.3g}) (shown at '
                f'lambda = {r.lam:.3g}): d -> d0 = {b.d0:g} m whatever the target does within '
                f'its bounds; {circ} = {r.psi_dot_bound:.3g} rad/s.')
    if not math.isfinite(lo):
        what = '(11)' if b.steady else '(7)'
        return (f'{r.theorem} cannot hold: {what} fails for every lambda '
                f'(v* = {b.v_star:.3g} m/s, gamma = {b.gamma:.3g} 1/s are too large for these '
                'speeds). The conditions are '
                'sufficient, not necessary: the loop may still converge.')
    need = [c for c in failed if c.name in ('(5)', '(6)')]
    parts = [f'{c.name} needs {"d0" if c.name == "(5)" else "d(0)"} > {c.bound:.3g} m '
             f'(have {c.value:.3g} m)' for c in need]
    what = '(11)' if b.steady else '(7)'
    return (f'{r.theorem} does not hold for any lambda: {what} needs lambda > {lo:.3g}, and '
            f'then ' + ' and '.join(parts) + '. The conditions are sufficient, not necessary: '
            'the loop may still converge, but nothing is guaranteed.')
