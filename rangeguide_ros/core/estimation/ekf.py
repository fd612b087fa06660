"""
Range-only tracking of the target from the pursuer's own motion (Gaussian-sum EKF).

The pursuer knows its own commanded speed and turn rate, so it dead-reckons
its own pose; each range reading then constrains where the target is relative
to that pose. The target is modelled as a unicycle within its known bounds
(coordinated turn: position, heading, speed in [0, vmax_1], turn rate in
[-umax_1, umax_1], speed and turn rate as random walks). One reading leaves the
bearing and the heading unknown, so the first reading starts a bank of
``bearings * headings`` EKFs; their weights follow the measurement
likelihoods and the most likely one gives d_hat = |p_t - p_p| and
d'_hat = (p_t - p_p).(v_t - v_p) / d. For a steady target (vmax_1 = 0) the
model reduces to a fixed point. Cost: one vectorised update of the whole bank
per reading.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from .base import RangeEstimate, RangeRateEstimator
from ..checks import nonnegative, positive
from ..errors import ConfigError
from ..kinematics import step, UnicycleLimits, UnicycleState

__all__ = ['RangeOnlyEKF']

_FREE = UnicycleLimits(max_speed=1e9, max_turn_rate=1e9)


class RangeOnlyEKF(RangeRateEstimator):
    """
    Gaussian-sum EKF on the target's pose relative to the dead-reckoned pursuer.

    :param measurement_std: range noise standard deviation [m].
    :param target_max_speed: vmax_1 [m/s] (0: steady target).
    :param target_max_turn_rate: umax_1 [rad/s].
    :param turn_noise: spectral density of the target's turn-rate random walk [rad^2/s^3].
    :param speed_noise: spectral density of the target's speed random walk [m^2/s^3].
    :param position_noise: extra position diffusion [m^2/s].
    :param bearings: initial bearing hypotheses; :param headings: heading hypotheses each.
    """

    name: ClassVar[str] = 'ekf'
    uses_ego_motion: ClassVar[bool] = True

    def __init__(self, *, measurement_std: float = 0.05, target_max_speed: float = 0.15,
                 target_max_turn_rate: float = 0.5, turn_noise: float = 0.03,
                 speed_noise: float = 0.001, position_noise: float = 1e-4, bearings: int = 8,
                 headings: int = 4) -> None:
        """Create the filter bank; see the class docstring for the settings."""
        super().__init__()
        self.r = positive('measurement_std', measurement_std) ** 2
        self.v_max = nonnegative('target_max_speed', target_max_speed)
        self.w_max = nonnegative('target_max_turn_rate', target_max_turn_rate)
        self.q_w = nonnegative('turn_noise', turn_noise)
        self.q_v = nonnegative('speed_noise', speed_noise)
        self.q_p = nonnegative('position_noise', position_noise)
        for name, n in (('bearings', bearings), ('headings', headings)):
            if not (isinstance(n, int) and 1 <= n <= 64):
                raise ConfigError(f'{name} must be an integer in [1, 64], got {n!r}')
        self.n_b, self.n_h = bearings, (headings if self.v_max > 0 else 1)
        self.n = self.n_b * self.n_h
        self._ego = UnicycleState(0.0, 0.0, 0.0)
        self._ego_t: float | None = None
        self._cmd = (0.0, 0.0)
        self._x = np.zeros((self.n, 5))
        self._p = np.zeros((self.n, 5, 5))
        self._logw = np.zeros(self.n)
        self._est = RangeEstimate(math.nan, 0.0)

    @property
    def ego(self) -> UnicycleState:
        """Return the pursuer's own pose, dead-reckoned from its commands to the last sample."""
        return self._ego

    def relative_position(self) -> tuple[float, float] | None:
        """Return the most likely target position in the pursuer's body frame [m], or None."""
        if self._t is None:
            return None
        best = self._x[int(np.argmax(self._logw))]
        e = self._ego
        dx, dy = best[0] - e.x, best[1] - e.y
        c, s = math.cos(e.theta), math.sin(e.theta)
        return (c * dx + s * dy, -s * dx + c * dy)

    def set_noise_std(self, std: float) -> None:
        """Assume range noise of standard deviation ``std`` [m] from the next sample on."""
        self.r = positive('measurement_std', std) ** 2

    def set_ego(self, t: float, speed: float, turn_rate: float) -> None:
        """Hold the pursuer's own command (speed [m/s], turn rate [rad/s]) from time t [s]."""
        self._advance_ego(t)
        self._cmd = (float(speed), float(turn_rate))

    def _advance_ego(self, t: float) -> UnicycleState:
        """Dead-reckon the pursuer to time t [s] under the held command."""
        if self._ego_t is not None and t > self._ego_t:
            self._ego = step(self._ego, self._cmd[0], self._cmd[1], t - self._ego_t, _FREE)
            self._ego_t = t
        return self._ego

    def estimate(self) -> RangeEstimate:
        """Return the most likely hypothesis' range and range rate at the last sample."""
        return self._est

    def predict(self, t: float) -> RangeEstimate:
        """Extrapolate the best hypothesis and the pursuer's own motion to time t [s]."""
        if self._t is None:
            raise RuntimeError('predict() before the first sample')
        dt = max(0.0, t - self._t)
        if dt == 0.0:
            return self._est
        ego = step(self._ego, self._cmd[0], self._cmd[1], max(0.0, t - self._ego_t), _FREE)
        x = self._x[int(np.argmax(self._logw))]
        target = step(UnicycleState(x[0], x[1], x[2], x[3]), x[3], x[4], dt, _FREE)
        return self._relative(np.array([target.x, target.y, target.theta, target.v]), ego)

    @staticmethod
    def _relative(x: np.ndarray, ego: UnicycleState) -> RangeEstimate:
        rel = x[:2] - np.array([ego.x, ego.y])
        d = float(math.hypot(rel[0], rel[1]))
        v_rel = (x[3] * np.array([math.cos(x[2]), math.sin(x[2])])
                 - ego.v * np.array([math.cos(ego.theta), math.sin(ego.theta)]))
        return RangeEstimate(d, float(rel @ v_rel) / max(d, 1e-9))

    def update(self, t: float, d: float) -> RangeEstimate:
        """Take a range sample; the pursuer's own motion is dead-reckoned up to t first."""
        if self._t is None:
            self._ego, self._ego_t = UnicycleState(0.0, 0.0, 0.0, self._cmd[0]), float(t)
        elif math.isfinite(t) and t > self._t:
            self._advance_ego(float(t))
        return super().update(t, d)

    def _initialise(self, d: float) -> None:
        b = np.repeat(2.0 * math.pi * np.arange(self.n_b) / self.n_b, self.n_h)
        heading = np.tile(2.0 * math.pi * np.arange(self.n_h) / self.n_h, self.n_b)
        c, s = np.cos(b), np.sin(b)
        self._x = np.c_[d * c, d * s, heading, np.full(self.n, self.v_max / 2.0),
                        np.zeros(self.n)]
        tangential, radial = (d * math.pi / self.n_b) ** 2, self.r
        p = np.zeros((self.n, 5, 5))
        p[:, 0, 0] = radial * c * c + tangential * s * s
        p[:, 1, 1] = radial * s * s + tangential * c * c
        p[:, 0, 1] = p[:, 1, 0] = (radial - tangential) * c * s
        p[:, 2, 2] = (math.pi / self.n_h) ** 2
        p[:, 3, 3] = (self.v_max / 2.0) ** 2
        p[:, 4, 4] = (self.w_max / 2.0) ** 2
        self._p = p
        self._logw = np.zeros(self.n)
        self._est = RangeEstimate(d, 0.0)

    def _correct(self, dt: float, d: float) -> None:
        x = self._x
        th, v, w = x[:, 2], x[:, 3], x[:, 4]
        mid = th + 0.5 * w * dt
        cm, sm = np.cos(mid), np.sin(mid)
        xp = x.copy()
        xp[:, 0] += v * dt * cm
        xp[:, 1] += v * dt * sm
        xp[:, 2] += w * dt
        f = np.tile(np.eye(5), (self.n, 1, 1))
        f[:, 0, 2], f[:, 0, 3], f[:, 0, 4] = -v * dt * sm, dt * cm, -0.5 * v * dt * dt * sm
        f[:, 1, 2], f[:, 1, 3], f[:, 1, 4] = v * dt * cm, dt * sm, 0.5 * v * dt * dt * cm
        f[:, 2, 4] = dt
        q = np.diag([self.q_p * dt, self.q_p * dt, 0.0,
                     self.q_v * dt if self.v_max > 0 else 0.0,
                     self.q_w * dt if self.w_max > 0 else 0.0])
        p = f @ self._p @ np.transpose(f, (0, 2, 1)) + q
        xp[:, 3] = np.clip(xp[:, 3], 0.0, self.v_max)
        xp[:, 4] = np.clip(xp[:, 4], -self.w_max, self.w_max)
        rel = xp[:, :2] - np.array([self._ego.x, self._ego.y])
        pred = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-6)
        h = np.zeros((self.n, 5))
        h[:, :2] = rel / pred[:, None]
        ph = np.einsum('nij,nj->ni', p, h)
        s = np.einsum('ni,ni->n', h, ph) + self.r
        gain = ph / s[:, None]
        innovation = d - pred
        self._x = xp + gain * innovation[:, None]
        self._x[:, 3] = np.clip(self._x[:, 3], 0.0, self.v_max)
        self._x[:, 4] = np.clip(self._x[:, 4], -self.w_max, self.w_max)
        self._p = p - np.einsum('ni,nj->nij', gain, ph)
        self._logw += -0.5 * (innovation ** 2 / s + np.log(s))
        self._logw -= self._logw.max()
        self._est = self._relative(self._x[int(np.argmax(self._logw))], self._ego)
