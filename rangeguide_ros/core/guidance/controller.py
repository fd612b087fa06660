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
The pursuer's decision logic: range readings in, turn-rate commands out.

:class:`GuidanceController` validates each reading (REP 117), feeds the accepted
ones to the estimator and evaluates the law. A rejected reading changes
nothing: the last command is held. The pursuer node and the offline
simulator both use this class, so they decide identically.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
import math
from typing import Any, NamedTuple

import numpy as np

from .law import GuidanceLaw, turn_rate_command
from ..estimation import RangeRateEstimator

__all__ = ['ControlOutput', 'GuidanceController', 'OutlierGate', 'reading_problem']


@dataclass(frozen=True)
class OutlierGate:
    """
    Innovation gate: refuse a reading farther from the prediction than the speeds allow.

    A reading is an outlier when |z - d_pred| > max_range_rate * dt + k * noise_std + margin,
    dt being the time since the last accepted reading. After ``recover_after``
    consecutive outliers that agree with each other, the jump is taken as real: the
    estimator restarts from the new readings, or, if it explains level changes itself
    (:attr:`~rangeguide_ros.core.estimation.RangeRateEstimator.explains_steps`: a
    non-line-of-sight burst is one), takes them to judge. The prediction compared is
    the expected reading (a burst's bias included).

    :param max_range_rate: bound on |d'| [m/s], vmax_1 + vmax_2.
    :param noise_std: range noise standard deviation [m].
    :param k: gate width in noise standard deviations.
    :param margin: extra slack [m].
    :param recover_after: consistent outliers that re-initialise the estimator.
    """

    max_range_rate: float
    noise_std: float = 0.05
    k: float = 4.0
    margin: float = 0.1
    recover_after: int = 3

    def width(self, dt: float, noise_std: float | None = None) -> float:
        """Return the allowed |innovation| after dt [s] [m] (``noise_std``: a larger noise)."""
        noise = self.noise_std if noise_std is None else max(noise_std, self.noise_std)
        return self.spread(dt, noise)

    def spread(self, dt: Any, noise: Any) -> Any:
        """Return the allowed |innovation| after dt [s] for the noise in use [m] (or arrays)."""
        gap = np.maximum(dt, 0.0) if isinstance(dt, np.ndarray) else max(dt, 0.0)
        return self.max_range_rate * gap + self.k * noise + self.margin


def reading_problem(value: float, min_range: float | None = None,
                    max_range: float | None = None) -> str:
    """
    Return why a range reading is refused by its own fields (REP 117), or '' if it is not.

    NaN: ``invalid``; limits that are not finite with 0 <= min_range < max_range:
    ``invalid_limits``; zero or negative: ``non_positive``; -Inf or below
    ``min_range``: ``below_min_range``; +Inf or above ``max_range``: ``above_max_range``.
    """
    if math.isnan(value):
        return 'invalid'
    if min_range is None:
        min_range = 0.0
    elif not (math.isfinite(min_range) and min_range >= 0.0):
        return 'invalid_limits'
    if max_range is None:
        max_range = math.inf
    elif not (math.isfinite(max_range) and max_range > min_range):
        return 'invalid_limits'
    if value <= 0.0 and value != -math.inf:
        return 'non_positive'
    if value < min_range or value == -math.inf:
        return 'below_min_range'
    if value > max_range or value == math.inf:
        return 'above_max_range'
    return ''


class ControlOutput(NamedTuple):
    """
    What the controller decided at one reading or tick (a tuple: cheap on the hot path).

    ``accepted`` is False for a rejected reading (``reason`` says why);
    ``d_hat`` [m], ``d_dot_hat`` [m/s], ``sigma`` [m/s] are NaN before the first
    accepted reading; ``speed`` [m/s] and ``turn_rate`` [rad/s] are the command.
    """

    accepted: bool
    reason: str
    d_hat: float
    d_dot_hat: float
    sigma: float
    speed: float
    turn_rate: float


class GuidanceController:
    """Range-only guidance: estimator + law, holding the command on a rejected reading."""

    def __init__(self, law: GuidanceLaw, estimator: RangeRateEstimator,
                 gate: OutlierGate | None = None) -> None:
        """Start with no reading: the command is straight ahead at ``law.speed``."""
        self.law = law
        self.estimator = estimator
        self.gate = gate
        self.max_extrapolation = 0.5    # [s] older readings are not extrapolated
        self.recoveries = 0
        self._suspects: list[tuple[float, float]] = []
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self._integral = 0.0              # of the boundary layer's conditional integrator
        self._integral_t: float | None = None
        self._last = ControlOutput(True, '', math.nan, math.nan, math.nan, law.speed, 0.0)

    @property
    def last(self) -> ControlOutput:
        """Return the most recent decision."""
        return self._last

    def set_law(self, law: GuidanceLaw) -> None:
        """Use new law parameters from the next reading on."""
        self.law = law

    def set_estimator(self, estimator: RangeRateEstimator) -> None:
        """Replace the estimator; it starts afresh at the next accepted reading."""
        self.estimator = estimator
        self._suspects.clear()

    def restart(self) -> None:
        """Forget the estimate (after a silence): the next accepted reading starts afresh."""
        self.estimator.reset()
        self._suspects.clear()
        self._integral, self._integral_t = 0.0, None

    def _is_outlier(self, t: float, value: float) -> bool:
        """Gate the reading; True if it is refused (it may instead restart the estimator)."""
        gate, est = self.gate, self.estimator
        last = est.last_time         # None: not initialised
        if gate is None or last is None:
            return False
        noise = est.noise_std        # what the data showed, when the estimator knows
        if abs(value - est.predict_reading(t)) <= gate.width(t - last, noise):
            self._suspects.clear()
            return False
        if self._suspects:
            t_prev, z_prev = self._suspects[-1]
            if abs(value - z_prev) > gate.width(t - t_prev, noise):
                self._suspects.clear()
        self._suspects.append((t, value))
        if len(self._suspects) >= gate.recover_after:
            # the jump was real (the target truly moved, the sensor re-locked, or a
            # non-line-of-sight burst began or ended): an estimator that explains level
            # changes judges the readings itself; any other starts afresh from them
            suspects = sorted(self._suspects[:-1])      # in order, all before this one
            if not est.explains_steps:
                self.restart()
            self.recoveries += 1
            for ts, z in suspects:
                last = self.estimator.last_time
                if ts < t and (last is None or ts > last):
                    self.estimator.update(ts, z)
            self._suspects.clear()
            return False
        return True

    def _finite(self, out: ControlOutput) -> ControlOutput:
        """Never let a non-finite command out: stop instead and restart the estimator."""
        if math.isfinite(out.turn_rate) and math.isfinite(out.speed):
            return out
        self.rejected['non_finite_estimate'] += 1
        self.restart()
        return ControlOutput(False, 'non_finite_estimate', math.nan, math.nan, math.nan, 0.0, 0.0)

    def _decide(self, t: float) -> ControlOutput:
        # a base that lags acts on a command only once it has turned: decide on the estimate
        # predicted one lag ahead and let the estimator take the command as starting then
        # (a predictor for the lag; command_lead is 0 for an ideal base)
        lead = self.estimator.command_lead
        est = self.estimator.predict(t + lead)
        law = self.law
        if law.layer_integral > 0.0 and law.boundary_layer > 0.0:
            sigma, u = self._integrated(t, law, est.d, est.d_dot)
        else:
            sigma, u = law.command(est.d, est.d_dot)
        out = self._finite(ControlOutput(True, '', est.d, est.d_dot, sigma, self.law.speed, u))
        self.estimator.set_ego(t + lead, out.speed, out.turn_rate)
        return out

    def _integrated(self, t: float, law: GuidanceLaw, d: float,
                    d_dot: float) -> tuple[float, float]:
        """Boundary layer with a conditional integrator: I' = sigma while inside the layer."""
        sigma = law.sigma(d, d_dot)
        if self._integral_t is not None and t > self._integral_t and math.isfinite(sigma):
            inside = abs(sigma + law.layer_integral * self._integral) < law.boundary_layer
            if inside:
                self._integral += sigma * (t - self._integral_t)
        self._integral_t = t
        s = sigma + law.layer_integral * self._integral
        return sigma, turn_rate_command(s, law.max_turn_rate, law.boundary_layer)

    def refuse(self, reason: str) -> ControlOutput:
        """Refuse a reading for ``reason`` (counted): the last command is held."""
        return self._reject(reason)

    def _reject(self, reason: str) -> ControlOutput:
        self.rejected[reason] += 1
        last = self._last
        self._last = ControlOutput(False, reason, last.d_hat, last.d_dot_hat, last.sigma,
                                   last.speed, last.turn_rate)
        return self._last

    def on_range(self, t: float, value: float, *, min_range: float | None = None,
                 max_range: float | None = None, now: float | None = None,
                 trusted: bool = False) -> ControlOutput:
        """
        Take a range reading ``value`` [m] stamped ``t`` [s] and decide.

        NaN, zero or negative, -Inf / below ``min_range``, +Inf / above
        ``max_range``, a stamp not after the last accepted one, and (with a gate)
        an implausible jump are rejected: the command is held. Limits given with
        the reading (REP 117, ``sensor_msgs/Range``) must be finite with
        0 <= min_range < max_range, else the reading is ``invalid_limits``.
        ``now`` [s], the arrival time, lets the decision predict across the
        reading's latency (only for ages up to ``max_extrapolation``: beyond, the
        clocks are taken to disagree). A ``trusted`` reading (a near target) skips
        the gate and is believed by the estimator
        (:meth:`~rangeguide_ros.core.estimation.RangeRateEstimator.believe`).
        """
        if not math.isfinite(t):
            return self._reject('invalid')
        problem = reading_problem(value, min_range, max_range)
        if problem:
            return self._reject(problem)
        last_t = self.estimator.last_time
        if last_t is not None and not t > last_t:
            return self._reject('stale_stamp')
        if trusted:
            self._suspects.clear()
            self.estimator.believe(t, value)
        elif self._is_outlier(t, value):
            return self._reject('outlier')
        else:
            self.estimator.update(t, value)
        self.accepted += 1
        age = 0.0 if now is None else now - t
        ahead = age if 0.0 < age <= self.max_extrapolation else 0.0  # else: clocks disagree
        self._last = self._decide(t + ahead)
        return self._last

    def on_odometry(self, t: float, x: float, y: float, theta: float, v: float,
                    w: float) -> None:
        """Pass the pursuer's own odometry (odom frame, time t [s]) to the estimator."""
        self.estimator.set_odometry(t, x, y, theta, v, w)

    def on_odometry_lost(self) -> None:
        """Tell the estimator to dead-reckon the commands: the odometry stopped or is refused."""
        self.estimator.lose_odometry()

    def on_tick(self, t: float) -> ControlOutput:
        """Decide at time ``t`` [s] between readings, from the estimator's prediction."""
        last = self.estimator.last_time      # None: not initialised
        if last is not None:
            self._last = self._decide(max(t, last))
        return self._last
