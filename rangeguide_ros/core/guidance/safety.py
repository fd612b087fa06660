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
When must the pursuer stop trusting its estimate? The safety rules, without ROS.

:class:`SafetyMonitor` is fed what the pursuer node sees — each reading
(accepted or refused, on the steady clock), the ROS clock, clock jumps, the
number of publishers on ``range`` — and returns a verdict: ``''`` while the
estimate may drive the robot, else one line saying why not. The node then
publishes its safe action (stop, or circle) until the verdict clears.

The rules, with T = ``timeout`` (the pursuer's ``range_timeout``):

* more range publishers than ``max_publishers``: following neither;
* a stream inconsistent with one physical target: in the last ``window`` of
  steady time at least ``min_refusals`` readings, and at least
  ``refuse_fraction`` of them, were *suspect* — refused for a stale or future
  stamp or as an outlier, what two interleaved sources or a spoofer produce
  (NaN, +-Inf or out-of-range readings are a sensor without a return, not a
  second source: the silence rule covers them); once tripped, the stream stays
  untrusted until a whole ``window`` passes without a suspect reading;
* no reading accepted for T of **steady** time, whatever the reason (silence,
  every reading refused, no ``/clock``) — with one exception, a *paused
  simulation*: in simulated time, while ``/clock`` has started but stands
  still (for T of steady time) and fewer than three readings arrive, the
  simulated world does not move either, so nothing is unsafe (this keeps a
  loaded lockstep run, whose clock waits for its slowest node, bit-for-bit
  repeatable: a lockstep step carries one reading);
* in simulated time with a running clock: no reading accepted for T of
  **simulated** time (a silence in the simulated world).

A reading below the pursuer's minimum separation is believed and acted on
(the law turns away: with range alone and constant speed, a full-rate turn is
the fastest way to make d grow), never refused; :meth:`SafetyMonitor.separation`
reports it for ``window`` seconds after the last one (diagnostics WARN).

Before the first reading the pursuer has commanded nothing, so silence is not
unsafe yet. A clock jump re-anchors the simulated-time rule at the new time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math
from typing import Callable, NamedTuple

from ..errors import ConfigError
from ..validate import positive

__all__ = ['SafetyConfig', 'SafetyMonitor', 'Verdict']


@dataclass(frozen=True)
class SafetyConfig:
    """
    Limits of the safety rules.

    :param timeout: longest time without an accepted reading [s] (its one default, also
        ``range_timeout``'s).
    :param max_publishers: publishers on ``range`` that are expected (>= 1).
    :param window: steady time over which refusals are counted [s].
    :param refuse_fraction: refused share of the readings in ``window`` that marks
        the stream untrusted, in (0, 1].
    :param min_refusals: refusals in ``window`` needed before the share counts.
    """

    timeout: float = 0.5
    max_publishers: int = 1
    window: float = 1.0
    refuse_fraction: float = 0.4
    min_refusals: int = 5

    def __post_init__(self) -> None:
        """Refuse limits without meaning."""
        positive('timeout', self.timeout)
        positive('window', self.window)
        if not 0.0 < self.refuse_fraction <= 1.0:
            raise ConfigError(f'refuse_fraction must lie in (0, 1], got {self.refuse_fraction}')
        for name in ('max_publishers', 'min_refusals'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f'{name} must be an integer >= 1, got {value!r}')


class Verdict(NamedTuple):
    """
    The outcome of the rules: ``reason`` '' while the estimate may drive.

    ``stale`` is True when the reason is a silence: the estimate is then out of
    date and must start afresh. An untrusted stream keeps the estimate built
    from the readings the gate let through (a restart could seize on the
    spoofer's next reading).
    """

    reason: str
    stale: bool = False


SAFE = Verdict('')


class SafetyMonitor:
    """
    The safety rules of the module docstring; all times in seconds.

    :param config: the limits.
    :param steady_now: steady time at start: the silence is counted from here.
    """

    def __init__(self, config: SafetyConfig, steady_now: float) -> None:
        """Start with no reading: silent since ``steady_now``."""
        self.config = config
        self.sim_time = False
        self.clock_started = True
        self.publishers = 0
        self.clock_jumps = 0
        self._accept_steady = steady_now
        self._receive_steady = -math.inf
        self._accept_ros: float | None = None
        self._ros_value: float | None = None
        self._ros_since = steady_now
        self._frozen_readings = 0        # readings since the ROS clock last moved
        self._recent: deque[tuple[float, bool]] = deque()
        self._suspects = 0                # suspect readings in _recent (kept, not recounted)
        self._untrusted = False
        self.too_close_count = 0           # readings below the minimum separation
        self.closest = math.inf            # the nearest such reading [m]
        self._close_steady = -math.inf
        self._close = (math.inf, 0.0)      # the last such reading, its limit

    def too_close(self, value: float, limit: float, steady_now: float) -> None:
        """Count a reading below the minimum separation (it is believed and acted on)."""
        self.too_close_count += 1
        self.closest = min(self.closest, value)
        self._close_steady = steady_now
        self._close = (value, limit)

    def separation(self, steady_now: float) -> str:
        """Return why the separation is a concern ('' unless a reading was too close lately)."""
        if steady_now - self._close_steady > self.config.window:
            return ''
        value, limit = self._close
        return (f'closer than min_separation: reading {value:.3f} m < {limit:.3f} m '
                f'({self.too_close_count} such readings, nearest {self.closest:.3f} m)')

    def set_clock(self, *, sim_time: bool, ros_now: float, steady_now: float) -> None:
        """Tell which clock the node runs on and where it stands (call often)."""
        self.sim_time = sim_time
        self.clock_started = not sim_time or ros_now > 0.0
        if ros_now != self._ros_value:
            self._ros_value, self._ros_since = ros_now, steady_now
            self._frozen_readings = 0

    def reading(self, *, accepted: bool, steady_now: float, ros_now: float,
                suspect: bool = False) -> None:
        """Count one reading that arrived: accepted, or refused (``suspect``: see above)."""
        self._receive_steady = steady_now
        self._frozen_readings += 1
        if accepted:
            self._accept_steady = steady_now
            self._accept_ros = ros_now
        self._recent.append((steady_now, suspect))
        self._suspects += suspect
        self._trim(steady_now)

    def jump(self, *, ros_now: float, steady_now: float) -> None:
        """Re-anchor the simulated-time rule after the ROS clock jumped (or changed source)."""
        self.clock_jumps += 1
        self._accept_ros = ros_now
        self._ros_value, self._ros_since = ros_now, steady_now
        self._frozen_readings = 0

    def _trim(self, steady_now: float) -> None:
        while self._recent and self._recent[0][0] < steady_now - self.config.window:
            self._suspects -= self._recent.popleft()[1]

    def silent_for(self, steady_now: float) -> float:
        """Return how long [s] no reading was accepted (0 before the first one arrived)."""
        if self._receive_steady == -math.inf:
            return 0.0
        return steady_now - self._accept_steady

    def verdict(self, *, steady_now: float, ros_now: float,
                refused: str | Callable[[], str] = '') -> Verdict:
        """
        Return the :class:`Verdict`: its reason is '' while the estimate may drive.

        :param refused: what the refused readings were, for the message (or a
            callable that says it: called only when a message needs it).
        """
        c = self.config
        if self.publishers > c.max_publishers:
            return Verdict(f'{self.publishers} publishers on range (at most '
                           f'{c.max_publishers} expected): following neither')
        if self._receive_steady == -math.inf:
            return SAFE        # nothing received, nothing commanded yet
        silent = steady_now - self._accept_steady
        if self.sim_time and not self.clock_started:
            # every wall-stamped reading looks like the future here: say what is wrong
            if silent > c.timeout:
                return Verdict(f'no /clock: use_sim_time is true but the clock has not '
                               f'started; no reading accepted for {silent:.2f} s', True)
            return SAFE
        self._trim(steady_now)
        n = len(self._recent)
        bad = self._suspects
        if bad >= c.min_refusals and bad >= c.refuse_fraction * n:
            self._untrusted = True
        elif bad == 0:
            self._untrusted = False
        if self._untrusted:
            return Verdict(f'range stream inconsistent with one target: {bad} of {n} '
                           'readings refused for their stamps or as outliers in the last '
                           f'{c.window:g} s')
        refused_since = self._receive_steady > self._accept_steady
        if refused_since and callable(refused):
            refused = refused()
        why = f' (every reading refused: {refused})' if refused_since and refused else ''
        if self.sim_time:
            frozen = steady_now - self._ros_since >= c.timeout
            if frozen:
                if refused_since and silent > c.timeout and self._frozen_readings >= 3:
                    return Verdict(f'/clock stands still at {ros_now:.3f} s and no reading '
                                   f'accepted for {silent:.2f} s{why}', True)
                return SAFE   # a paused simulation: the world does not move either
            anchor = self._accept_ros
            if anchor is not None and ros_now - anchor > c.timeout:
                return Verdict(f'no reading accepted for {ros_now - anchor:.2f} s of '
                               f'simulated time{why}', True)
            if anchor is None and silent > c.timeout:
                return Verdict(f'no reading accepted for {silent:.2f} s{why}', True)
            return SAFE
        if silent > c.timeout:
            return Verdict(f'no reading accepted for {silent:.2f} s{why}', True)
        return SAFE
