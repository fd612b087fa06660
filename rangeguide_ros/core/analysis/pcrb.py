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
What range readings can tell of d': a posterior Cramer-Rao bound (PCRB).

No estimator, of whatever kind, can know d' better than the information in the
readings and in what it assumes of the target allows. This module computes that
limit for a run, as the recursive PCRB of Tichavsky, Muravchik and Nehorai
(IEEE Trans. Signal Processing 46(5), 1998). For a linear motion model with
additive Gaussian noise x_{k+1} = F x_k + w_k (covariance Q) and readings with
Fisher information I about the range, the information matrix obeys

    J_{k+1} = (Q + F J_k^-1 F^T)^-1 + I h_k h_k^T,

h_k being the gradient of the range at the true state, and the mean square error
of any estimate of d' = g(x) is at least grad g^T J^-1 grad g.

The model, in the world frame: the target's position, velocity and acceleration
per axis, the acceleration a first-order Gauss-Markov process (Singer's model:
a' = -a / tau + white noise, stationary standard deviation ``accel_std`` per axis).
Its power comes from the run itself (the target's own acceleration, matched per
axis), so the bound answers: for a target that manoeuvres as hard, but at random,
what could the readings give. The pursuer's own pose is taken as known exactly (a
gift to the bound: an estimator reading drifting odometry knows less), and the
gradients are evaluated along the run's true trajectory (the expectation over
target paths replaced by this one path). Readings: one per sensor sample, with
the information of its noise (Gaussian or Student-t); biases and dropouts are
left out, which again only lowers the bound.

A bound depends on what it assumes of the target: its prior. A second one,
:func:`turn_rate_bound`, takes the target as a unicycle whose speed and turn rate
are random walks (the coordinated-turn model; densities matched to the run's own
changes of speed and turn rate over ``horizon`` seconds) and linearises it along
the true path. A target whose turn rate changes smoothly is more predictable under
it than under Singer's, so this bound is lower: every ratio to a bound names its
prior (:attr:`RateBound.prior`).
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from ..errors import ConfigError
from ..estimation import make_estimator
from ..validate import nonnegative, positive
from ..world.simulator import SimResult

__all__ = ['PRIORS', 'RateBound', 'matched_accel_std', 'matched_turn_densities', 'rate_bound',
           'rate_bound_of', 'reading_information', 'reading_samples', 'singer_step',
           'turn_rate_bound']

# 5-point Gauss-Legendre on [0, 1]: the noise integral's integrand is smooth
_GL_X, _GL_W = np.polynomial.legendre.leggauss(5)
_GL_S, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W
ACCEL_FLOOR = 1e-4       # [m/s^2] least acceleration spread (a steady target)
DENSITY_FLOOR = 1e-8     # least random-walk density of speed [m^2/s^3] and turn rate [1/s^3]
PRIORS = ('singer', 'turn')   # the target priors of the bound: Singer's, the turn-rate walk


def reading_information(noise_std: float, dof: float = math.inf) -> float:
    """
    Return the Fisher information [1/m^2] of one reading about the range.

    Gaussian noise: 1 / sigma^2. Student-t noise with ``dof`` > 2 degrees of freedom
    and standard deviation ``noise_std`` (the sensor model's): (nu + 1) nu /
    ((nu + 3) (nu - 2) sigma^2), more than a Gaussian of the same spread.
    """
    sigma = positive('noise_std', noise_std)
    if math.isinf(dof):
        return 1.0 / (sigma * sigma)
    if not dof > 2.0:
        raise ConfigError(f'dof must be > 2 (inf: Gaussian), got {dof!r}')
    return (dof + 1.0) * dof / ((dof + 3.0) * (dof - 2.0) * sigma * sigma)


def singer_step(dt: float, tau: float, accel_std: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (F, Q) of one axis (position, velocity, acceleration) over dt [s].

    a' = -a / tau + w with white w of density 2 accel_std^2 / tau, so that a keeps the
    stationary standard deviation ``accel_std`` [m/s^2]; tau [s] is its correlation time.
    """
    e = math.exp(-dt / tau)
    f = np.array([[1.0, dt, tau * tau * (dt / tau - 1.0 + e)],
                  [0.0, 1.0, tau * (1.0 - e)],
                  [0.0, 0.0, e]])
    q = np.zeros((3, 3))
    for s, w in zip(_GL_S * dt, _GL_W * dt):
        es = math.exp(-s / tau)
        g = np.array([tau * tau * (s / tau - 1.0 + es), tau * (1.0 - es), es])
        q += w * np.outer(g, g)
    return f, q * (2.0 * accel_std * accel_std / tau)


def matched_accel_std(t: np.ndarray, target: np.ndarray) -> float:
    """
    Return the per-axis RMS of the target's acceleration over a run [m/s^2].

    :param t: times [s], increasing.
    :param target: (n, 4) target states x, y, theta, v.
    """
    vx = target[:, 3] * np.cos(target[:, 2])
    vy = target[:, 3] * np.sin(target[:, 2])
    ax, ay = np.gradient(vx, t), np.gradient(vy, t)
    return max(float(np.sqrt(0.5 * np.mean(ax * ax + ay * ay))), ACCEL_FLOOR)


def rate_bound(t: np.ndarray, pursuer: np.ndarray, target: np.ndarray, *,
               information: float, accel_std: float, accel_time: float = 5.0,
               prior_position_std: float | None = None,
               prior_speed_std: float = 1.0, error_std: float = 0.0,
               error_time: float = 1.0) -> np.ndarray:
    """
    Return the PCRB on d' [m/s, a standard deviation] after each reading.

    With ``error_std`` > 0 the readings also carry a correlated error, a Gauss-Markov
    process of that stationary standard deviation [m] and time constant
    ``error_time`` [s] (as ``calibrate`` measures it; a seventh state), and
    ``information`` is then that of the white part alone.

    :param t: reading times [s], increasing.
    :param pursuer: (n, 4) the pursuer's true x, y, theta, v at those times.
    :param target: (n, 4) the target's true x, y, theta, v at those times.
    :param information: Fisher information of one reading [1/m^2]
        (:func:`reading_information`).
    :param accel_std: the target's acceleration spread per axis [m/s^2].
    :param accel_time: its correlation time tau [s].
    :param prior_position_std: what is known of the target's position before the
        first reading, per axis [m] (default: the first range, bearing unknown).
    :param prior_speed_std: likewise for its velocity [m/s].
    """
    positive('information', information)
    accel_std = max(nonnegative('accel_std', accel_std), ACCEL_FLOOR)
    tau = positive('accel_time', accel_time)
    error = nonnegative('error_std', error_std)
    error_tau = positive('error_time', error_time)
    n = len(t)
    if n == 0:
        return np.zeros(0)
    m = 7 if error > 0.0 else 6
    d, rh, _, _, grad_xy = _rate_gradients(pursuer, target)
    # state order: x, y, vx, vy, ax, ay (, e); d' = r_hat . (v2 - v1) with r = p2 - p1
    grad = np.zeros((n, m))
    grad[:, :2] = grad_xy
    grad[:, 2:4] = -rh
    h = np.zeros((n, m))
    h[:, :2] = -rh
    pos = (float(d[0]) if prior_position_std is None
           else positive('prior_position_std', prior_position_std))
    speed = positive('prior_speed_std', prior_speed_std)
    prior = [pos, pos, speed, speed, accel_std, accel_std]
    if error > 0.0:
        h[:, 6] = 1.0                       # the reading is the range plus the error
        prior.append(error)
    steps: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def step(k: int) -> tuple[np.ndarray, np.ndarray]:
        dt = round(float(t[k] - t[k - 1]), 9)
        if dt not in steps:
            f1, q1 = singer_step(dt, tau, accel_std)
            f, q = np.zeros((m, m)), np.zeros((m, m))
            for axis in (0, 1):
                idx = [axis, axis + 2, axis + 4]
                f[np.ix_(idx, idx)], q[np.ix_(idx, idx)] = f1, q1
            if error > 0.0:
                rho = math.exp(-dt / error_tau)
                f[6, 6], q[6, 6] = rho, error * error * (1.0 - rho * rho)
            steps[dt] = f, q
        return steps[dt]
    return _pcrb(t, np.diag(np.array(prior) ** 2), h, grad, information, step)


def _pcrb(t: np.ndarray, prior: np.ndarray, h: np.ndarray, grad: np.ndarray,
          information: float,
          step: Callable[[int], tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """
    Run the PCRB recursion (Tichavsky et al.); return the d' bound per reading.

    In covariance form, P = J^-1: P <- F P F^T + Q between readings, and a reading's
    information I h h^T enters by the matrix inversion lemma,
    P <- P - I (P h)(P h)^T / (1 + I h^T P h): the information recursion of the
    module docstring without inverting a matrix (and valid for a singular Q).

    :param prior: the prior covariance of the state at the first reading (J_0^-1).
    :param h: (n, m) the range's gradient in the state at each reading.
    :param grad: (n, m) d''s gradient in the state at each reading.
    :param step: k -> (F, Q) of the target's motion from reading k - 1 to k.
    """
    if len(t) > 1 and not np.all(np.diff(t) > 0.0):
        raise ConfigError('reading times must increase')
    out = np.empty(len(t))
    p = prior
    for k in range(len(t)):
        if k:
            f, q = step(k)
            p = np.dot(np.dot(f, p), f.T) + q
        hk = h[k]
        ph = np.dot(p, hk)
        p = p - (information / (1.0 + information * float(np.dot(hk, ph)))) * (ph[:, None] * ph)
        p = 0.5 * (p + p.T)
        g = grad[k]
        out[k] = math.sqrt(max(float(np.dot(np.dot(g, p), g)), 0.0))
    return out


def _rate_gradients(pursuer: np.ndarray, target: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return d, r_hat, relative velocity u, d' and the gradient of d' in the target's x, y."""
    p2, p1 = pursuer[:, :2], target[:, :2]
    r = p2 - p1
    d = np.hypot(r[:, 0], r[:, 1])
    if not np.all(d > 0.0):
        raise ConfigError('the range must stay > 0 for the rate bound')
    rh = r / d[:, None]
    u = (pursuer[:, 3:4] * np.c_[np.cos(pursuer[:, 2]), np.sin(pursuer[:, 2])]
         - target[:, 3:4] * np.c_[np.cos(target[:, 2]), np.sin(target[:, 2])])
    rate = np.sum(rh * u, axis=1)
    return d, rh, u, rate, -(u - rh * rate[:, None]) / d[:, None]


def matched_turn_densities(t: np.ndarray, target: np.ndarray,
                           horizon: float = 5.0) -> tuple[float, float]:
    """
    Return random-walk densities (speed [m^2/s^3], turn rate [1/s^3]) matched to a run.

    A random walk of density q changes by q T in variance over T seconds: q is the
    mean square change of the target's speed (turn rate) over ``horizon`` s of the
    run, divided by it; at least :data:`DENSITY_FLOOR`.
    """
    horizon = positive('horizon', horizon)
    w = np.gradient(np.unwrap(target[:, 2]), t)
    v = target[:, 3]
    later = np.searchsorted(t, t + horizon)
    ok = later < len(t)
    if not ok.any():
        return DENSITY_FLOOR, DENSITY_FLOOR
    dv, dw = v[later[ok]] - v[ok], w[later[ok]] - w[ok]
    return (max(float(np.mean(dv * dv)) / horizon, DENSITY_FLOOR),
            max(float(np.mean(dw * dw)) / horizon, DENSITY_FLOOR))


def _turn_steps(dt: np.ndarray, v: np.ndarray, theta: np.ndarray, q_speed: float,
                q_turn: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (F, Q), each (n, 5, 5), of the target (x, y, v, theta, w) over each dt [s].

    x' = v cos(theta), y' = v sin(theta), theta' = w; v and w random walks; each
    step linearised at its own (v, theta). The linearised A is nilpotent (A^3 = 0),
    so exp(A s) = I + A s + A^2 s^2 / 2 exactly and the noise integral is a
    polynomial, exact by 5-point Gauss-Legendre.
    """
    n = len(dt)
    c, s = np.cos(theta), np.sin(theta)
    a = np.zeros((n, 5, 5))
    a[:, 0, 2], a[:, 0, 3], a[:, 1, 2], a[:, 1, 3], a[:, 3, 4] = c, -v * s, s, v * c, 1.0
    a2 = a @ a
    eye = np.eye(5)
    dt3 = dt[:, None, None]
    q = np.zeros((n, 5, 5))
    for x, w in zip(_GL_S, _GL_W):          # nodes and weights on [0, 1], scaled by dt
        xs = x * dt[:, None]
        for col, density in ((2, q_speed), (4, q_turn)):   # where the noise enters exp(A x)
            phi = eye[col] + a[:, :, col] * xs + a2[:, :, col] * (0.5 * xs * xs)
            q += (density * w) * dt3 * (phi[:, :, None] * phi[:, None, :])
    return eye + a * dt3 + a2 * (0.5 * dt3 * dt3), q


def turn_rate_bound(t: np.ndarray, pursuer: np.ndarray, target: np.ndarray, *,
                    information: float, speed_density: float, turn_density: float,
                    prior_position_std: float | None = None, prior_speed_std: float = 1.0,
                    prior_turn_std: float = 1.0) -> np.ndarray:
    """
    Return the PCRB on d' [m/s, a standard deviation] under the turn-rate prior.

    The target (x, y, v, theta, w): a unicycle whose speed and turn rate are random
    walks of densities ``speed_density`` [m^2/s^3] and ``turn_density`` [1/s^3]
    (:func:`matched_turn_densities`), linearised along its true path. Arguments as
    :func:`rate_bound`; its heading is unknown at first (prior standard deviation pi),
    its turn rate known to ``prior_turn_std`` [rad/s].
    """
    positive('information', information)
    q_speed = max(nonnegative('speed_density', speed_density), DENSITY_FLOOR)
    q_turn = max(nonnegative('turn_density', turn_density), DENSITY_FLOOR)
    n = len(t)
    if n == 0:
        return np.zeros(0)
    d, rh, _, _, grad_xy = _rate_gradients(pursuer, target)
    heading, speed = target[:, 2], target[:, 3]
    c, s = np.cos(heading), np.sin(heading)
    # d' = r_hat . (v2 - v (cos theta, sin theta)) with r = p2 - p1
    grad = np.zeros((n, 5))
    grad[:, :2] = grad_xy
    grad[:, 2] = -(rh[:, 0] * c + rh[:, 1] * s)
    grad[:, 3] = -speed * (-rh[:, 0] * s + rh[:, 1] * c)
    h = np.zeros((n, 5))
    h[:, :2] = -rh
    pos = (float(d[0]) if prior_position_std is None
           else positive('prior_position_std', prior_position_std))
    prior = np.diag(np.array([pos, pos, positive('prior_speed_std', prior_speed_std),
                              math.pi, positive('prior_turn_std', prior_turn_std)]) ** 2)
    f, q = _turn_steps(np.diff(t), speed[:-1], heading[:-1], q_speed, q_turn)
    return _pcrb(t, prior, h, grad, information, lambda k: (f[k - 1], q[k - 1]))


class RateBound(NamedTuple):
    """
    A run's d' error against the bound (RMS over the window) [m/s], and its target prior.

    ``prior``: 'singer' (``accel_std`` [m/s^2] per axis, correlation time
    ``accel_time`` [s]) or 'turn' (``accel_std`` then holds the turn-rate density
    [1/s^3], ``accel_time`` the matching horizon [s]).
    """

    estimate_rms: float
    bound_rms: float
    accel_std: float
    accel_time: float
    prior: str = 'singer'

    @property
    def ratio(self) -> float:
        """Return estimate RMS / bound RMS (>= 1 for any estimator, bar the path's luck)."""
        return self.estimate_rms / self.bound_rms


def reading_samples(result: SimResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a run's sensor sample times [s] with both true states there (the bound's path)."""
    ticks = result.t * result.scenario.sensor.rate_hz
    rows = np.abs(ticks - np.round(ticks)) < 1e-6
    return result.t[rows], result.pursuer[rows], result.target[rows]


def rate_bound_of(result: SimResult, *, accel_time: float = 5.0,
                  window: float = 50.0, prior: str = 'singer') -> RateBound:
    """
    Return the d' error of a run's decisions and the PCRB, both over its last ``window`` s.

    ``prior``: one of :data:`PRIORS`; ``accel_time`` is Singer's correlation time, or
    the turn prior's matching horizon.

    The decisions' d' is compared with the true d' at the time it is for (one
    ``command_lead`` ahead on a lagging base: then it is a prediction, which the
    filtering bound still bounds from below).
    """
    sc = result.scenario
    if sc.exact_rate:
        raise ConfigError("the rate bound compares an estimate: this run was fed the true d'")
    if not sc.sensor.noise_std > 0.0:
        raise ConfigError('the rate bound needs a noisy sensor (sensor.noise_std > 0)')
    info = reading_information(sc.sensor.noise_std, sc.sensor.noise_dof)
    t = result.t
    tr, pursuer, target = reading_samples(result)
    if prior == 'singer':
        accel = matched_accel_std(t, result.target)
        bound = rate_bound(tr, pursuer, target, information=info, accel_std=accel,
                           accel_time=accel_time)
    elif prior == 'turn':
        q_speed, accel = matched_turn_densities(t, result.target, accel_time)
        bound = turn_rate_bound(tr, pursuer, target, information=info,
                                speed_density=q_speed, turn_density=accel)
    else:
        raise ConfigError(f'prior must be one of {", ".join(PRIORS)}, got {prior!r}')
    lead = make_estimator(sc.estimator, **dict(sc.estimator_settings)).command_lead
    rate_then = np.interp(t + lead, t, result.true_rate())
    err = result.d_dot_hat - rate_then
    late = t >= t[-1] - window
    used = late & np.isfinite(err) & (t + lead <= t[-1])
    tail = tr >= t[-1] - window
    return RateBound(float(np.sqrt(np.mean(err[used] ** 2))),
                     float(np.sqrt(np.mean(bound[tail] ** 2))), accel, float(accel_time), prior)
