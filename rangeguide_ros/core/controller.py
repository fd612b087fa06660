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

from .estimators import RangeRateEstimator
from .law import GuidanceLaw

__all__ = ['ControlOutput', 'GuidanceController', 'REJECT_REASONS']

REJECT_REASONS = ('invalid', 'below_min_range', 'above_max_range', 'stale_stamp')


@dataclass(frozen=True)
class ControlOutput:
    """
    What the controller decided at one reading or tick.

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

    def __init__(self, law: GuidanceLaw, estimator: RangeRateEstimator) -> None:
        """Start with no reading: the command is straight ahead at ``law.speed``."""
        self.law = law
        self.estimator = estimator
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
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

    def _decide(self, t: float) -> ControlOutput:
        est = self.estimator.predict(t)
        sigma, u = self.law.command(est.d, est.d_dot)
        self.estimator.set_ego(t, self.law.speed, u)
        return ControlOutput(True, '', est.d, est.d_dot, sigma, self.law.speed, u)

    def _reject(self, reason: str) -> ControlOutput:
        self.rejected[reason] += 1
        last = self._last
        self._last = ControlOutput(False, reason, last.d_hat, last.d_dot_hat, last.sigma,
                                   last.speed, last.turn_rate)
        return self._last

    def on_range(self, t: float, value: float, *, min_range: float = 0.0,
                 max_range: float = math.inf) -> ControlOutput:
        """
        Take a range reading ``value`` [m] stamped ``t`` [s] and decide.

        NaN, -Inf / below ``min_range``, +Inf / above ``max_range``, and a stamp
        not after the last accepted one are rejected (the command is held).
        """
        if math.isnan(value) or not math.isfinite(t):
            return self._reject('invalid')
        if value < min_range or value == -math.inf:
            return self._reject('below_min_range')
        if value > max_range or value == math.inf:
            return self._reject('above_max_range')
        last_t = self.estimator.last_time
        if last_t is not None and not t > last_t:
            return self._reject('stale_stamp')
        self.estimator.update(t, value)
        self.accepted += 1
        self._last = self._decide(t)
        return self._last

    def on_tick(self, t: float) -> ControlOutput:
        """Decide at time ``t`` [s] between readings, from the estimator's prediction."""
        if self.estimator.initialized:
            self._last = self._decide(max(t, self.estimator.last_time))
        return self._last
