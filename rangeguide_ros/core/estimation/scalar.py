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
Scalar range-rate filters on the range alone: finite difference, Kalman, Levant.

None of them uses the pursuer's own motion; each is a few float operations per
sample.
"""

from __future__ import annotations

import math
from typing import ClassVar

from .base import RangeEstimate, RangeRateEstimator, Setting
from ..validate import POSITIVE, positive

__all__ = ['ConstantVelocityKalman', 'FiniteDifference', 'LevantDifferentiator']


class FiniteDifference(RangeRateEstimator):
    """Two-point backward difference: the baseline. d'_hat = 0 after the first sample."""

    name = 'finite_difference'

    def __init__(self) -> None:
        """Create an empty estimator (no settings)."""
        super().__init__()
        self._d = 0.0
        self._d_dot = 0.0

    def estimate(self) -> RangeEstimate:
        """Return the last sample and the last difference quotient."""
        return RangeEstimate(self._d, self._d_dot)

    def _initialise(self, d: float) -> None:
        self._d, self._d_dot = d, 0.0

    def _correct(self, dt: float, d: float) -> None:
        self._d_dot = (d - self._d) / dt
        self._d = d


class ConstantVelocityKalman(RangeRateEstimator):
    """
    Kalman filter on the state (d, d') with a white-acceleration model.

    :param process_noise: spectral density q of the range acceleration [m^2/s^3].
    :param measurement_std: range noise standard deviation [m].
    :param initial_rate_std: prior standard deviation of d' [m/s].
    """

    name = 'kalman_cv'
    settings = (Setting('kalman.process_noise', 'process_noise', 1.0,
                        'range-acceleration spectral density', 'm^2/s^3', POSITIVE, 1e4),)
    given = ('measurement_std',)

    def __init__(self, *, process_noise: float = 1.0, measurement_std: float = 0.01,
                 initial_rate_std: float = 1.0) -> None:
        """Create the filter; see the class docstring for the settings."""
        super().__init__()
        self.q = positive('process_noise', process_noise)
        self.r = positive('measurement_std', measurement_std) ** 2
        self.p_rate0 = positive('initial_rate_std', initial_rate_std) ** 2
        self._x = (0.0, 0.0)
        self._p = (0.0, 0.0, 0.0)  # P11, P12, P22

    def set_noise_std(self, std: float) -> None:
        """Assume range noise of standard deviation ``std`` [m] from the next sample on."""
        self.r = positive('measurement_std', std) ** 2

    def estimate(self) -> RangeEstimate:
        """Return the filtered state."""
        return RangeEstimate(*self._x)

    @property
    def covariance(self) -> tuple[float, float, float]:
        """Return (P_dd [m^2], P_d_ddot [m^2/s], P_ddot_ddot [m^2/s^2])."""
        return self._p

    def _initialise(self, d: float) -> None:
        self._x = (d, 0.0)
        self._p = (self.r, 0.0, self.p_rate0)

    def _correct(self, dt: float, d: float) -> None:
        x0, x1 = self._x
        p11, p12, p22 = self._p
        q = self.q
        # Predict: F = [[1, dt], [0, 1]], Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]].
        x0 += dt * x1
        p11 = p11 + 2.0 * dt * p12 + dt * dt * p22 + q * dt ** 3 / 3.0
        p12 = p12 + dt * p22 + q * dt * dt / 2.0
        p22 = p22 + q * dt
        # Update with H = [1, 0].
        s = p11 + self.r
        k0, k1 = p11 / s, p12 / s
        innovation = d - x0
        self._x = (x0 + k0 * innovation, x1 + k1 * innovation)
        self._p = ((1.0 - k0) * p11, (1.0 - k0) * p12, p22 - k1 * p12)


class LevantDifferentiator(RangeRateEstimator):
    """
    Levant's robust exact differentiator (first order), one Euler step per sample.

        z0' = -1.5 L^(1/2) |z0 - d|^(1/2) sgn(z0 - d) + z1
        z1' = -1.1 L sgn(z0 - d)

    :param lipschitz: bound L on |d''| [m/s^2]; accuracy of d'_hat scales with L * dt.
        Under the sign law |d''| reaches about v2 umax_2 + (v1 + v2)^2 / d; the default
        2.0 covers Table I (0.5 + 0.2) with margin for the switching.
    """

    name = 'levant'
    settings = (Setting('levant.lipschitz', 'lipschitz', 2.0, "bound on |d''|", 'm/s^2',
                        POSITIVE, 1e4),)
    LAMBDA1: ClassVar[float] = 1.5
    LAMBDA0: ClassVar[float] = 1.1

    def __init__(self, *, lipschitz: float = 2.0) -> None:
        """Create the differentiator with the acceleration bound L [m/s^2]."""
        super().__init__()
        self.lipschitz = positive('lipschitz', lipschitz)
        self._z0 = 0.0
        self._z1 = 0.0

    def estimate(self) -> RangeEstimate:
        """Return (z0, z1)."""
        return RangeEstimate(self._z0, self._z1)

    def _initialise(self, d: float) -> None:
        self._z0, self._z1 = d, 0.0

    def _correct(self, dt: float, d: float) -> None:
        e = self._z0 - d
        sgn = (e > 0.0) - (e < 0.0)
        ell = self.lipschitz
        dz0 = -self.LAMBDA1 * math.sqrt(ell * abs(e)) * sgn + self._z1
        self._z0 += dt * dz0
        self._z1 += dt * (-self.LAMBDA0 * ell * sgn)
