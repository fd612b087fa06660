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
:class:`~.robot.PursuerPlant` of N runs advanced together, bit for bit.

The same drives (first-order lags, then the rate bounds, in sub-steps of at most
``substep`` seconds along exact arcs) and the same odometry (scale error, gyro
bias, white noise from each run's own generator, drawn in the scalar plant's
blocks; the same faults), element by element in the scalar order of operations:
``test/test_robot_batch.py`` holds every pose, speed, turn rate and odometry sample
of every run equal to its own plant's. Every run takes the same sub-steps (one
step length for all), so the odometry's sample times are shared.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from .robot import ActuatorConfig, OdometryConfig, YEAR_2100
from ..kinematics import step_arrays, UnicycleLimits, UnicycleState

__all__ = ['BatchPlant', 'OdometryArrays']

_FREE = UnicycleLimits(max_speed=1e9, max_turn_rate=1e9)     # the scalar plant's odometry
_BLOCK = 2 * 1024                                            # normals a run draws at a time


class OdometryArrays(NamedTuple):
    """Odometry of N runs at time t [s]: pose x, y [m], theta [rad], v [m/s], w [rad/s]."""

    t: float
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    w: np.ndarray


def _follow(value: np.ndarray, command: np.ndarray, lag: float, max_rate: float,
            h: float) -> np.ndarray:
    """Move every run's value towards its command (the scalar ``_follow``): lag, then bound."""
    target = command if lag == 0.0 else value + (command - value) * (1.0 - math.exp(-h / lag))
    change = target - value
    bound = max_rate * h
    return value + np.maximum(-bound, np.minimum(bound, change))


class BatchPlant:
    """
    N pursuers' bodies: actuator state, pose and odometry, one plant a run.

    :param starts: each run's initial pose; its speed is the applied speed at t = 0.
    :param limits: the base's bounds (every run's).
    :param actuator: how commands are followed (every run's).
    :param odometry: the odometry model (every run's).
    :param seeds: each run's seed of the odometry noise (the scalar plant's ``seed``).
    """

    def __init__(self, starts: Sequence[UnicycleState], limits: UnicycleLimits,
                 actuator: ActuatorConfig, odometry: OdometryConfig,
                 seeds: Sequence[int]) -> None:
        """Place every pursuer at its start, its drives at rest on its speed, turn rate 0."""
        self.limits, self.actuator, self.odometry = limits, actuator, odometry
        self.x, self.y, self.theta, self.v = (np.array([getattr(s, f) for s in starts],
                                                       dtype=float)
                                              for f in ('x', 'y', 'theta', 'v'))
        n = len(starts)
        self.turn_rate = np.zeros(n)
        self._odom = (np.zeros(n), np.zeros(n), np.zeros(n), self.v.copy())
        self._rngs = [np.random.default_rng(seed + 104729) for seed in seeds]
        self._normals = np.zeros((n, 0))
        self._taken = 0
        self._next_odom = 0.0

    def _noise(self) -> tuple[np.ndarray, np.ndarray]:
        """Return every run's next two normals (speed, turn), as its scalar plant pops them."""
        if self._taken >= self._normals.shape[1]:
            self._normals = np.array([rng.standard_normal(_BLOCK) for rng in self._rngs])
            self._taken = 0
        k = self._taken
        self._taken += 2
        return self._normals[:, k], self._normals[:, k + 1]

    def _measure(self, t: float, v: np.ndarray, w: np.ndarray,
                 h: float) -> OdometryArrays | None:
        """Integrate the odometry over h [s]; return the samples if they are due at t."""
        o = self.odometry
        if not o.enabled:
            return None
        nv, nw = self._noise()
        v_m = v * (1.0 + o.scale_error) + o.speed_noise * nv
        w_m = w + o.gyro_bias + o.turn_noise * nw
        x, y, theta, speed = self._odom
        self._odom = step_arrays(x, y, theta, speed, v_m, w_m, h, _FREE)
        if t + 1e-9 < self._next_odom:
            return None
        self._next_odom += 1.0 / o.rate_hz
        sample = OdometryArrays(t, self._odom[0], self._odom[1], self._odom[2], v_m, w_m)
        return sample if t < o.fault_at else _faulty(sample, o.fault)

    def first_odometry(self, t: float) -> OdometryArrays | None:
        """Return the odometry samples at the start time t [s] (None when disabled)."""
        if not self.odometry.enabled:
            return None
        self._next_odom = t + 1.0 / self.odometry.rate_hz
        x, y, theta, v = self._odom
        return OdometryArrays(t, x, y, theta, v, np.zeros_like(v))

    def advance(self, t: float, dt: float, speed_cmd: np.ndarray,
                turn_cmd: np.ndarray) -> list[OdometryArrays]:
        """Move every run from t [s] by dt [s] under held commands; return the odometry."""
        a, lim = self.actuator, self.limits
        v_cmd = np.minimum(np.maximum(speed_cmd, 0.0), lim.max_speed)
        w_cmd = np.minimum(np.maximum(turn_cmd, -lim.max_turn_rate), lim.max_turn_rate)
        if a.ideal:      # one exact arc; odometry (if any) integrates the same motion
            self.x, self.y, self.theta, self.v = step_arrays(
                self.x, self.y, self.theta, self.v, v_cmd, w_cmd, dt, lim)
            self.turn_rate = w_cmd
            if not self.odometry.enabled:
                return []
        out: list[OdometryArrays] = []
        n = max(1, math.ceil(dt / a.substep - 1e-9))
        h = dt / n
        for i in range(n):
            if a.ideal:
                v, w = self.v, w_cmd
            else:
                v = _follow(self.v, v_cmd, a.speed_lag, a.max_accel, h)
                w = _follow(self.turn_rate, w_cmd, a.turn_lag, a.max_turn_accel, h)
                self.x, self.y, self.theta, self.v = step_arrays(
                    self.x, self.y, self.theta, v, v, w, h, lim)
                self.turn_rate = w
            sample = self._measure(t + (i + 1) * h, v, w, h)
            if sample is not None:
                out.append(sample)
        return out


def _faulty(sample: OdometryArrays, fault: str) -> OdometryArrays | None:
    """Return what a faulty odometry sends instead (:func:`~.robot.faulty_sample`)."""
    if fault == 'stop':
        return None
    if fault == 'nan_pose':
        return sample._replace(x=np.full_like(sample.x, math.nan),
                               y=np.full_like(sample.y, math.nan))
    shifted = {'hour_old': sample.t - 3600.0, 'stamp_zero': 0.0,
               'year_2100': sample.t + YEAR_2100}
    return sample._replace(t=shifted[fault]) if fault in shifted else sample
