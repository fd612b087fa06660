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
The default estimator: a Kalman filter that knows the pursuer's own turning.

Under the sign law most of d'' is the pursuer's own doing: with r_hat the unit
vector from the target to the pursuer and n the pursuer's left normal,

    d'' = (|v_2 - v_1|^2 - d'^2) / d + r_hat . a_2 - r_hat . a_1
        = b + c * (v_2 u_2)

where v_2 u_2 is the pursuer's own lateral acceleration (speed times turn rate:
known from its commands, or measured by its odometry), c = r_hat . n in [-1, 1]
is how much of it the range feels, and b collects everything else (the relative
speed's centripetal part and the target's own, bounded, acceleration). A
bang-bang turn rate flips d'' by 2 v_2 umax_2 |c| at every switch, which a
constant-velocity filter on d can only follow with a huge process noise (and
then passes the range noise to d'). Here the flip is explained by the known
input; b and c change slowly (random walks), so the filter can average the
noise over a long memory. The state (d, d', b, c) is linear given the input,
so this is an exact linear Kalman filter: no bearing, no bank of hypotheses.

Real sensors: innovations beyond ``huber_k`` standard deviations are clipped;
those beyond ``jump_k`` are not used (a heavy-tailed error) while the model
coasts on the known input. With ``burst_detection``, a step of the readings (d
itself cannot make one) is explained and the readings since it began processed
again: upwards it is a non-line-of-sight burst (a bias state takes the offset
until the readings fit the range without it better than with it, a sequential
log-likelihood-ratio test, or for ``bias_timeout`` seconds at most), downwards
the range really moved. The controller's outlier gate hands such steps to this
filter (:attr:`explains_steps`) and compares readings with
:meth:`predict_reading` (the bias included). Readings
that keep disagreeing without agreeing for ``rescue_after`` seconds are taken
with the range and rate uncertainty re-opened.

In parts: the input schedule (:class:`~.turn_input.TurnInputSchedule`, the
pursuer's own turning between readings), the step/burst detector
(:meth:`TurnAwareKalman._step_kind`, :meth:`TurnAwareKalman._detect_step`, with the
typed records :class:`Held` and :class:`StepReading`) and the Huber-clipped update
(:meth:`TurnAwareKalman._update`); :meth:`TurnAwareKalman._correct` runs them in turn.
"""

from __future__ import annotations

from collections import deque
from functools import lru_cache
import math
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np

from .base import RangeEstimate, RangeRateEstimator, Setting
from .consistency import NoiseMonitor
from .ego import EgoMotion
from .turn_input import TurnInputSchedule
from ..errors import ConfigError
from ..validate import nonnegative, POSITIVE, positive

__all__ = ['Held', 'StepReading', 'TurnAwareKalman']

F = TypeVar('F', float, np.ndarray)     # a float, or an array of runs (the batch form)

# 3-point Gauss-Legendre on [0, 1]: exact for the degree-4 polynomials of the noise integral
_GAUSS_S = np.array([0.5 - math.sqrt(0.15), 0.5, 0.5 + math.sqrt(0.15)])
_GAUSS_W = np.array([5.0, 8.0, 5.0]) / 18.0
# 5-point Gauss-Legendre on [0, 1], as floats: the lag's noise integrals
_GL5_X, _GL5_WX = np.polynomial.legendre.leggauss(5)
_GL5_S = tuple(float(v) for v in 0.5 * (_GL5_X + 1.0))
_GL5_W = tuple(float(v) for v in 0.5 * _GL5_WX)


def _input_transition(tau: float, g1: float, g2: float) -> np.ndarray:
    """
    Return F over tau [s] for d'' = b + g c, b' = c' = 0, bias' = 0, given g's integrals.

    ``g1`` = int_0^tau g and ``g2`` = int_0^tau (tau - s) g(s) ds: what c adds to d'
    and to d over the piece (for a constant g, g tau and g tau^2 / 2).
    """
    return np.array([[1.0, tau, 0.5 * tau * tau, g2, 0.0],
                     [0.0, 1.0, tau, g1, 0.0],
                     [0.0, 0.0, 1.0, 0.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 0.0, 1.0]])


@lru_cache(maxsize=512)
def _transition(g: float, tau: float) -> np.ndarray:
    """Return exp(A tau) for a constant input g (A nilpotent: :func:`_input_transition`)."""
    out = _input_transition(tau, g * tau, g * (0.5 * tau * tau))
    out.flags.writeable = False          # cached: shared by every caller
    return out


@lru_cache(maxsize=512)
def _noise(g: float, tau: float, q: tuple[float, ...]) -> np.ndarray:
    """Return int_0^tau exp(A s) diag(q) exp(A s)^T ds (exact quadrature), q = (0, q_a, ...)."""
    out = np.zeros((5, 5))
    root = np.sqrt(np.array(q))[None, :]
    for s, w in zip(_GAUSS_S * tau, _GAUSS_W * tau):
        f = _transition(g, s) * root
        out += w * (f @ f.T)
    out.flags.writeable = False
    return out


def _decayed(y: float) -> float:
    """Return y - 1 + exp(-y) (>= 0), without its cancellation for small y."""
    if y < 1e-2:
        return y * y * (0.5 - y * (1.0 / 6.0 - y * (1.0 / 24.0 - y / 120.0)))
    return y + math.expm1(-y)


def _lag_integrals(tau: float, g: F, decay: F, lag: float, x: float) -> tuple[F, F]:
    """
    Return G1 = int_x^tau g and G2 = int_x^tau (tau - r) g(r) dr for g = g + decay exp(-r / lag).

    In closed form: what the input adds to d' and d from time x [s] of the piece to its end
    (``g`` and ``decay`` floats, or arrays of runs).
    """
    h = tau - x
    e = math.exp(-x / lag)
    y = h / lag
    return (g * h - decay * lag * e * math.expm1(-y),
            0.5 * g * h * h + decay * lag * lag * e * _decayed(y))


def _lag_transition(tau: float, g: float, decay: float, lag: float) -> np.ndarray:
    """Return the exact F over tau [s] of an input g + decay exp(-s / lag) (a lagging turn)."""
    return _input_transition(tau, *_lag_integrals(tau, g, decay, lag, 0.0))


def _lag_moments(tau: float, g: F, decay: F, lag: float) -> tuple[F, F, F, F, F]:
    """
    Return the integrals over a piece of G1, G2, G1^2, G1 G2, G2^2 (:func:`_lag_integrals`).

    5-point Gauss-Legendre on pieces no longer than the lag (the integrand is an
    exponential polynomial: converged to rounding). ``g`` and ``decay`` may be floats
    or arrays of runs (the batch form): the same operations, in the same order.
    """
    n = min(64, max(1, math.ceil(tau / lag)))
    width = tau / n
    zero: Any = 0.0                 # becomes an array at the first sum, for arrays
    i1 = i2 = i11 = i12 = i22 = zero
    for k in range(n):
        for node, weight in zip(_GL5_S, _GL5_W):
            a, b = _lag_integrals(tau, g, decay, lag, (k + node) * width)
            w = weight * width
            i1 += w * a
            i2 += w * b
            i11 += w * a * a
            i12 += w * a * b
            i22 += w * b * b
    return i1, i2, i11, i12, i22


# the entries of a lagging piece's Q that are not zero (one triangle), as _lag_noise gives them
LAG_Q_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2), (0, 3), (1, 3), (3, 3))


def _lag_noise(tau: float, q: tuple[float, ...],
               moments: tuple[F, F, F, F, F]) -> tuple[F | float, ...]:
    """
    Return the entries :data:`LAG_Q_ENTRIES` of Q over tau [s] of a lagging piece.

    The white parts of d'' and b are polynomials in tau; the coupling noise enters
    through (G2, G1), whose integrals are ``moments`` (:func:`_lag_moments`).
    """
    i1, i2, i11, i12, i22 = moments
    _, qa, qb, qc, _ = q
    t2, t3 = tau * tau, tau * tau * tau
    return (qa * t3 / 3.0 + qb * t3 * t2 / 20.0 + qc * i22,
            qa * t2 / 2.0 + qb * t2 * t2 / 8.0 + qc * i12,
            qa * tau + qb * t3 / 3.0 + qc * i11,
            qb * t3 / 6.0, qb * t2 / 2.0, qb * tau,
            qc * i2, qc * i1, qc * tau)


def _lag_motion(tau: float, g: float, decay: float, lag: float,
                q: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (F, Q) over tau [s] of an input g + decay exp(-s / lag) (a lagging turn).

    F is exact (:func:`_lag_transition`), Q from :func:`_lag_noise`.
    """
    out = np.zeros((5, 5))
    for (i, j), value in zip(LAG_Q_ENTRIES, _lag_noise(tau, q, _lag_moments(tau, g, decay, lag))):
        out[i, j] = out[j, i] = value
    return _lag_transition(tau, g, decay, lag), out


class Held(NamedTuple):
    """A reading kept so it can be processed again once a step is decided."""

    n: int                 # its number
    f: np.ndarray          # transition from the reading before
    q: np.ndarray          # and its process noise
    x_before: np.ndarray   # the state after the reading before
    p_before: np.ndarray   # and its covariance
    d: float               # the reading [m]


class StepReading(NamedTuple):
    """One reading of a candidate step of the readings (a burst, its end, a jump)."""

    n: int                 # its number
    kind: str              # 'up', 'down' (beyond +-STEP_K sigma) or 'end' (of a burst)
    nu: float              # its innovation [m]
    llr: float             # the run's log-likelihood ratio of 'no bias' so far


class TurnAwareKalman(RangeRateEstimator):
    """
    Kalman filter on (d, d', b, c) with the pursuer's lateral acceleration v_2 u_2 as input.

    :param measurement_std: range noise standard deviation [m].
    :param accel_noise: q_a, white part of d'' the model does not explain [m^2/s^3].
    :param drift_noise: q_b, random-walk density of b [m^2/s^5].
    :param coupling_noise: q_c, random-walk density of c [1/s].
    :param max_range_rate: bound on |d'| (vmax_1 + vmax_2) for the prior [m/s].
    :param huber_k: innovations beyond this many standard deviations are clipped.
    :param jump_k: innovations beyond this many are not used (the model coasts).
    :param rescue_after: seconds of unused readings after which the filter takes them.
    :param bias_timeout: longest non-line-of-sight burst [s]; a longer offset is real.
    :param max_burst_bias: largest bias of a burst [m]; an upward step beyond it is a
        real jump of the range (a re-locked sensor, say), taken at once.
    :param burst_detection: look for level changes (non-line-of-sight bursts) at all.
    :param turn_lag: time constant of the base's turn rate [s] (0: instant, or unknown
        with odometry, whose measured turn rate is then held between samples).
    """

    name: ClassVar[str] = 'kalman_turn'
    uses_ego_motion: ClassVar[bool] = True
    settings: ClassVar[tuple[Setting, ...]] = (
        Setting('turn.accel_noise', 'accel_noise', 1e-3,
                "density of the unexplained part of d''", 'm^2/s^3', 0.0, 100.0),
        Setting('turn.drift_noise', 'drift_noise', 0.01, 'random-walk density of the drift '
                'term b', 'm^2/s^5', 0.0, 100.0),
        Setting('turn.coupling_noise', 'coupling_noise', 0.03, 'random-walk density of the '
                'coupling c', '1/s', 0.0, 100.0),
        Setting('turn.burst_detection', 'burst_detection', True, 'take a step of 3 readings '
                'beyond 2.5 sigma as a non-line-of-sight burst (a bias) while it lasts'),
        Setting('turn.max_burst_bias', 'max_burst_bias', 1.0, 'largest non-line-of-sight '
                'bias; an upward step beyond it is a real jump of the range', 'm',
                POSITIVE, 100.0),
        Setting('turn.actuator_lag', 'turn_lag', 0.0, "time constant of the base's turn rate "
                '(0: instant; with odometry, the measured turn rate is held between samples)',
                's', 0.0, 10.0),
    )
    given: ClassVar[tuple[str, ...]] = ('measurement_std', 'max_range_rate')
    JUMP_SAMPLES: ClassVar[int] = 3      # readings that must agree on a step
    STEP_K: ClassVar[float] = 2.5        # [sigma] of each innovation of a step
    BIAS_DRIFT: ClassVar[float] = 1e-3   # random-walk density of a burst's bias [m^2/s]
    END_LLR: ClassVar[float] = 6.0       # log-likelihood ratio that ends a burst

    def __init__(self, *, measurement_std: float = 0.05, accel_noise: float = 1e-3,
                 drift_noise: float = 0.01, coupling_noise: float = 0.03,
                 max_range_rate: float = 0.65, huber_k: float = 3.0, jump_k: float = 6.0,
                 rescue_after: float = 2.0, bias_timeout: float = 5.0,
                 max_burst_bias: float = 1.0,
                 burst_detection: bool = True, turn_lag: float = 0.0) -> None:
        """Create the filter; see the class docstring for the settings."""
        super().__init__()
        self.r = positive('measurement_std', measurement_std) ** 2
        self.noise = NoiseMonitor(self.r)
        self.q = np.array([0.0, nonnegative('accel_noise', accel_noise),
                           nonnegative('drift_noise', drift_noise),
                           nonnegative('coupling_noise', coupling_noise), 0.0])
        self._q_key = tuple(float(v) for v in self.q)
        self.rate_bound = positive('max_range_rate', max_range_rate)
        self.huber_k = positive('huber_k', huber_k)
        self.jump_k = positive('jump_k', jump_k)
        if self.jump_k < self.huber_k:
            raise ConfigError(f'jump_k must be >= huber_k, got {jump_k!r} < {huber_k!r}')
        self.rescue_after = positive('rescue_after', rescue_after)
        self.bias_timeout = positive('bias_timeout', bias_timeout)
        self.max_burst_bias = positive('max_burst_bias', max_burst_bias)
        self.burst_detection = bool(burst_detection)
        self.turn_lag = nonnegative('turn_lag', turn_lag)
        self.ego_motion = EgoMotion()
        self.rejected = 0
        self.rescues = 0
        self.bursts = 0
        self.restarts = 0          # numerical trouble: started afresh from a reading
        self.believed = 0          # readings taken as they are (a near target)
        self._believing = False
        self._x = np.zeros(5)
        self._p = np.zeros((5, 5))
        self._recent: deque[Held] = deque(maxlen=64)
        self._n = 0
        self._run: list[StepReading] = []     # the candidate step in progress
        self._held_from: int | None = None
        self._held_t0 = 0.0                # time of the last reading before the held ones
        self._held_rate = 0.0              # and d'_hat then
        self._bias_since: float | None = None
        self.input = TurnInputSchedule(self.turn_lag)   # the pursuer's own turning
        self._since_good: float | None = None

    # --- the pursuer's own motion ---------------------------------------------------------

    def set_ego(self, t: float, speed: float, turn_rate: float) -> None:
        """Take the pursuer's command (speed [m/s], turn rate [rad/s]) from time t [s]."""
        self.ego_motion.command(t, speed, turn_rate)
        self.input.command(float(t), float(speed), float(turn_rate),
                           self.ego_motion.has_odometry, self._t)

    def lose_odometry(self) -> None:
        """
        Take the pursuer's own commands from the last reading on: its odometry stopped.

        The turn rate goes from the last measured one to the last command (with the
        lag, if one is set) instead of holding the last measured one.
        """
        if not self.ego_motion.has_odometry:
            return
        t = self._t
        self.ego_motion.lose_odometry(t)
        if t is not None:
            speed, u = self.ego_motion.last_command
            self.input.command(float(t), speed, u, False, t)

    @property
    def dropped_inputs(self) -> int:
        """Return how many queued inputs far ahead of the readings were dropped."""
        return self.input.dropped

    def set_odometry(self, t: float, x: float, y: float, theta: float, v: float,
                     w: float) -> None:
        """Take the pursuer's odometry at time t [s]: its v and w drive the input from then on."""
        self.ego_motion.odometry(t, x, y, theta, v, w)
        if math.isfinite(v) and math.isfinite(w) and math.isfinite(t):
            self.input.odometry(float(t), float(v), float(w), self._t)

    def set_noise_std(self, std: float) -> None:
        """Assume range noise of standard deviation ``std`` [m] from the next sample on."""
        self.r = positive('measurement_std', std) ** 2
        self.noise.reset(self.r)

    @property
    def noise_std(self) -> float:
        """Return the range noise [m] in use: the told one, or what the data showed (larger)."""
        return math.sqrt(self.r)

    @property
    def told_noise_std(self) -> float:
        """Return the range noise [m] the filter was told."""
        return math.sqrt(self.noise.told)

    # --- estimates --------------------------------------------------------------------------

    def estimate(self) -> RangeEstimate:
        """Return the filtered range and range rate."""
        return RangeEstimate(float(self._x[0]), float(self._x[1]))

    @property
    def explains_steps(self) -> bool:
        """Tell whether level changes are judged here (with ``burst_detection``)."""
        return self.burst_detection

    def predict_reading(self, t: float) -> float:
        """Return the reading [m] expected at time t [s]: the range plus a burst's bias."""
        return self.predict(t).d + self.bias

    @property
    def command_lead(self) -> float:
        """Return the base's turn lag [s]: the controller decides that far ahead."""
        return self.turn_lag

    def relative_position(self) -> tuple[float, float] | None:
        """
        Return roughly where the target is in the pursuer's body frame [m], or None.

        The geometry of the model: the target lies at d_hat along -(r_hat . t, c) in the
        body frame, with r_hat . t ~ d'_hat / v_2 (the target's own radial speed is left
        out, so this is a sketch for display, not a measurement). None while c and d'
        say nothing of the side.
        """
        if self._t is None:
            return None
        d, rate, _, c, _ = self._x
        v2 = self.ego_motion.at(self._t).v
        s = max(-1.0, min(1.0, rate / v2)) if v2 > 0.0 else 0.0
        norm = math.hypot(s, c)
        if norm < 0.5:
            return None
        return (-d * s / norm, -d * c / norm)

    def predict(self, t: float) -> RangeEstimate:
        """Extrapolate along the known input to time t [s]."""
        if self._t is None:
            raise RuntimeError('predict() before the first sample')
        x = self._x
        if t > self._t:                  # else: no time to extrapolate over
            for tau, g, decay in self.input.segments(self._t, t):
                f = _transition(g, tau) if decay == 0.0 else \
                    _lag_transition(tau, g, decay, self.turn_lag)
                x = np.dot(f, x)
        return RangeEstimate(float(x[0]), float(x[1]))

    # --- the filter -------------------------------------------------------------------------

    def _initialise(self, d: float) -> None:
        self._x = np.array([d, 0.0, 0.0, 0.0, 0.0])
        v2 = self.rate_bound
        self._p = np.diag([self.r, v2 * v2, (v2 * v2 / max(d, 0.5)) ** 2 + 0.1, 1.0, 0.0])
        self._since_good = None
        self._recent.clear()
        self._run = []
        self._held_from = None
        self._bias_since = None

    def counters(self) -> dict[str, int]:
        """Return readings rejected, rescues, restarts and readings believed as they came."""
        return {'rejected': self.rejected, 'rescues': self.rescues, 'restarts': self.restarts,
                'believed': self.believed}

    @property
    def bias(self) -> float:
        """Return the range bias [m] of a non-line-of-sight burst in progress (0: none)."""
        return float(self._x[4]) if self._t is not None else 0.0

    def _motion(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (F, Q) from the last sample to t [s] along the known input; consume it."""
        last = self._t
        assert last is not None, '_motion() before the first sample'
        segments = self.input.segments(last, t)
        if len(segments) == 1 and self._bias_since is None:    # the common case
            (tau, g, decay), = segments
            f_tot, q_tot = self._piece(tau, g, decay)
        else:
            f_tot, q_tot = np.eye(5), np.zeros((5, 5))
            for tau, g, decay in segments:
                f, q = self._piece(tau, g, decay)
                f_tot = np.dot(f, f_tot)
                q_tot = np.dot(np.dot(f, q_tot), f.T) + q
                if self._bias_since is not None:
                    q_tot[4, 4] += self.BIAS_DRIFT * tau
        self.input.advance(t)
        return f_tot, q_tot

    def _piece(self, tau: float, g: float, decay: float) -> tuple[np.ndarray, np.ndarray]:
        """Return (F, Q) of one input piece: cached when constant, else the lag's exact."""
        if decay == 0.0:
            return _transition(g, tau), _noise(g, tau, self._q_key)
        return _lag_motion(tau, g, decay, self.turn_lag, self._q_key)

    def believe(self, t: float, d: float) -> RangeEstimate:
        """
        Take the sample d [m] at t [s] as it is: a near target is never explained away.

        A burst in progress ends, readings held for a step decision are used as they
        are, and the sample is not clipped or refused; one far from the prediction
        re-opens the range and rate uncertainty so the estimate goes to it.
        """
        if self._t is not None and t > self._t:
            if self._held_from is not None:
                self._run.clear()
                self._replay(self._t, None)
            if self._bias_since is not None:
                self._set_bias(self._x, self._p, self._t, None)
            self.believed += 1
            self._believing = True
        try:
            return self.update(t, d)
        finally:
            self._believing = False

    def _restart(self, d: float) -> None:
        """Start afresh from the reading d [m]: the covariance is no longer usable."""
        self.restarts += 1
        self._initialise(d)

    def _update(self, x: np.ndarray, p: np.ndarray, d: float,
                use: bool) -> tuple[np.ndarray, np.ndarray]:
        """Correct with the reading d [m] (innovation clipped at huber_k); ``use``: or not."""
        if not use:
            return x, p
        s = p[0, 0] + 2.0 * p[0, 4] + p[4, 4] + self.r
        k = math.inf if self._believing else self.huber_k
        nu = max(-k, min(k, (d - x[0] - x[4]) / math.sqrt(s))) * math.sqrt(s)
        ph = p[:, 0] + p[:, 4]
        gain = ph / s
        x = x + gain * nu
        p = p - gain[:, None] * ph[None, :]        # np.outer, without its wrapper
        x[3] = max(-1.0, min(1.0, x[3]))
        return x, 0.5 * (p + p.T)

    def _set_bias(self, x: np.ndarray, p: np.ndarray, t: float, bias: float | None) -> None:
        """Start a burst with this bias [m], or (None) end it."""
        p[4, :] = 0.0
        p[:, 4] = 0.0
        if bias is None:
            x[4] = 0.0
            self._bias_since = None
        else:
            x[4] = bias
            p[4, 4] = self.r / self.JUMP_SAMPLES
            if self._bias_since is None:
                self.bursts += 1
            self._bias_since = t

    def _explain(self, x: np.ndarray, p: np.ndarray, t: float, jump: float, up: bool) -> None:
        """
        Explain a level change ``jump`` [m] of the readings, which d itself cannot make.

        Up: a non-line-of-sight burst starts (a bias state takes the offset; d goes on
        along its model and consecutive biased readings still tell d'), or grows; beyond
        ``max_burst_bias`` the range really moved (rescue). Down while a burst lasts: it
        ends (a residual offset starts a new one). Down otherwise: the range really
        moved (rescue).
        """
        current = x[4] if self._bias_since is not None else 0.0
        if up and jump + current <= self.max_burst_bias:
            self._set_bias(x, p, t, jump + current)
        elif not up and self._bias_since is not None:
            self._set_bias(x, p, t, None)
        else:                           # the range itself moved
            x[0] += jump
            self._rescue(p, jump)

    def _could_move(self, jump: float, t: float) -> bool:
        """
        Tell whether an upward step ``jump`` [m] of the readings, ending at t [s], is motion.

        Since the last reading before the step the range can have grown by at most
        (max_range_rate - d'_hat) times the time elapsed beyond what the model predicted
        (the declared speeds bound d'). A step within that is motion, never a burst: at
        a low sensor rate a real approach or retreat takes a few readings and looks
        like a step. During a burst the test does not apply (a burst growing is one).
        """
        if self._bias_since is not None:
            return False
        elapsed = t - self._held_t0
        return jump <= (self.rate_bound - self._held_rate) * elapsed

    def _rescue(self, p: np.ndarray, offset: float) -> None:
        """Re-open the range and rate uncertainty: the range really moved by ``offset`` [m]."""
        self.rescues += 1
        p[0, 0] += offset * offset
        p[1, 1] += self.rate_bound ** 2

    def _replay(self, t: float, change: tuple[int, float, bool] | None) -> None:
        """
        Process the held readings again from the first of them, now decided.

        ``change`` (n, jump, up): the level change that starts at reading n.
        """
        first = self._held_from
        assert first is not None, '_replay() with nothing held'
        held = [e for e in self._recent if e.n >= first]
        x, p = held[0].x_before.copy(), held[0].p_before.copy()
        for n, f, q, _, _, d in held:
            x, p = np.dot(f, x), np.dot(np.dot(f, p), f.T) + q
            if change is not None and n == change[0]:
                self._explain(x, p, t, change[1], change[2])
            if self._bias_since is None:    # no burst: the bias stays exactly 0
                x[4] = 0.0
                p[4, :] = 0.0
                p[:, 4] = 0.0
            x, p = self._update(x, p, d, True)
        self._x, self._p = x, p
        self._held_from = None
        self._recent.clear()

    def _step_kind(self, nu: float, z: float, s: float, bias: float) -> tuple[str, float]:
        """
        Return which step the reading with innovation nu [m] (z sigma) may belong to.

        ('up' | 'down' | 'end' | '', its log-likelihood ratio). Outside a burst a step
        is beyond +-STEP_K sigma. During one its end is a sequential test of two
        hypotheses: the log-likelihood ratio of d without the bias against d with it,
        summed over the readings since the run began, stays positive and reaches
        END_LLR (a single noisy reading does not break it).
        """
        if self._bias_since is None:
            return ('up' if z > self.STEP_K else 'down' if z < -self.STEP_K else ''), 0.0
        llr = (nu * nu - (nu + bias) ** 2) / (2.0 * s)
        run = self._run
        if run and run[-1].kind == 'end':
            return ('end' if run[-1].llr + llr > 0.0 else ''), llr
        return ('end' if llr > 0.0 else 'up' if z > self.STEP_K else ''), llr

    def _detect_step(self, x: np.ndarray, p: np.ndarray, rate_before: float, t: float,
                     nu: float, z: float, s: float) -> bool:
        """
        Run the step detector on the reading at t [s]; tell whether it dealt with it.

        A step of the readings, which d itself cannot make: JUMP_SAMPLES innovations in
        a row of one kind (:meth:`_step_kind`). While a candidate run lasts its readings
        are held (the model coasts on (x, p), the prediction, so the filter does not
        adapt to the step it tests for); then they are processed again as decided, or
        as they are when the run breaks. ``rate_before``: d'_hat at the reading before.
        """
        run = self._run
        kind, llr = self._step_kind(nu, z, s, x[4])
        if kind and (not run or run[-1].kind == kind):
            total = llr + (run[-1].llr if run else 0.0)
            run.append(StepReading(self._n, kind, nu, total))
            if self._held_from is None:
                self._held_from = self._n
                self._held_t0, self._held_rate = self._last_time(), rate_before
            if len(run) >= self.JUMP_SAMPLES and (kind != 'end' or total >= self.END_LLR):
                start, jump = run[0].n, float(np.mean([e.nu for e in run]))
                run.clear()
                self._since_good = None
                up = kind == 'up' and not self._could_move(jump, t)
                self._replay(t, (start, jump, up))
                return True
            self._x, self._p = x, p     # coast on the model
            return True
        if run:                         # no step after all: use them as they are
            run.clear()
            self._replay(t, None)
            return True
        return False

    def _last_time(self) -> float:
        """Return the time of the last sample [s] (called only once there is one)."""
        last = self._t
        assert last is not None, 'no sample yet'
        return last

    def _correct(self, dt: float, d: float) -> None:
        t = self._last_time() + dt
        f, q = self._motion(t)
        x_post, p_post = self._x, self._p
        # np.dot: the same BLAS products as @, without its ufunc overhead on 5 x 5 arrays
        x, p = np.dot(f, x_post), np.dot(np.dot(f, p_post), f.T) + q
        if self._bias_since is not None and t - self._bias_since > self.bias_timeout:
            x[0] += x[4]                  # too long for a burst: the offset is real
            self._set_bias(x, p, t, None)
        s = p[0, 0] + 2.0 * p[0, 4] + p[4, 4] + self.r
        nu = d - x[0] - x[4]
        if not (s > 0.0 and math.isfinite(s) and math.isfinite(nu)):
            self._restart(d)     # the arithmetic broke down (an absurd gap or input)
            return
        z = nu / math.sqrt(s)
        if self.noise.observe(nu, s, t, d):
            self.r = self.noise.variance      # the data shows another noise: use it
        self._n += 1
        self._recent.append(Held(self._n, f, q, x_post, p_post, d))
        if self._believing:
            if abs(z) > self.jump_k:            # far from the model: the reading wins
                self._rescue(p, nu)
            self._since_good = None
            x, p = self._update(x, p, d, True)
            self._x, self._p = x, p
            return
        if self.burst_detection and self._detect_step(x, p, float(x_post[1]), t, nu, z, s):
            return
        use = abs(z) <= self.jump_k
        if use:
            self._since_good = None
        else:
            self.rejected += 1
            since = self._since_good = t if self._since_good is None else self._since_good
            if t - since >= self.rescue_after:      # disagreeing for too long: take them
                self._rescue(p, nu)
                self._since_good, use = None, True
        x, p = self._update(x, p, d, use)
        if not (np.isfinite(x).all() and p[0, 0] > 0.0 and p[1, 1] > 0.0
                and np.isfinite(p).all()):
            self._restart(d)
            return
        self._x, self._p = x, p
