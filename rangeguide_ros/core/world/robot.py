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
A realistic pursuer: actuators that lag and saturate, odometry that drifts.

The ideal plant of the paper applies the commanded speed and turn rate at once
and exactly. A real base does not: its drives follow the command with a
first-order lag (time constants ``speed_lag``, ``turn_lag``) and bounded rates
of change (``max_accel`` [m/s^2], ``max_turn_accel`` [rad/s^2]). Its odometry
integrates measured speed and turn rate with a scale error, a gyro bias and
white noise, in its own odom frame (origin: the start pose).

:class:`PursuerPlant` moves the pursuer over one interval in sub-steps of at
most ``substep`` seconds (the applied speed and turn rate are held within a
sub-step, the pose follows exact arcs) and returns the odometry samples of the
interval. With the ideal settings it is one exact step, as before.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..kinematics import step, UnicycleLimits, UnicycleState
from ..validate import nonnegative, positive

__all__ = ['ActuatorConfig', 'ODOMETRY_FAULTS', 'OdometryConfig', 'OdometrySample', 'PursuerPlant',
           'YEAR_2100', 'faulty_sample']

ODOMETRY_FAULTS = ('none', 'stop', 'nan_pose', 'hour_old', 'stamp_zero', 'year_2100')
YEAR_2100 = 4102444800.0     # [s] 2100-01-01 in the epoch: a stamp that far ahead


@dataclass(frozen=True)
class ActuatorConfig:
    """
    How the pursuer's drives follow a command.

    :param speed_lag: first-order time constant of the speed [s]; 0: instant.
    :param turn_lag: first-order time constant of the turn rate [s]; 0: instant.
    :param max_accel: bound on |v'| [m/s^2]; inf: none.
    :param max_turn_accel: bound on |u'| [rad/s^2]; inf: none.
    :param substep: longest sub-step of the integration [s].
    """

    speed_lag: float = 0.0
    turn_lag: float = 0.0
    max_accel: float = math.inf
    max_turn_accel: float = math.inf
    substep: float = 0.005

    def __post_init__(self) -> None:
        """Refuse settings without meaning."""
        nonnegative('speed_lag', self.speed_lag)
        nonnegative('turn_lag', self.turn_lag)
        for name in ('max_accel', 'max_turn_accel'):
            value = getattr(self, name)
            if math.isnan(value) or value <= 0.0:
                raise ConfigError(f'{name} must be > 0 (inf for none), got {value!r}')
        positive('substep', self.substep)

    @property
    def ideal(self) -> bool:
        """Tell whether commands are applied at once and exactly."""
        return (self.speed_lag == 0.0 and self.turn_lag == 0.0
                and math.isinf(self.max_accel) and math.isinf(self.max_turn_accel))


@dataclass(frozen=True)
class OdometryConfig:
    """
    The pursuer's own odometry.

    :param enabled: produce odometry samples at all.
    :param rate_hz: sample rate [Hz].
    :param scale_error: relative error of the measured speed (0.02: reads 2 % fast).
    :param gyro_bias: constant error of the measured turn rate [rad/s].
    :param speed_noise: white noise on the measured speed, per sample [m/s].
    :param turn_noise: white noise on the measured turn rate, per sample [rad/s].
    :param fault: what goes wrong from ``fault_at`` on (:data:`ODOMETRY_FAULTS`): the
        samples stop, or come with a NaN pose, stamped an hour old, at 0, or in 2100.
    :param fault_at: when the fault begins [s].
    """

    enabled: bool = False
    rate_hz: float = 100.0
    scale_error: float = 0.0
    gyro_bias: float = 0.0
    speed_noise: float = 0.0
    turn_noise: float = 0.0
    fault: str = 'none'
    fault_at: float = math.inf

    def __post_init__(self) -> None:
        """Refuse settings without meaning."""
        positive('rate_hz', self.rate_hz)
        if self.fault not in ODOMETRY_FAULTS:
            raise ConfigError(f'odometry fault must be one of {", ".join(ODOMETRY_FAULTS)}, '
                              f'got {self.fault!r}')
        if not (math.isfinite(self.scale_error) and abs(self.scale_error) < 0.5):
            raise ConfigError(f'scale_error must lie in (-0.5, 0.5), got {self.scale_error!r}')
        if not math.isfinite(self.gyro_bias):
            raise ConfigError(f'gyro_bias must be finite, got {self.gyro_bias!r}')
        nonnegative('speed_noise', self.speed_noise)
        nonnegative('turn_noise', self.turn_noise)


class OdometrySample(NamedTuple):
    """Odometry at time t [s]: pose x, y [m], theta [rad] in the odom frame, v [m/s], w [rad/s]."""

    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float


def faulty_sample(sample: OdometrySample, fault: str) -> OdometrySample | None:
    """Return what a faulty odometry sends instead of ``sample`` (None: nothing)."""
    if fault == 'stop':
        return None
    if fault == 'nan_pose':
        return sample._replace(x=math.nan, y=math.nan)
    if fault == 'hour_old':
        return sample._replace(t=sample.t - 3600.0)
    if fault == 'stamp_zero':
        return sample._replace(t=0.0)
    if fault == 'year_2100':
        return sample._replace(t=sample.t + YEAR_2100)
    return sample


_FREE = UnicycleLimits(max_speed=1e9, max_turn_rate=1e9)


def _follow(value: float, command: float, lag: float, max_rate: float, h: float) -> float:
    """Move ``value`` towards ``command`` over h [s]: first-order lag, then the rate bound."""
    target = command if lag == 0.0 else value + (command - value) * (1.0 - math.exp(-h / lag))
    change = target - value
    bound = max_rate * h
    return value + max(-bound, min(bound, change))


class PursuerPlant:
    """
    The pursuer's body: actuator state, pose and odometry.

    :param start: initial pose; its speed is the applied speed at t = 0.
    :param limits: speed and turn-rate bounds of the base.
    :param actuator: how commands are followed.
    :param odometry: the odometry model.
    :param seed: seed of the odometry noise.
    """

    def __init__(self, start: UnicycleState, limits: UnicycleLimits,
                 actuator: ActuatorConfig | None = None,
                 odometry: OdometryConfig | None = None, seed: int = 0) -> None:
        """Place the pursuer at ``start`` with its drives at rest on its speed, turn rate 0."""
        self.limits = limits
        self.actuator = actuator or ActuatorConfig()
        self.odometry = odometry or OdometryConfig()
        self.state = start
        self.turn_rate = 0.0
        self._odom = UnicycleState(0.0, 0.0, 0.0, start.v)
        self._rng = np.random.default_rng(seed + 104729)
        self._normals: list[float] = []    # its draws, in blocks (the same sequence)
        self._next_odom = 0.0

    def _measure(self, t: float, v: float, w: float, h: float) -> OdometrySample | None:
        """Integrate the odometry over h [s]; return a sample if one is due at t."""
        o = self.odometry
        if not o.enabled:
            return None
        if not self._normals:
            self._normals = self._rng.standard_normal(2 * 1024).tolist()[::-1]
        nv, nw = self._normals.pop(), self._normals.pop()
        v_m = v * (1.0 + o.scale_error) + o.speed_noise * nv
        w_m = w + o.gyro_bias + o.turn_noise * nw
        self._odom = step(self._odom, v_m, w_m, h, _FREE)
        if t + 1e-9 < self._next_odom:
            return None
        self._next_odom += 1.0 / o.rate_hz
        od = self._odom
        sample = OdometrySample(t, od.x, od.y, od.theta, v_m, w_m)
        return sample if t < o.fault_at else faulty_sample(sample, o.fault)

    def first_odometry(self, t: float) -> OdometrySample | None:
        """Return the odometry sample at the start time t [s] (None when disabled)."""
        if not self.odometry.enabled:
            return None
        self._next_odom = t + 1.0 / self.odometry.rate_hz
        od = self._odom
        return OdometrySample(t, od.x, od.y, od.theta, od.v, 0.0)

    def advance(self, t: float, dt: float, speed_cmd: float,
                turn_cmd: float) -> list[OdometrySample]:
        """Move from time t [s] by dt [s] under held commands; return the odometry samples."""
        a, lim = self.actuator, self.limits
        v_cmd = min(max(speed_cmd, 0.0), lim.max_speed)
        w_cmd = min(max(turn_cmd, -lim.max_turn_rate), lim.max_turn_rate)
        if a.ideal:      # one exact arc; odometry (if any) integrates the same motion
            self.state = step(self.state, v_cmd, w_cmd, dt, lim)
            self.turn_rate = w_cmd
            if not self.odometry.enabled:
                return []
        out: list[OdometrySample] = []
        n = max(1, math.ceil(dt / a.substep - 1e-9))
        h = dt / n
        for i in range(n):
            if a.ideal:                   # moved above: only the odometry integrates here
                v, w = self.state.v, w_cmd
            else:
                v = _follow(self.state.v, v_cmd, a.speed_lag, a.max_accel, h)
                w = _follow(self.turn_rate, w_cmd, a.turn_lag, a.max_turn_accel, h)
                s = self.state
                self.state = step(UnicycleState(s.x, s.y, s.theta, v), v, w, h, lim)
                self.turn_rate = w
            sample = self._measure(t + (i + 1) * h, v, w, h)
            if sample is not None:
                out.append(sample)
        return out
