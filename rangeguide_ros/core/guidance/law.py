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
The range-only sliding-mode guidance law of Matveev, Teimoori and Savkin.

Equations (2)-(3) of the CDC 2009 paper::

    v_2(t) = vmax_2
    u_2(t) = umax_2 * sgn(d'(t) + chi(d(t) - d0))

    chi(r) = gamma * r            if |r| <= delta
           = +-v_star             otherwise,   v_star = gamma * delta

``sigma = d' + chi(d - d0)`` is the sliding variable. An optional boundary
layer replaces ``sgn(sigma)`` by ``sat(sigma / phi)``; it is off by default.
All quantities are SI: metres, metres per second, radians per second.

:func:`chi`, :func:`sliding_variable` and :func:`turn_rate_command` take floats
(the pursuer's hot path) or numpy arrays (the batch simulator, many loops at
once) and give the same numbers either way: there is one law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast, overload, TypeVar

import numpy as np

from ..validate import nonnegative, positive

__all__ = ['GuidanceLaw', 'chi', 'sliding_variable', 'turn_rate_command']

X = TypeVar('X', float, np.ndarray)


Gain = float | np.ndarray


@overload
def chi(r: float, gamma: float, delta: float) -> float:
    ...


@overload
def chi(r: np.ndarray, gamma: Gain, delta: Gain) -> np.ndarray:
    ...


def chi(r: float | np.ndarray, gamma: Gain, delta: Gain) -> float | np.ndarray:
    """
    Evaluate the saturated linear function of equation (3) at r.

    :param r: range error d - d0 [m] (float or array).
    :param gamma: slope inside the band [1/s], > 0.
    :param delta: half-width of the linear band [m], > 0.
    :return: chi(r) = gamma * sat_delta(r) [m/s], bounded by v_star = gamma * delta.
    """
    if isinstance(r, np.ndarray) or isinstance(gamma, np.ndarray) \
            or isinstance(delta, np.ndarray):
        return gamma * np.clip(r, -delta, delta)
    return gamma * min(max(r, -delta), delta)


@overload
def sliding_variable(d: float, d_dot: float, d0: float, gamma: float,
                     delta: float) -> float:
    ...


@overload
def sliding_variable(d: np.ndarray, d_dot: np.ndarray, d0: Gain, gamma: Gain,
                     delta: Gain) -> np.ndarray:
    ...


def sliding_variable(d: float | np.ndarray, d_dot: float | np.ndarray, d0: Gain,
                     gamma: Gain, delta: Gain) -> float | np.ndarray:
    """Return sigma = d' + chi(d - d0) [m/s] (floats or arrays)."""
    return d_dot + chi(cast(Any, d - d0), gamma, delta)


def turn_rate_command(sigma: X, max_turn_rate: float, boundary_layer: float = 0.0) -> X:
    """
    Return u = umax * sgn(sigma), or umax * sat(sigma / phi) with a boundary layer.

    :param sigma: sliding variable [m/s] (float or array).
    :param max_turn_rate: umax_2 [rad/s].
    :param boundary_layer: phi [m/s]; 0 selects the pure sign law. sgn(0) = 0.
    :return: turn-rate command [rad/s] in [-umax, umax].
    """
    if isinstance(sigma, np.ndarray):
        if boundary_layer > 0.0:
            return max_turn_rate * np.clip(sigma / boundary_layer, -1.0, 1.0)
        return max_turn_rate * np.sign(sigma)
    if boundary_layer > 0.0:
        return max_turn_rate * max(-1.0, min(1.0, sigma / boundary_layer))
    if sigma > 0.0:
        return max_turn_rate
    if sigma < 0.0:
        return -max_turn_rate
    return 0.0


@dataclass(frozen=True)
class GuidanceLaw:
    """
    Parameters of law (2)-(3) and its evaluation.

    :param d0: desired range [m].
    :param speed: constant pursuer speed vmax_2 [m/s].
    :param max_turn_rate: umax_2 [rad/s].
    :param gamma: slope of chi inside the band [1/s].
    :param delta: half-width of the band [m].
    :param boundary_layer: phi [m/s]; 0 (default) keeps the pure sign law.
    :param layer_integral: k_i [1/s] of the conditional integrator inside the boundary
        layer (u = umax sat((sigma + k_i I) / phi), I' = sigma while inside): it removes
        the steady offset sat() leaves where circling needs u != 0. 0: none. The
        controller keeps I (:class:`~rangeguide_ros.core.guidance.controller.GuidanceController`).
    """

    d0: float
    speed: float
    max_turn_rate: float
    gamma: float
    delta: float
    boundary_layer: float = 0.0
    layer_integral: float = 0.0

    def __post_init__(self) -> None:
        """Refuse values without physical meaning."""
        for name in ('d0', 'speed', 'max_turn_rate', 'gamma', 'delta'):
            positive(name, getattr(self, name))
        nonnegative('boundary_layer', self.boundary_layer)
        nonnegative('layer_integral', self.layer_integral)

    @property
    def v_star(self) -> float:
        """Approach speed far from d0, v_star = gamma * delta [m/s]."""
        return self.gamma * self.delta

    @property
    def turning_radius(self) -> float:
        """Minimal turning radius R2 = speed / max_turn_rate [m]."""
        return self.speed / self.max_turn_rate

    def sigma(self, d: float, d_dot: float) -> float:
        """Return the sliding variable for range d [m] and range rate d_dot [m/s]."""
        return sliding_variable(d, d_dot, self.d0, self.gamma, self.delta)

    def command(self, d: float, d_dot: float) -> tuple[float, float]:
        """Return (sigma [m/s], turn-rate command u [rad/s])."""
        s = self.sigma(d, d_dot)
        return s, turn_rate_command(s, self.max_turn_rate, self.boundary_layer)
