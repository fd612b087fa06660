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
Planar unicycle kinematics (equation (1) of the paper) with every bound enforced.

    x' = v cos(theta),  y' = v sin(theta),  theta' = u
    v in [0, vmax],  |v'| <= amax,  |u| <= umax

Commands are held constant over a step (zero-order hold). Within a step the
turn rate is constant and the speed ramps at the largest allowed acceleration
towards the saturated speed command, then stays; each piece is integrated in
closed form along its arc (no Euler error).

:func:`step` advances one robot (floats); :func:`step_arrays` advances many at
once (numpy arrays, for the batch simulator) along the same arcs, to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, TypeVar

import numpy as np

from . import elementwise

from .errors import ConfigError
from .validate import nonnegative

__all__ = ['UnicycleLimits', 'UnicycleState', 'range_and_rate', 'relative_to', 'step',
           'step_arrays', 'wrap_angle', 'yaw_of']


Angle = TypeVar('Angle', float, np.ndarray)


def wrap_angle(a: Angle) -> Angle:
    """Wrap an angle to [-pi, pi) [rad] (a float, or each element of an array)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class UnicycleLimits:
    """
    Bounds of one robot.

    :param max_speed: vmax [m/s], >= 0.
    :param max_turn_rate: umax [rad/s], >= 0.
    :param max_accel: amax [m/s^2], >= 0; 0 holds the speed constant, ``math.inf``
        lets it jump to the command.
    """

    max_speed: float
    max_turn_rate: float
    max_accel: float = math.inf

    def __post_init__(self) -> None:
        """Refuse negative or NaN bounds."""
        for name in ('max_speed', 'max_turn_rate'):
            nonnegative(name, getattr(self, name))
        if math.isnan(self.max_accel) or self.max_accel < 0.0:
            raise ConfigError(
                f'max_accel must be >= 0 (inf for unlimited), got {self.max_accel!r}')


@dataclass(frozen=True)
class UnicycleState:
    """Pose and speed of a unicycle: x, y [m], theta [rad], v [m/s]."""

    x: float
    y: float
    theta: float
    v: float = 0.0


def relative_to(state: UnicycleState, origin: UnicycleState) -> UnicycleState:
    """Return ``state`` in the frame of ``origin`` (an odometry frame starting there)."""
    c, s = math.cos(origin.theta), math.sin(origin.theta)
    dx, dy = state.x - origin.x, state.y - origin.y
    return UnicycleState(c * dx + s * dy, -s * dx + c * dy,
                         wrap_angle(state.theta - origin.theta), state.v)


def range_and_rate(a: UnicycleState, b: UnicycleState) -> tuple[Any, Any]:
    """
    Return the distance d [m] between two unicycles and its rate d' [m/s].

    The fields may be floats or numpy arrays (a whole run at once); d' is 0 where d is.
    """
    rx, ry = a.x - b.x, a.y - b.y
    d = np.hypot(rx, ry)
    vx = a.v * np.cos(a.theta) - b.v * np.cos(b.theta)
    vy = a.v * np.sin(a.theta) - b.v * np.sin(b.theta)
    rate = np.divide(rx * vx + ry * vy, d, out=np.zeros_like(d * 1.0), where=d > 0.0)
    return (float(d), float(rate)) if np.ndim(d) == 0 else (d, rate)


def _arc(x: float, y: float, theta: float, v: float, a: float, u: float,
         t: float) -> tuple[float, float, float]:
    """
    Integrate x' = (v + a s) cos(theta + u s), y' likewise, for s in [0, t].

    The displacement is e^(i theta) (v I0 + a I1) with I0 = int_0^t e^(ius) ds and
    I1 = int_0^t s e^(ius) ds, evaluated in forms that stay exact as u -> 0.
    """
    phi = u * t
    half = 0.5 * phi
    # I0 = t e^(i phi/2) sinc(phi/2): the chord, never longer than the arc.
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    i0 = t * sinc * complex(math.cos(half), math.sin(half))
    disp = v * i0
    if a != 0.0:
        if abs(phi) < 0.5:
            # I1 = t^2 sum_k (i phi)^k / (k! (k + 2)), converged to rounding by k = 15.
            term, total = complex(1.0, 0.0), complex(0.0, 0.0)
            for k in range(16):
                total += term / (k + 2)
                term *= complex(0.0, phi) / (k + 1)
            i1 = t * t * total
        else:
            e = complex(math.cos(phi), math.sin(phi))
            iu = complex(0.0, u)
            i1 = t * e / iu - (e - 1.0) / (iu * iu)
        disp += a * i1
    disp *= complex(math.cos(theta), math.sin(theta))
    return x + disp.real, y + disp.imag, theta + phi


def step(state: UnicycleState, speed_cmd: float, turn_cmd: float, dt: float,
         limits: UnicycleLimits) -> UnicycleState:
    """
    Advance a unicycle by dt [s] under held commands, saturated to its limits.

    :param state: current state.
    :param speed_cmd: commanded speed [m/s]; saturated to [0, max_speed].
    :param turn_cmd: commanded turn rate [rad/s]; saturated to +-max_turn_rate.
    :param dt: step length [s], >= 0.
    :param limits: the robot's bounds.
    :return: the state after dt (heading wrapped to [-pi, pi)).
    """
    if not dt >= 0.0:
        raise ValueError(f'dt must be >= 0, got {dt!r}')
    v_target = min(max(speed_cmd, 0.0), limits.max_speed)
    u = min(max(turn_cmd, -limits.max_turn_rate), limits.max_turn_rate)
    x, y, th, v = state.x, state.y, state.theta, min(max(state.v, 0.0), limits.max_speed)
    remaining = dt
    if v != v_target and limits.max_accel > 0.0:
        if math.isinf(limits.max_accel):
            v = v_target
        else:
            a = math.copysign(limits.max_accel, v_target - v)
            t_ramp = min(remaining, (v_target - v) / a)
            x, y, th = _arc(x, y, th, v, a, u, t_ramp)
            v = v_target if t_ramp < remaining else v + a * t_ramp
            remaining -= t_ramp
    if remaining > 0.0:
        x, y, th = _arc(x, y, th, v, 0.0, u, remaining)
    return UnicycleState(x, y, wrap_angle(th), v)


def _arc_arrays(x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray,
                u: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    :func:`_arc` at constant speed element by element on arrays, bit for bit.

    The complex products are written out in real arithmetic as CPython forms them
    (numpy's complex multiply fuses them, FMA, and differs in the last bit on a
    quarter of the products).
    """
    phi = u * t
    half = 0.5 * phi
    small = np.abs(half) < 1e-4
    sinc = np.where(small, 1.0 - half * half / 6.0,
                    elementwise.sin(half) / np.where(small, 1.0, half))
    chord = t * sinc                   # i0 = chord * e^(i half), then disp = v * i0
    c, s = elementwise.cos(half), elementwise.sin(half)
    i0r, i0i = chord * c - 0.0 * s, chord * s + 0.0 * c
    dr, di = v * i0r - 0.0 * i0i, v * i0i + 0.0 * i0r
    c, s = elementwise.cos(theta), elementwise.sin(theta)
    return x + (dr * c - di * s), y + (dr * s + di * c), theta + phi


_RAMPS_TOGETHER = 24    # ramps the arrays take at once (fewer: one _arc each is cheaper)


def _ramps(x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray, a: np.ndarray,
           u: np.ndarray, t: np.ndarray,
           which: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the arrays with the robots ``which`` moved along their ramps, as :func:`_arc`.

    A few (fewer than :data:`_RAMPS_TOGETHER`) by :func:`_arc` itself, one by one;
    more at once, with every complex product and quotient of :func:`_arc` written
    out in real arithmetic as CPython forms it (``_Py_c_prod``; ``_Py_c_quot``,
    Smith's division with a true quotient: numpy's complex quotient multiplies by a
    reciprocal and differs from it in the last bit on about half of the values).
    """
    i = np.flatnonzero(which)
    if i.size < _RAMPS_TOGETHER:
        x, y, theta = x.copy(), y.copy(), theta.copy()
        for k in i.tolist():
            x[k], y[k], theta[k] = _arc(float(x[k]), float(y[k]), float(theta[k]),
                                        float(v[k]), float(a[k]), float(u[k]), float(t[k]))
        return x, y, theta
    xs, ys, th, vs, acc, us, ts = (arr[i] for arr in (x, y, theta, v, a, u, t))
    phi = us * ts
    half = 0.5 * phi
    small = np.abs(half) < 1e-4
    sinc = np.where(small, 1.0 - half * half / 6.0,
                    elementwise.sin(half) / np.where(small, 1.0, half))
    chord = ts * sinc
    c, s = elementwise.cos(half), elementwise.sin(half)
    i0r, i0i = chord * c - 0.0 * s, chord * s + 0.0 * c
    dr, di = vs * i0r - 0.0 * i0i, vs * i0i + 0.0 * i0r
    # I1 by its series: term / (k + 2) and (0, phi) / (k + 1), quotients by a real
    tr, ti = np.ones_like(phi), np.zeros_like(phi)
    sr, si = np.zeros_like(phi), np.zeros_like(phi)
    for k in range(16):
        d = float(k + 2)
        sr, si = sr + (tr + ti * 0.0) / d, si + (ti - tr * 0.0) / d
        d = float(k + 1)
        br, bi = (0.0 + phi * 0.0) / d, (phi - 0.0 * 0.0) / d
        tr, ti = tr * br - ti * bi, tr * bi + ti * br
    tt = ts * ts
    series_r, series_i = tt * sr - 0.0 * si, tt * si + 0.0 * sr
    # or in closed form: t e / (i u) - (e - 1) / (i u)^2, e = e^(i phi)
    w = np.where(np.abs(phi) < 0.5, 1.0, us)          # the series' runs: any nonzero
    er, ei = elementwise.cos(phi), elementwise.sin(phi)
    ar, ai = ts * er - 0.0 * ei, ts * ei + 0.0 * er
    ratio = 0.0 / w                                   # by (0, w): |imag| > |real|
    denom = 0.0 * ratio + w
    q1r, q1i = (ar * ratio + ai) / denom, (ai * ratio - ar) / denom
    br, bi = 0.0 * 0.0 - w * w, 0.0 * w + w * 0.0     # (0, w)^2: |real| >= |imag|
    ratio = bi / br
    denom = br + bi * ratio
    mr, mi = er - 1.0, ei - 0.0
    q2r, q2i = (mr + mi * ratio) / denom, (mi - mr * ratio) / denom
    series = np.abs(phi) < 0.5
    i1r = np.where(series, series_r, q1r - q2r)
    i1i = np.where(series, series_i, q1i - q2i)
    dr, di = dr + (acc * i1r - 0.0 * i1i), di + (acc * i1i + 0.0 * i1r)
    c, s = elementwise.cos(th), elementwise.sin(th)
    x, y, theta = x.copy(), y.copy(), theta.copy()
    x[i], y[i], theta[i] = xs + (dr * c - di * s), ys + (dr * s + di * c), th + phi
    return x, y, theta


def step_arrays(x: np.ndarray, y: np.ndarray, theta: np.ndarray, v: np.ndarray,
                speed_cmd: np.ndarray, turn_cmd: np.ndarray, dt: float,
                limits: UnicycleLimits) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    :func:`step` for n robots at once, all with the same ``limits`` and step dt [s].

    :param x, y, theta, v: arrays (n,) of the states [m, m, rad, m/s].
    :param speed_cmd, turn_cmd: arrays (n,) of held commands [m/s, rad/s], saturated.
    :return: the arrays x, y, theta (wrapped to [-pi, pi)), v after dt.
    """
    if not dt >= 0.0:
        raise ValueError(f'dt must be >= 0, got {dt!r}')
    v_target = np.clip(speed_cmd, 0.0, limits.max_speed)
    u = np.clip(turn_cmd, -limits.max_turn_rate, limits.max_turn_rate)
    v = np.clip(v, 0.0, limits.max_speed)
    remaining = np.full_like(v, dt)
    if math.isinf(limits.max_accel):
        v = v_target
    elif limits.max_accel > 0.0:
        ramping = v != v_target
        a = np.where(ramping, np.copysign(limits.max_accel, v_target - v), 0.0)
        t_ramp = np.where(ramping, np.minimum(dt, (v_target - v) / np.where(ramping, a, 1.0)),
                          0.0)
        if np.any(ramping):
            x, y, theta = _ramps(x, y, theta, v, a, u, t_ramp, ramping)
        v = np.where(ramping, np.where(t_ramp < dt, v_target, v + a * t_ramp), v)
        remaining = dt - t_ramp
    x, y, theta = _arc_arrays(x, y, theta, v, u, remaining)
    return x, y, (theta + math.pi) % (2.0 * math.pi) - math.pi, v


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """Return the yaw [rad] of an orientation quaternion (rotation about z)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
