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
:class:`~.turn_input.TurnInputSchedule` of N runs at once, for a base whose turn lags.

The sweeps sample the odometry and the readings in lockstep and command one lead
after each reading, so the events' times are shared by the runs; their values
(the turn rate w0 the lag starts from, the command u, the speed v) are arrays, one
entry a run. A run that skipped an event (a refused reading commands nothing) is
not among its ``member`` runs. Each run has its own last reading: the runs whose
last reading and events agree form a group (:meth:`BatchTurnInput.groups`) that
shares the pieces of :meth:`BatchTurnInput.pieces`, each piece's input
``g + decay exp(-s / lag)`` with arrays g and decay. Every value comes from the
scalar schedule's own expressions, element by element (``math.exp`` of the
shared exponents), so ``test/test_turning_batch.py`` holds the filters it feeds
equal to the scalar ones, bit for bit.
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

from .turn_input import TurnInputSchedule

__all__ = ['BatchEvent', 'BatchTurnInput', 'Piece']


class BatchEvent:
    """From time t [s] (shared): turn rate w0 going to u with the lag, speed v; its runs."""

    __slots__ = ('t', 'w0', 'u', 'v', 'member')

    def __init__(self, t: float, w0: np.ndarray, u: np.ndarray, v: np.ndarray,
                 member: np.ndarray) -> None:
        """Hold the event's values (one entry a run) and the runs that have it."""
        self.t, self.w0, self.u, self.v, self.member = t, w0, u, v, member


class Piece(NamedTuple):
    """tau [s] of input ``g + decay exp(-s / lag)`` (one entry a run of the group)."""

    tau: float
    g: np.ndarray
    decay: np.ndarray


class BatchTurnInput:
    """
    The pursuer's turning of N runs from each run's last reading on (turn lag > 0).

    :param n: the runs.
    :param turn_lag: the base's turn-rate time constant [s] (> 0).
    """

    def __init__(self, n: int, turn_lag: float) -> None:
        """Start as the scalar schedule: the turn held at 0, nothing queued, no reading."""
        assert turn_lag > 0.0, 'the batch schedule is for a lagging turn'
        self.n, self.lag = n, turn_lag
        # the event in force at each run's last reading (hold: its w0 is held)
        self.t, self.w0, self.u, self.v = (np.zeros(n) for _ in range(4))
        self.hold = np.ones(n, dtype=bool)
        self.last = np.full(n, -math.inf)     # each run's last reading [s] (-inf: none yet)
        self.events: list[BatchEvent] = []    # after some run's last reading, by time
        self.overflow = False                 # more queued than the scalar schedule keeps

    def _exp(self, since: np.ndarray) -> np.ndarray:
        """Return ``math.exp(-max(0, since) / lag)`` of each run (few distinct values)."""
        values, index = np.unique(since, return_inverse=True)
        e = np.array([math.exp(-max(0.0, s) / self.lag) for s in values.tolist()])
        return e[index.reshape(-1)]

    def event_at(self, t: float, rows: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return (t, w0, u, v, hold) of the event in force at t [s] for the runs ``rows``."""
        out = [a[rows].copy() for a in (self.t, self.w0, self.u, self.v, self.hold)]
        last = self.last[rows]
        for e in self.events[:bisect.bisect_right([e.t for e in self.events], t)]:
            mine = e.member[rows] & (e.t > last)
            if mine.any():
                out[0] = np.where(mine, e.t, out[0])
                for k, a in ((1, e.w0), (2, e.u), (3, e.v)):
                    out[k] = np.where(mine, a[rows], out[k])
                out[4] = out[4] & ~mine
        return tuple(out)

    def turn_rate(self, ev: tuple[np.ndarray, ...], t: float) -> np.ndarray:
        """Return the turn rate [rad/s] the events ``ev`` (of :meth:`event_at`) give at t."""
        ev_t, w0, u, _, hold = ev
        return np.where(hold, w0, u + (w0 - u) * self._exp(t - ev_t))

    def _add(self, t: float, w0: np.ndarray, u: np.ndarray, v: np.ndarray,
             member: np.ndarray) -> None:
        """Queue an event of the runs ``member`` (after every run's last reading)."""
        assert not (member & (self.last >= t)).any(), 'an event at or before a reading'
        at = bisect.bisect_right([e.t for e in self.events], t)
        self.events.insert(at, BatchEvent(t, w0, u, v, member))
        if len(self.events) > TurnInputSchedule.MAX_EVENTS:
            self.overflow = True

    def odometry(self, t: float, v: np.ndarray, w: np.ndarray) -> None:
        """Take every run's measured speed v [m/s] and turn rate w [rad/s] from t [s]."""
        rows = np.arange(self.n)
        ev = self.event_at(t, rows)
        if np.isinf(self.last).all():        # before the first reading: it holds from t
            self.t[:], self.w0[:], self.u[:], self.v[:] = t, w, ev[2], v
            self.hold[:] = False
            self.events = [e for e in self.events if e.t > t]
            return
        self._add(t, np.asarray(w, dtype=float).copy(), ev[2], np.asarray(v, dtype=float).copy(),
                  np.ones(self.n, dtype=bool))

    def command(self, t: float, speed: float, u: np.ndarray, rows: np.ndarray,
                odometry: bool) -> None:
        """Take the command of the runs ``rows`` from t [s]: turn rate u [rad/s] (their own)."""
        member = np.zeros(self.n, dtype=bool)
        member[rows] = True
        w0, uu, v = np.zeros(self.n), np.zeros(self.n), np.zeros(self.n)
        ev = self.event_at(t, rows)
        w0[rows] = self.turn_rate(ev, t)
        uu[rows] = u[rows]
        v[rows] = ev[3] if odometry else speed
        self._add(t, w0, uu, v, member)

    def groups(self, rows: np.ndarray, t: float) -> list[np.ndarray]:
        """Split ``rows`` into groups that share their last reading and their events up to t."""
        last = self.last[rows]
        window = [e for e in self.events if last.min() < e.t < t]
        keys = np.column_stack([last] + [e.member[rows] & (e.t > last) for e in window])
        if (keys == keys[0]).all():
            return [rows]
        _, index = np.unique(keys, axis=0, return_inverse=True)
        index = index.reshape(-1)
        return [rows[index == k] for k in range(int(index.max()) + 1)]

    def pieces(self, rows: np.ndarray, t: float) -> list[Piece]:
        """
        Return the input of the group ``rows`` from its last reading to t [s], as pieces.

        The scalar :meth:`~.turn_input.TurnInputSchedule.segments`, the runs of one
        group (:meth:`groups`) at once.
        """
        t0 = float(self.last[rows[0]])
        ev_t, w0, u, v, hold = (a[rows] for a in (self.t, self.w0, self.u, self.v, self.hold))
        out: list[Piece] = []
        bounds: list[BatchEvent | None] = [
            e for e in self.events if t0 < e.t < t and e.member[rows[0]]]
        for nxt in bounds + [None]:
            t1 = t if nxt is None else max(t0, nxt.t)
            if t1 > t0:
                left = (w0 - u) * self._exp(t0 - ev_t)
                out.append(Piece(t1 - t0, np.where(hold, v * w0, v * u),
                                 np.where(hold, 0.0, v * left)))
                t0 = t1
            if nxt is not None:
                ev_t = np.full(rows.size, nxt.t)
                w0, u, v = nxt.w0[rows], nxt.u[rows], nxt.v[rows]
                hold = np.zeros(rows.size, dtype=bool)
        return out

    def advance(self, t: float, rows: np.ndarray) -> None:
        """Make t [s] the last reading of the runs ``rows``: the event then becomes theirs."""
        ev = self.event_at(t, rows)
        w = self.turn_rate(ev, t)
        hold = ev[4]
        self.t[rows] = np.where(hold, ev[0], t)
        self.w0[rows] = np.where(hold, ev[1], w)
        self.u[rows], self.v[rows], self.hold[rows] = ev[2], ev[3], hold
        self.last[rows] = t
        first = self.last.min()
        self.events = [e for e in self.events if e.t > first]

    def start(self, t: float) -> None:
        """Take the first reading of every run at t [s] (the filter starts; nothing advances)."""
        self.last[:] = t
