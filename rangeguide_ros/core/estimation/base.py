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
The estimator interface: from timestamped range samples to (d_hat, d'_hat).

All estimators share one small interface (:class:`RangeRateEstimator`):
``update(t, d)`` takes a sample at time t [s] (strictly after the previous one;
intervals may be irregular) and returns the estimate at t; ``predict(t)``
extrapolates to a later time without a sample; ``reset()`` forgets everything;
``set_noise_std(s)`` tells the range noise the filter should assume.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
import math
from typing import ClassVar, NamedTuple

__all__ = ['RangeEstimate', 'RangeRateEstimator', 'Setting']


class RangeEstimate(NamedTuple):
    """Estimated range d [m] and range rate d_dot [m/s] (a tuple: cheap on the hot path)."""

    d: float
    d_dot: float


@dataclass(frozen=True)
class Setting:
    """
    One setting an estimator takes from a params file: parameter, keyword, meaning.

    :param parameter: the pursuer parameter that sets it (``turn.accel_noise``).
    :param keyword: the estimator's constructor keyword it is passed as.
    :param default: the default, which fixes its type (the keyword's default too).
    :param description: what it means, for the parameter table.
    :param unit: its unit.
    :param low: smallest accepted value (None: no bound).
    :param high: largest accepted value (None: no bound).
    """

    parameter: str
    keyword: str
    default: bool | float
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None


class RangeRateEstimator(ABC):
    """
    Estimate range and range rate from a stream of range samples.

    A subclass declares what a params file can set: :attr:`settings` (its own
    parameters) and :attr:`given` (keywords the pursuer fills from its other
    parameters: ``measurement_std`` from the range noise, ``max_range_rate`` from
    speed + target.max_speed).
    """

    name: ClassVar[str] = ''
    uses_ego_motion: ClassVar[bool] = False
    settings: ClassVar[tuple[Setting, ...]] = ()
    given: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        """Start empty: the first sample initialises the estimate."""
        self._t: float | None = None

    def set_ego(self, t: float, speed: float, turn_rate: float) -> None:
        """Tell the estimator the pursuer's own command from time t [s] on (ignored here)."""

    def set_odometry(self, t: float, x: float, y: float, theta: float, v: float,
                     w: float) -> None:
        """
        Tell the estimator the pursuer's own odometry at time t [s] (ignored here).

        Pose x, y [m], theta [rad] in the odom frame; speed v [m/s], turn rate w [rad/s].
        """

    def lose_odometry(self) -> None:
        """Take the pursuer's own commands from the last reading on: no odometry (no-op here)."""

    def set_noise_std(self, std: float) -> None:
        """Assume range noise of standard deviation ``std`` [m] from now on (ignored here)."""

    @property
    def noise_std(self) -> float | None:
        """Return the range noise [m] the estimator uses, if it has one (None here)."""
        return None

    @property
    def told_noise_std(self) -> float | None:
        """Return the range noise [m] it was told (None: no noise model)."""
        return None

    @property
    def explains_steps(self) -> bool:
        """Tell whether the estimator judges level changes of the readings itself (no)."""
        return False

    def predict_reading(self, t: float) -> float:
        """Return the reading [m] expected at time t [s]: the predicted range here."""
        return self.predict(t).d

    @property
    def command_lead(self) -> float:
        """Return how far ahead [s] a decision should look: the base's lag it models (0)."""
        return 0.0

    def counters(self) -> dict[str, int]:
        """Return the estimator's own event counters for diagnostics (none here)."""
        return {}

    def relative_position(self) -> tuple[float, float] | None:
        """
        Return where the estimator believes the target is, in the pursuer's body frame [m].

        x ahead, y to the left; None for estimators that track the range alone.
        """
        return None

    @property
    def initialized(self) -> bool:
        """Tell whether a sample has been taken since the last reset."""
        return self._t is not None

    @property
    def last_time(self) -> float | None:
        """Time of the last accepted sample [s], or None."""
        return self._t

    def reset(self) -> None:
        """Forget all samples."""
        self._t = None

    def update(self, t: float, d: float) -> RangeEstimate:
        """
        Take the range sample d [m] measured at time t [s]; return the estimate at t.

        :raises ValueError: if d or t is not finite, or t is not after the last sample.
        """
        t, d = float(t), float(d)
        if not (math.isfinite(t) and math.isfinite(d)):
            raise ValueError(f'sample must be finite, got t={t!r}, d={d!r}')
        if self._t is None:
            self._initialise(d)
        else:
            dt = t - self._t
            if not dt > 0.0:
                raise ValueError(f'sample time {t!r} is not after the last one {self._t!r}')
            self._correct(dt, d)
        self._t = t
        return self.estimate()

    def believe(self, t: float, d: float) -> RangeEstimate:
        """
        Take a sample that must not be explained away (a near target); return the estimate.

        Range-only estimators take it as any sample; one that can refuse or explain
        readings (outliers, bursts) overrides this.
        """
        return self.update(t, d)

    def predict(self, t: float) -> RangeEstimate:
        """
        Return the estimate extrapolated to time t [s] (>= last sample) without a sample.

        :raises RuntimeError: before the first sample.
        """
        if self._t is None:
            raise RuntimeError('predict() before the first sample')
        est = self.estimate()
        return RangeEstimate(est.d + est.d_dot * max(0.0, t - self._t), est.d_dot)

    @abstractmethod
    def estimate(self) -> RangeEstimate:
        """Return the estimate at the last sample time."""

    @abstractmethod
    def _initialise(self, d: float) -> None:
        """Start from a first sample d [m]."""

    @abstractmethod
    def _correct(self, dt: float, d: float) -> None:
        """Take a sample d [m] arriving dt [s] after the previous one."""
