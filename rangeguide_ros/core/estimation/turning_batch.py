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
:class:`~.turning.TurnAwareKalman` over N runs at once, with its decisions bit for bit.

The scalar filter (``turning.py``) stays the one the pursuer runs; this is its
second form for sweeps, held to it the way a class form is held to a procedural
one: ``test/test_turning_batch.py`` feeds both the same readings and commands and
asks every state and covariance of every run, at every reading, to be equal to
the bit. What makes that possible, and what it costs:

- F and Q come from the scalar module's own cached :func:`~.turning._transition`
  and :func:`~.turning._noise` (one call per distinct (g, tau) of the step: the
  sign law gives three turn rates), and the products are ``np.matmul`` on stacks,
  which calls the same BLAS kernel per matrix as the scalar ``np.dot`` (numpy's
  elementwise sums or ``einsum`` differ from it in the last bit on 40 % of
  products);
- the Huber-clipped update, the step detector's first readings and the noise
  monitor (:class:`~.consistency.NoiseMonitor`) are elementwise, in the scalar
  order of operations.

The path it takes, per run: the input of the commands (instant, or with a turn lag
the scalar schedule of commands one lag ahead and odometry samples, as
:class:`~.turn_input_batch.BatchTurnInput` keeps it, its pieces chained as the
scalar ``_motion`` chains them and the predictions carried along them as
``predict`` does), readings taken as they come (none believed), and the step detector
(``burst_detection``) in full: while a candidate step lasts its readings are
held while the model coasts and, when the next reading breaks the run, processed
again as they are (the scalar ``_replay``); a step decided is processed again
from its first reading with the change it makes (a non-line-of-sight burst
begins, grows or ends: the bias state; or the range really moved: a rescue);
a burst that outlasts ``bias_timeout`` is taken as a real offset. A run that
would go elsewhere (a reading refused during a burst, a candidate step longer
than :data:`HELD` readings, a restart on broken arithmetic) is marked in
:attr:`BatchTurnKalman.off` from that reading on and its figures are not to be
used: the caller runs it through the scalar filter. Squares the scalar filter
takes with ``**`` are taken with ``**`` element by element (numpy squares
differ from C's ``pow`` in the last bit on 0.1 % of values).
:func:`batch_refusal` says which filters it cannot take at all.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .base import RangeRateEstimator
from .consistency import CHI2_1_MEDIAN, chord_value
from .turn_input_batch import BatchTurnInput, Piece
from .turning import (_input_transition, _lag_integrals, _lag_moments, _lag_noise, _noise,
                      _transition, LAG_Q_ENTRIES, TurnAwareKalman)
from ..elementwise import each, square

__all__ = ['BatchTurnKalman', 'batch_refusal']

# readings a candidate step holds at most (a longer one leaves the path): a burst's end
# may take a dozen readings to reach END_LLR (at 6, 7 of 200 NLOS runs on the lagged
# plant left the path here; none at 16)
HELD = 16
UP, DOWN, END = 1, -1, 2        # the kinds of a step's reading (0: none)


def _squares(a: np.ndarray) -> np.ndarray:
    """Return ``v ** 2`` of each value, as Python (C's pow) squares it."""
    return each(square, a)


def batch_refusal(estimators: Sequence[RangeRateEstimator]) -> str:
    """Return why these fresh estimators cannot run as one batch ('' if they can)."""
    filters = [f for f in estimators if isinstance(f, TurnAwareKalman)]
    if len(filters) < len(estimators) or not filters:
        return 'an estimator other than kalman_turn'
    f0 = filters[0]
    same = ('_q_key', 'rate_bound', 'huber_k', 'jump_k', 'burst_detection', 'turn_lag',
            'max_burst_bias', 'bias_timeout', 'rescue_after')
    for f in filters:
        if any(getattr(f, k) != getattr(f0, k) for k in same):
            return 'filters whose settings differ (beyond the told noise)'
        if f.noise.window != f0.noise.window or f.noise.widen != f0.noise.widen:
            return 'noise monitors that differ'
    if not f0.burst_detection:
        return 'kalman_turn without burst_detection'
    return ''


class BatchTurnKalman:
    """
    N independent :class:`~.turning.TurnAwareKalman` filters advanced together.

    Every run takes a reading at each :meth:`update` (one time for all: the
    sweeps' sensors are sampled in lockstep); :meth:`command` gives each run's
    speed and turn rate from that reading on, as the controller's ``set_ego``.

    :param estimators: fresh scalar filters, one a run (their settings are read, not
        run): the same settings but for the told noise (:func:`batch_refusal`).
    """

    def __init__(self, estimators: Sequence[RangeRateEstimator]) -> None:
        """Take the settings of each run's scalar filter; no reading yet."""
        problem = batch_refusal(estimators)
        if problem:
            raise ValueError(f'not a batch of kalman_turn filters: {problem}')
        filters = [f for f in estimators if isinstance(f, TurnAwareKalman)]
        f0 = filters[0]
        n = self.n = len(filters)
        self._q_key = f0._q_key
        self.rate_bound, self.huber_k = f0.rate_bound, f0.huber_k
        self.max_burst_bias, self.bias_timeout = f0.max_burst_bias, f0.bias_timeout
        self.jump_k = f0.jump_k
        self.step_k, self.samples = f0.STEP_K, f0.JUMP_SAMPLES
        self.drift, self.end_llr = f0.BIAS_DRIFT, f0.END_LLR
        self.r = np.array([f.r for f in filters])            # the variance in use [m^2]
        self.told = np.array([f.noise.told for f in filters])
        self.window, self.widen = f0.noise.window, f0.noise.widen
        self.x = np.zeros((n, 5))
        self.p = np.zeros((n, 5, 5))
        self.t: float | None = None           # the last update's time [s]
        self.last = np.zeros(n)               # each run's last reading [s] (one skips some)
        self.g = np.zeros(n)                  # the input v u from the last reading on
        self._pieces: tuple[float, tuple[np.ndarray, ...]] | None = None   # t, (F, Q, ...)
        self.lag = f0.turn_lag
        # a lagging turn: the scalar schedule's events (commands one lag ahead, odometry)
        self.input = BatchTurnInput(n, self.lag) if self.lag > 0.0 else None
        self.off = np.zeros(n, dtype=bool)    # left the path: figures not to be used
        # a burst in progress (the bias is x[4]) and when it began or last grew
        self.burst = np.zeros(n, dtype=bool)
        self.burst_since = np.zeros(n)
        # the candidate step: its kind (UP, DOWN, END, 0 none), length and summed
        # log-likelihood ratio, and the readings since it began (f, q, x and p before
        # each, the reading, its innovation)
        self.kind = np.zeros(n, dtype=int)
        self.run = np.zeros(n, dtype=int)
        self.llr = np.zeros(n)
        self._hf = np.zeros((HELD, n, 5, 5))
        self._hq = np.zeros((HELD, n, 5, 5))
        self._hx = np.zeros((HELD, n, 5))
        self._hp = np.zeros((HELD, n, 5, 5))
        self._hd = np.zeros((HELD, n))
        self._hnu = np.zeros((HELD, n))       # their innovations
        self._ht0 = np.zeros(n)               # the time of the reading before the step
        # the noise monitor's window: innovations^2, state parts, chords, last readings
        self._nu2 = np.zeros((self.window, n))
        self._state = np.zeros((self.window, n))
        self._chord = np.zeros((self.window, n))
        self._seen = np.zeros(n, dtype=int)
        self._chords = np.zeros(n, dtype=int)
        self._lt, self._lz = np.zeros((2, n)), np.zeros((2, n))   # the last two readings
        self._ln = np.zeros(n, dtype=int)

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Return d_hat [m] and d'_hat [m/s] of every run at the last reading."""
        return self.x[:, 0].copy(), self.x[:, 1].copy()

    def noise_std(self) -> np.ndarray:
        """Return the range noise [m] each run uses (the told one, or what its data showed)."""
        return np.sqrt(self.r)

    def command(self, speed: np.ndarray | float, turn_rate: np.ndarray) -> None:
        """Take each run's command at the last reading: its input v u from then on."""
        assert self.input is None, 'a lagging turn takes its commands by command_at'
        self.g = np.broadcast_to(np.asarray(speed, dtype=float), (self.n,)) * turn_rate
        self._pieces = None

    def command_at(self, t: float, speed: float, turn_rate: np.ndarray, rows: np.ndarray,
                   odometry: bool) -> None:
        """
        Take the command of the runs ``rows`` from t [s] (a lagging turn: ``set_ego``).

        ``odometry``: the speed comes from the odometry (else it is ``speed`` [m/s]).
        """
        assert self.input is not None, 'command_at is for a lagging turn'
        self.input.command(t, speed, turn_rate, rows, odometry)
        self._pieces = None

    def odometry(self, t: float, v: np.ndarray, w: np.ndarray) -> None:
        """Take every run's odometry at t [s]: speed v [m/s], turn rate w [rad/s]."""
        assert self.input is not None, 'odometry drives the input of a lagging turn'
        self.input.odometry(t, v, w)
        self._pieces = None
        self.off |= self.input.overflow

    def predict_reading(self, t: float) -> np.ndarray:
        """Return the reading [m] each run expects at t [s]: the range plus a burst's bias."""
        assert self.t is not None, 'no reading yet'
        if self.input is not None:
            return self._transitions(t)[3][:, 0] + self.x[:, 4]
        f = self._transitions(t)[0]
        return np.matmul(f, self.x[:, :, None])[:, 0, 0] + self.x[:, 4]

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return d [m] and d' [m/s] of every run extrapolated to t [s] (scalar ``predict``)."""
        x = self._transitions(t, noise=False)[3] if self.input is not None else self.x
        return x[:, 0].copy(), x[:, 1].copy()

    def _transitions(self, t: float, noise: bool = True) -> tuple[np.ndarray, ...]:
        """
        Return each run's (F, Q, drift) from its last reading to t [s], and with a lag x at t.

        ``drift``: what a burst's bias adds to Q[4, 4] meanwhile. Without a lag F and Q
        come from the scalar caches; with one, pieces of the schedule are chained as the
        scalar ``_motion`` chains them, and x is carried along them as ``predict`` does.
        Kept until the next command or odometry: the gate's prediction and the update that
        follows it ask for the same ones.
        """
        if self._pieces is not None and self._pieces[0] == t:
            return self._pieces[1]
        tau = t - self.last
        if self.input is not None:
            out = self._lag_transitions(t, noise)
        else:
            f, q = np.empty((self.n, 5, 5)), np.empty((self.n, 5, 5))
            for span in np.unique(tau).tolist():         # one span, or a few after refusals
                rows = np.flatnonzero(tau == span)
                values, index = np.unique(self.g[rows], return_inverse=True)
                index = index.reshape(-1)
                f[rows] = np.stack([_transition(g, span) for g in values.tolist()])[index]
                q[rows] = np.stack([_noise(g, span, self._q_key)
                                    for g in values.tolist()])[index]
            out = (f, q, self.drift * tau)
        if noise:
            self._pieces = (t, out)
        return out

    def _lag_transitions(self, t: float, noise: bool) -> tuple[np.ndarray, ...]:
        """Return the lagging turn's (F, Q, drift, x at t): scalar ``_motion``, ``predict``."""
        assert self.input is not None
        f = np.broadcast_to(np.eye(5), (self.n, 5, 5)).copy()
        q, drift, xs = np.zeros((self.n, 5, 5)), np.zeros(self.n), self.x.copy()
        rows = np.flatnonzero(self.last < t)
        for group in (self.input.groups(rows, t) if rows.size else []):
            x = self.x[group]
            f_tot = q_tot = None
            bias = 0.0
            for piece in self.input.pieces(group, t):
                fp = self._lag_f(piece)
                x = np.matmul(fp, x[:, :, None])[:, :, 0]
                if not noise:
                    continue
                qp = self._lag_q(piece)
                if f_tot is None or q_tot is None:
                    f_tot, q_tot = fp, qp
                else:
                    f_tot = np.matmul(fp, f_tot)
                    q_tot = np.matmul(np.matmul(fp, q_tot), fp.transpose(0, 2, 1)) + qp
                bias += self.drift * piece.tau
            xs[group] = x
            if f_tot is not None and q_tot is not None:
                f[group], q[group], drift[group] = f_tot, q_tot, bias
        return f, q, drift, xs

    def _lag_f(self, p: Piece) -> np.ndarray:
        """Return F of one piece per run: ``_transition`` where constant, else the lag's."""
        const = p.decay == 0.0
        g1, g2 = _lag_integrals(p.tau, p.g, p.decay, self.lag, 0.0)
        if const.any():
            g1 = np.where(const, p.g * p.tau, g1)
            g2 = np.where(const, p.g * (0.5 * p.tau * p.tau), g2)
        f = np.broadcast_to(_input_transition(p.tau, 0.0, 0.0), (p.g.size, 5, 5)).copy()
        f[:, 0, 3], f[:, 1, 3] = g2, g1
        return f

    def _lag_q(self, p: Piece) -> np.ndarray:
        """Return Q of one piece per run: ``_noise`` where constant, else ``_lag_motion``'s."""
        q = np.zeros((p.g.size, 5, 5))
        entries = _lag_noise(p.tau, self._q_key, _lag_moments(p.tau, p.g, p.decay, self.lag))
        for (i, j), value in zip(LAG_Q_ENTRIES, entries):
            q[:, i, j] = value
            q[:, j, i] = value
        const = np.flatnonzero(p.decay == 0.0)
        if const.size:
            values, index = np.unique(p.g[const], return_inverse=True)
            q[const] = np.stack([_noise(g, p.tau, self._q_key)
                                 for g in values.tolist()])[index.reshape(-1)]
        return q

    def _initialise(self, d: np.ndarray) -> None:
        v2 = self.rate_bound
        self.x[:, 0] = d
        self.p[:, 0, 0] = self.r
        self.p[:, 1, 1] = v2 * v2
        self.p[:, 2, 2] = _squares(v2 * v2 / np.maximum(d, 0.5)) + 0.1
        self.p[:, 3, 3] = 1.0

    def update(self, t: float, d: np.ndarray, take: np.ndarray | None = None) -> None:
        """
        Take each run's reading d [m] at t [s] (after its last); mark runs that leave.

        ``take``: the runs that take this reading (the others were refused it: their
        filters stay as they are); None: all.
        """
        if self.t is None:
            self._initialise(np.asarray(d, dtype=float))
            self.t = t
            self.last[:] = t
            if self.input is not None:
                self.input.start(t)
            return
        take = np.ones(self.n, dtype=bool) if take is None else take
        assert (t > self.last[take]).all(), 'each run its readings in time order'
        f, q, drift = self._transitions(t)[:3]
        on = self.burst & take
        if on.any():                           # a burst's bias drifts
            q = q.copy()
            q[on, 4, 4] += drift[on]
        x_post, p_post = self.x, self.p
        x = np.matmul(f, x_post[:, :, None])[:, :, 0]
        p = np.matmul(np.matmul(f, p_post), f.transpose(0, 2, 1)) + q
        timeout = on & (t - self.burst_since > self.bias_timeout)
        if timeout.any():                      # too long for a burst: the offset is real
            x[timeout, 0] += x[timeout, 4]
            x[timeout, 4] = 0.0
            p[timeout, 4, :] = 0.0
            p[timeout, :, 4] = 0.0
            on = on & ~timeout
            self.burst = self.burst & ~timeout
        s = p[:, 0, 0] + 2.0 * p[:, 0, 4] + p[:, 4, 4] + self.r
        nu = d - x[:, 0] - x[:, 4]
        bad = ~((s > 0.0) & np.isfinite(s) & np.isfinite(nu))   # a scalar restart
        s_safe = np.where(bad, 1.0, s)
        z = nu / np.sqrt(s_safe)
        self._observe(nu, s, t, d, take)
        kind, llr = self._kinds(on, nu, z, s_safe, x[:, 4])
        extends = take & (kind != 0) & ((self.run == 0) | (self.kind == kind))
        # the readings since a candidate step began, this one last (the state before the
        # first of them): what a replay reads again, kept for the runs in a step
        held = np.flatnonzero(take & (extends | (self.run > 0)))
        slot = np.minimum(self.run, HELD - 1)[held]
        self._hf[slot, held], self._hq[slot, held] = f[held], q[held]
        self._hd[slot, held], self._hnu[slot, held] = d[held], nu[held]
        first = np.flatnonzero(extends & (self.run == 0))
        self._hx[0, first], self._hp[0, first] = x_post[first], p_post[first]
        total = llr + np.where(self.run > 0, self.llr, 0.0)
        self._ht0 = np.where(extends & (self.run == 0), self.last, self._ht0)
        length = self.run + 1
        step = (extends & (length >= self.samples)
                & ((kind != END) | (total >= self.end_llr)))      # a step decided
        jump = self._hnu[0].copy()             # np.mean of its innovations, in its order
        for j in range(1, min(HELD, int(length.max()))):
            jump = np.where(j < length, jump + self._hnu[j], jump)
        jump = jump / length
        motion = ~on & (jump <= (self.rate_bound - self._hx[0, :, 1]) * (t - self._ht0))
        refused = (kind == 0) & (self.run == 0) & ~(np.abs(z) <= self.jump_k)
        self.off |= take & (bad | refused | (extends & ~step & (length >= HELD)))
        step &= ~self.off
        extends &= ~self.off & ~step           # a run off the path is no longer followed
        breaks = take & ~extends & (self.run > 0) & ~self.off
        # coast (a candidate step goes on: the prediction is the state), or update;
        # a run that did not take the reading stays as it was
        new_x, new_p = self._update(x, p, d)
        every = bool(take.all())
        x_out = np.where(extends[:, None], x,
                         new_x if every else np.where(take[:, None], new_x, self.x))
        p_out = np.where(extends[:, None, None], p,
                         new_p if every else np.where(take[:, None, None], new_p, self.p))
        if breaks.any():      # the held readings (as they are, or from the step), this one
            rx, rp = self._replay(breaks, t, np.where(step, jump, math.nan)[breaks],
                                  ((kind == UP) & ~motion)[breaks])
            x_out[breaks], p_out[breaks] = rx, rp
        self.kind = np.where(extends, kind, np.where(take, 0, self.kind))
        self.run = np.where(extends, length, np.where(take, 0, self.run))
        self.llr = np.where(extends, total, np.where(take, 0.0, self.llr))
        finite = (np.isfinite(x_out).all(axis=1) & (p_out[:, 0, 0] > 0.0)
                  & (p_out[:, 1, 1] > 0.0) & np.isfinite(p_out).all(axis=(1, 2)))
        self.off |= take & ~finite & ~extends
        self.x, self.p, self.t = x_out, p_out, max(self.t, t)
        self.last = np.where(take, t, self.last)
        if self.input is not None:              # the scalar _motion's advance
            self.input.advance(t, np.flatnonzero(take))
            self._pieces = None

    def _kinds(self, on: np.ndarray, nu: np.ndarray, z: np.ndarray, s: np.ndarray,
               bias: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return each reading's step kind and log-likelihood ratio (the scalar ``_step_kind``).

        Outside a burst UP or DOWN beyond +-STEP_K sigma; during one END while the
        summed ratio of d without the bias against d with it stays positive, or UP.
        """
        kind = np.where(z > self.step_k, UP, np.where(z < -self.step_k, DOWN, 0))
        llr = np.zeros(self.n)
        if on.any():
            i = np.flatnonzero(on)
            llr[i] = (nu[i] * nu[i] - _squares(nu[i] + bias[i])) / (2.0 * s[i])
            ending = (self.run[i] > 0) & (self.kind[i] == END)
            kind[i] = np.where(ending, np.where(self.llr[i] + llr[i] > 0.0, END, 0),
                               np.where(llr[i] > 0.0, END, np.where(z[i] > self.step_k,
                                                                    UP, 0)))
        return kind, llr

    def _update(self, x: np.ndarray, p: np.ndarray, d: np.ndarray,
                r: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Correct every run as the scalar ``_update`` does (Huber-clipped, used)."""
        r = self.r if r is None else r
        s = p[:, 0, 0] + 2.0 * p[:, 0, 4] + p[:, 4, 4] + r
        s = np.where(s > 0.0, s, 1.0)          # runs with s <= 0 left the path already
        root = np.sqrt(s)
        k = self.huber_k
        nu = np.maximum(-k, np.minimum(k, (d - x[:, 0] - x[:, 4]) / root)) * root
        ph = p[:, :, 0] + p[:, :, 4]
        gain = ph / s[:, None]
        x = x + gain * nu[:, None]
        p = p - gain[:, :, None] * ph[:, None, :]
        x[:, 3] = np.maximum(-1.0, np.minimum(1.0, x[:, 3]))
        return x, 0.5 * (p + p.transpose(0, 2, 1))

    def _replay(self, which: np.ndarray, t: float, jump: np.ndarray,
                up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Process the held readings of the runs ``which`` again, the reading at t [s] last.

        As they are where ``jump`` is NaN (no step after all); else a level change of
        ``jump`` [m] (``up``: one d cannot make) at the first of them, the scalar
        ``_explain``: a burst begins or grows (up, within max_burst_bias), ends (not up,
        during one), or the range moved (a rescue).
        """
        held = self.run[which] + 1                  # the held ones and this one
        x, p = self._hx[0, which].copy(), self._hp[0, which].copy()
        r = self.r[which]
        on, since = self.burst[which], self.burst_since[which]
        for j in range(int(held.max())):
            live = held > j
            f, q = self._hf[j, which], self._hq[j, which]
            nx = np.matmul(f, x[:, :, None])[:, :, 0]
            np_ = np.matmul(np.matmul(f, p), f.transpose(0, 2, 1)) + q
            if j == 0:
                change = ~np.isnan(jump)
                level = jump + np.where(on, nx[:, 4], 0.0)
                grow = change & up & (level <= self.max_burst_bias)
                end = change & ~up & on
                moved = change & ~grow & ~end
                nx[:, 0] = np.where(moved, nx[:, 0] + jump, nx[:, 0])
                np_[:, 0, 0] = np.where(moved, np_[:, 0, 0] + jump * jump, np_[:, 0, 0])
                np_[:, 1, 1] = np.where(moved, np_[:, 1, 1] + self.rate_bound ** 2,
                                        np_[:, 1, 1])
                edge = grow | end                   # the bias state set anew
                np_[edge, 4, :] = 0.0
                np_[edge, :, 4] = 0.0
                nx[:, 4] = np.where(grow, level, np.where(end, 0.0, nx[:, 4]))
                np_[:, 4, 4] = np.where(grow, r / self.samples, np_[:, 4, 4])
                on = (on | grow) & ~end
                since = np.where(grow, t, since)
            nx[~on, 4] = 0.0                        # no burst: the bias stays exactly 0
            np_[~on, 4, :] = 0.0
            np_[~on, :, 4] = 0.0
            ux, up_ = self._update(nx, np_, self._hd[j, which], r)
            x = np.where(live[:, None], ux, x)
            p = np.where(live[:, None, None], up_, p)
        self.burst[which], self.burst_since[which] = on, since
        return x, p

    def _observe(self, nu: np.ndarray, s: np.ndarray, t: float, d: np.ndarray,
                 take: np.ndarray) -> None:
        """
        Run the noise monitor of every run that takes the reading (``NoiseMonitor.observe``).

        Each run's window fills with its own readings (a refused one is not among
        them). A run whose innovation is not finite (the scalar filter restarts and
        skips it) has left the path already: its window is not to be used.
        """
        rows = np.flatnonzero(take & (self._ln == 2))
        if rows.size:              # the middle of a run's last three readings: a chord
            lt, lz = self._lt[:, rows], self._lz[:, rows]
            with np.errstate(divide='ignore', invalid='ignore'):
                chord = chord_value(lt[0], lz[0], lt[1], lz[1], t, d[rows])
            ok = (lt[0] < lt[1]) & (lt[1] < t) & np.isfinite(t - lt[0])
            rows, chord = rows[ok], chord[ok]
            self._chord[self._chords[rows], rows] = chord
            self._chords[rows] += 1
        rows = np.flatnonzero(take)
        self._lt[0, rows], self._lz[0, rows] = self._lt[1, rows], self._lz[1, rows]
        self._lt[1, rows], self._lz[1, rows] = t, d[rows]
        self._ln[rows] = np.minimum(self._ln[rows] + 1, 2)
        if rows.size == self.n and (self._seen == self._seen[0]).all():   # in step
            self._nu2[self._seen[0]] = nu * nu
            self._state[self._seen[0]] = np.maximum(0.0, s - self.r)
        else:
            seen = self._seen[rows]
            self._nu2[seen, rows] = nu[rows] * nu[rows]
            self._state[seen, rows] = np.maximum(0.0, s[rows] - self.r[rows])
        self._seen[rows] += 1
        done = np.flatnonzero(take & (self._seen >= self.window))
        if not done.size:
            return
        shown = (np.median(self._nu2[:, done].T, axis=1) / CHI2_1_MEDIAN
                 - np.median(self._state[:, done].T, axis=1))
        counts = self._chords[done]
        for count in np.unique(counts[counts >= self.window // 2]).tolist():
            same = counts == count
            chord = np.median(self._chord[:count, done[same]].T, axis=1) / CHI2_1_MEDIAN
            shown[same] = np.minimum(shown[same], chord)
        self._seen[done] = self._chords[done] = 0
        r, told = self.r[done], self.told[done]
        self.r[done] = np.where(shown > self.widen * r, shown,
                                np.where((r > told) & (shown * self.widen < r),
                                         np.maximum(told, shown), r))
