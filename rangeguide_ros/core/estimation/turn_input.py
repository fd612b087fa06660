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
The input schedule of :class:`~.turning.TurnAwareKalman`: the pursuer's own turning.

The filter's known input is g = v w, the pursuer's speed times its turn rate. Its
commands and odometry arrive as events (:class:`TurnEvent`), some ahead of the
readings; :class:`TurnInputSchedule` keeps the one in force at the last reading and
those after it, and cuts the time from the last reading to the next into pieces of
constant g (:meth:`TurnInputSchedule.segments`). With a turn lag the turn rate goes
from w0 to the command u as ``u + (w0 - u) exp(-(s - t) / lag)``: such a piece carries
the exponential itself, which the filter integrates exactly.
"""

from __future__ import annotations

import math
from typing import ClassVar, NamedTuple

__all__ = ['TurnEvent', 'TurnInputSchedule']


class TurnEvent(NamedTuple):
    """From time t [s]: turn rate w0 [rad/s] held, or going to u with the lag; speed v [m/s]."""

    t: float
    w0: float
    u: float
    v: float
    hold: bool


class TurnInputSchedule:
    """
    The pursuer's turning from the last reading on, as events in time order.

    :param turn_lag: time constant of the base's turn rate [s] (0: instant).
    """

    MAX_EVENTS: ClassVar[int] = 256      # inputs queued ahead of the readings at most

    def __init__(self, turn_lag: float) -> None:
        """Start with no turning (held at 0) and nothing queued."""
        self.turn_lag = turn_lag
        self.current = TurnEvent(0.0, 0.0, 0.0, 0.0, True)   # in force at the last reading
        self.ahead: list[TurnEvent] = []                      # after the last reading, by time
        self.dropped = 0                                      # queued events dropped (too many)

    def event_at(self, t: float) -> TurnEvent:
        """Return the event in force at time t [s]."""
        ev = self.current
        for e in self.ahead:
            if e.t > t:
                break
            ev = e
        return ev

    def turn_rate(self, ev: TurnEvent, t: float) -> float:
        """Return the turn rate [rad/s] that event ``ev`` gives at time t [s]."""
        if ev.hold:
            return ev.w0
        if self.turn_lag == 0.0:
            return ev.u
        return ev.u + (ev.w0 - ev.u) * math.exp(-max(0.0, t - ev.t) / self.turn_lag)

    def add(self, ev: TurnEvent, last: float | None) -> None:
        """Take an event; ``last``: time [s] of the last reading (None: none yet)."""
        if last is None or ev.t <= last:
            start = last if last is not None else ev.t
            self.current = TurnEvent(start, ev.w0, ev.u, ev.v, ev.hold)
            self.ahead = [e for e in self.ahead if e.t > ev.t]
        else:
            if not self.ahead or self.ahead[-1].t <= ev.t:     # the usual case: the latest
                self.ahead = self.ahead + [ev]
            else:
                self.ahead = [e for e in self.ahead if e.t <= ev.t] + \
                    [ev] + [e for e in self.ahead if e.t > ev.t]
            if len(self.ahead) > self.MAX_EVENTS:    # inputs far ahead: keep the newest
                self.dropped += len(self.ahead) - self.MAX_EVENTS
                self.ahead = self.ahead[-self.MAX_EVENTS:]

    def command(self, t: float, speed: float, u: float, has_odometry: bool,
                last: float | None) -> None:
        """Take what the pursuer commands from time t [s]: speed [m/s], turn rate u [rad/s]."""
        if not has_odometry:
            ev = self.event_at(t)
            self.add(TurnEvent(t, self.turn_rate(ev, t), u, speed, False), last)
        elif self.turn_lag > 0.0:      # odometry gives w and v; the command where w goes
            ev = self.event_at(t)
            self.add(TurnEvent(t, self.turn_rate(ev, t), u, ev.v, False), last)

    def odometry(self, t: float, v: float, w: float, last: float | None) -> None:
        """Take the measured speed v [m/s] and turn rate w [rad/s] from time t [s]."""
        ev = self.event_at(t)
        self.add(TurnEvent(t, w, ev.u, v, self.turn_lag == 0.0), last)

    def segments(self, t0: float, t: float) -> list[tuple[float, float, float]]:
        """
        Return the input from the last reading t0 to t [s] as pieces (tau, g, decay).

        Over a piece of tau [s] the input v w is ``g + decay * exp(-s / turn_lag)`` at
        s [s] into it: constant (decay 0) when the turn rate is held or follows its
        command at once, else the lag's approach to the command from the turn rate
        at the piece's start.
        """
        out: list[tuple[float, float, float]] = []
        ev = self.current
        bounds = [e for e in self.ahead if e.t < t] + [None]
        for nxt in bounds:
            t1 = t if nxt is None else max(t0, nxt.t)
            if t1 > t0:
                if ev.hold or self.turn_lag == 0.0:
                    out.append((t1 - t0, ev.v * self.turn_rate(ev, t0), 0.0))
                else:
                    left = (ev.w0 - ev.u) * math.exp(-max(0.0, t0 - ev.t) / self.turn_lag)
                    out.append((t1 - t0, ev.v * ev.u, ev.v * left))
                t0 = t1
            if nxt is not None:
                ev = nxt
        return out

    def advance(self, t: float) -> None:
        """Make time t [s] the last reading's: the event in force then becomes the current."""
        ev = self.event_at(t)            # an event at t itself holds from t on
        self.current = ev if ev.hold or self.turn_lag == 0.0 else \
            ev._replace(t=t, w0=self.turn_rate(ev, t))
        self.ahead = [e for e in self.ahead if e.t > t]
