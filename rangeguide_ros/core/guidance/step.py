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
One pursuer step: every decision the pursuer takes, without ROS.

:class:`PursuerStep` is what the ``pursuer`` node, the offline simulator and
``regress`` all run, so a recording replays to the same commands, safety stops
included. It is fed what the node sees:

* :meth:`PursuerStep.reading`: one range reading (stamp, value, REP 117
  limits, ``Range.variance``) with the node's ROS time and steady time at
  arrival; it returns the command that answers it;
* :meth:`PursuerStep.watchdog`: a steady-clock check between readings; it
  returns the safe command when one must go out;
* :meth:`PursuerStep.control_tick`: a fixed-rate command from the prediction;
* :meth:`PursuerStep.odometry`: the robot's own odometry;
* :meth:`PursuerStep.clock_jump`: the ROS clock jumped or changed source.

The rules, in order, for a reading:

0. a valid reading (REP 117, by its own limits) is **calibrated** first:
   ``(value - range_offset) / range_scale`` (a sensor that reports
   ``range_scale * d + range_offset``), at least :data:`CONTACT`; every rule
   below, the estimator and the law see only calibrated ranges (an invalid
   reading keeps its value and is refused as before);
1. a stamp more than ``max_future`` ahead of the ROS time is refused (counted);
   an exact duplicate of the last accepted reading (same stamp, same value: a
   transport that delivered it twice) is refused as ``duplicate``, not suspect;
2. a stamp that jumps from the last accepted one by more than
   ``max(stamp_step, range_timeout)`` (forward) or ``range_timeout``
   (backward) is a **clock step** of the sender (a board stamping since boot
   that resynchronised, NTP, PTP): the estimator starts afresh on the new
   clock (relative time is all it needs) and the step counts as a suspect
   reading for the safety rules (a sender that keeps stepping is a spoofer);
3. a valid reading below ``min_separation`` is believed: the gate and the
   estimator's burst and outlier logic take it as it is (a near target is
   never explained away), and the safety monitor reports it;
4. a reading accepted after more than ``range_timeout`` of stamp time since
   the last accepted one also starts the estimator afresh (its estimate is
   stale): decided at the reading, so the same recording always gives the
   same commands, whenever a watchdog happened to run;
5. :class:`~rangeguide_ros.core.guidance.controller.GuidanceController` judges it
   (REP 117 limits, stamp order, gate) and decides;
6. :class:`~rangeguide_ros.core.guidance.safety.SafetyMonitor` gives its verdict;
   while unsafe the answer is the safe command (stop, or circle);
7. with ``noise_from_variance`` a valid reading's ``Range.variance`` (a std
   in [1e-6, 100] m) is assumed while it is judged and kept only if the
   reading is accepted: a refused reading never changes the filter's noise.

Odometry (:meth:`PursuerStep.odometry`) is judged before the estimator sees it:
a sample with a non-finite field, a speed or turn rate beyond twice the
pursuer's own bounds (plus 0.1), or a stamp more than ``odometry_skew`` from
the last accepted range stamp (another clock: odometry far ahead or behind)
is refused and counted (:attr:`PursuerStep.odometry_refused`), the first of
each kind reported. :meth:`PursuerStep.odometry_age` tells how old the last
accepted sample is against the ranges (diagnostics warn past ``range_timeout``).

Log-worthy events (entering and leaving the safe behaviour, clock steps) are
queued in :attr:`PursuerStep.events` as (:class:`~rangeguide_ros.core.guidance.events.Level`,
text) for the caller to log.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
import math
from typing import Any, Mapping, Protocol

from .controller import ControlOutput, GuidanceController, OutlierGate, reading_problem
from .events import Level
from .law import GuidanceLaw
from .safety import SafetyConfig, SafetyMonitor
from ..errors import ConfigError
from ..estimation import RangeRateEstimator
from ..validate import positive

__all__ = ['MIN_CONTROL_RATE', 'odometry_bounds', 'PursuerStep', 'StepConfig', 'StepRules',
           'WATCHDOG_PERIOD', 'SAFE_REPEAT']

WATCHDOG_PERIOD = 0.05   # [s] of steady time between safety checks
SAFE_REPEAT = 2          # the safe command goes out every SAFE_REPEAT checks (10 Hz)
SUSPECT = ('stale_stamp', 'outlier')   # refusals that a second source or a spoofer causes
TIMEOUT_ACTIONS = ('stop', 'circle')
CONTACT = 1e-3           # [m] the least calibrated range (a reading below the offset)
MIN_CONTROL_RATE = 1.0   # [Hz] a fixed control rate below this leaves the robot uncommanded


def odometry_bounds(law: GuidanceLaw) -> tuple[float, float]:
    """Return |v| [m/s] and |w| [rad/s] beyond which odometry is absurd: 2x the law's + 0.1."""
    return 2.0 * law.speed + 0.1, 2.0 * law.max_turn_rate + 0.1


class StepConfig(Protocol):
    """What the step needs of a configuration (the package's ``PursuerConfig`` is one)."""

    @property
    def law(self) -> GuidanceLaw:
        """Return the guidance law."""

    @property
    def estimator(self) -> str:
        """Return the estimator's name."""

    @property
    def estimator_settings(self) -> Mapping[str, Any]:
        """Return its keyword settings."""

    @property
    def gate(self) -> OutlierGate | None:
        """Return the outlier gate, or None when it is off."""

    @property
    def noise_std(self) -> float:
        """Return the range noise [m] assumed."""

    def make_estimator(self) -> RangeRateEstimator:
        """Return a fresh estimator of this configuration."""


def _estimator_key(config: StepConfig) -> tuple:
    """Return what makes a new estimator necessary: its name and settings but the noise."""
    return (config.estimator, sorted((k, v) for k, v in config.estimator_settings.items()
                                     if k != 'measurement_std'))


@dataclass(frozen=True)
class StepRules:
    """
    The pursuer's rules around the estimator and the law.

    :param safety: the safety rules' limits (``timeout`` is ``range_timeout``).
    :param timeout_action: ``stop`` or ``circle`` while the estimate may not drive.
    :param max_future: stamps further ahead of the ROS time are refused [s].
    :param noise_from_variance: assume the noise of accepted readings' ``Range.variance``.
    :param stamp_step: a forward stamp jump beyond this (and beyond the timeout) is a
        clock step of the sender [s].
    :param odometry_skew: odometry stamped further than this from the last accepted
        range stamp is on another clock: refused [s].
    :param min_separation: a valid reading below this is believed whatever the gate or
        the estimator's burst detector says, and reported [m] (0: no such rule).
    :param range_offset: calibration: the sensor's constant offset [m].
    :param range_scale: calibration: the sensor's scale (reading = scale * d + offset).
    :param control_rate: 0: one command per callback of readings (from the newest);
        else commands at this rate [Hz] from the prediction.
    """

    safety: SafetyConfig
    timeout_action: str = 'stop'
    max_future: float = 1.0
    noise_from_variance: bool = False
    stamp_step: float = 10.0
    odometry_skew: float = 1.0
    min_separation: float = 0.0
    range_offset: float = 0.0
    range_scale: float = 1.0
    control_rate: float = 0.0

    def __post_init__(self) -> None:
        """Refuse rules without meaning."""
        if self.timeout_action not in TIMEOUT_ACTIONS:
            raise ConfigError(f'timeout_action must be one of {", ".join(TIMEOUT_ACTIONS)}, '
                              f'got {self.timeout_action!r}')
        if not (self.max_future >= 0.0 and math.isfinite(self.max_future)):
            raise ConfigError(f'max_future must be finite and >= 0, got {self.max_future!r}')
        positive('stamp_step', self.stamp_step)
        positive('odometry_skew', self.odometry_skew)
        if not (self.min_separation >= 0.0 and math.isfinite(self.min_separation)):
            raise ConfigError(f'min_separation must be finite and >= 0, got '
                              f'{self.min_separation!r}')
        if not math.isfinite(self.range_offset):
            raise ConfigError(f'range_offset must be finite, got {self.range_offset!r}')
        positive('range_scale', self.range_scale)
        if self.control_rate != 0.0 and not MIN_CONTROL_RATE <= self.control_rate < math.inf:
            raise ConfigError(f'control_rate must be 0 (one command per range) or at least '
                              f'{MIN_CONTROL_RATE:g} Hz, got {self.control_rate:g}')

    def calibrate(self, value: float, min_range: float | None,
                  max_range: float | None) -> tuple[float, float | None, float | None]:
        """
        Return a reading and its limits as the rules see them (rule 0 of the module).

        A valid reading becomes ``max((value - range_offset) / range_scale, CONTACT)``
        with its limits dropped (judged already, in the sensor's own units); an
        invalid one, or any reading without calibration, is returned as it came.
        """
        if (self.range_offset == 0.0 and self.range_scale == 1.0) \
                or reading_problem(value, min_range, max_range):
            return value, min_range, max_range
        return max((value - self.range_offset) / self.range_scale, CONTACT), None, None


class PursuerStep:
    """
    The pursuer's decisions (see the module docstring); all times in seconds.

    :param config: law, estimator, gate and noise.
    :param rules: the rules around them.
    :param steady_now: steady time at start (the silence is counted from here).
    """

    def __init__(self, config: StepConfig, rules: StepRules, steady_now: float = 0.0) -> None:
        """Start with no reading."""
        self.controller = GuidanceController(config.law, config.make_estimator(), config.gate)
        self.rules = rules
        self.safety = SafetyMonitor(rules.safety, steady_now)
        self._key = _estimator_key(config)
        self.received = 0
        self.future_stamps = 0
        self.clock_steps = 0
        self.timeouts = 0
        self.variance_std: float | None = None   # the noise taken from Range.variance
        self.noise_std = config.noise_std
        self.first_range: float | None = None   # d(0): the first accepted reading
        self.timed_out = False
        self.unsafe_reason = ''
        self._entered_at = 0           # accepted readings when the safe behaviour began
        self._stale = False
        self._ticks = 0
        self._last_stamp: float | None = None   # of the last accepted reading
        self._restarted_at: float | None = None  # stamp of the reading that last restarted
        self._last_value = math.nan
        self.odometry_refused: Counter[str] = Counter()
        self.odometry_accepted = 0
        self._odometry_stamp: float | None = None
        self._odometry_live = False      # the estimator takes its turning from odometry
        self.odometry_fallbacks = 0      # times it went back to the commands
        self.events: list[tuple[Level, str]] = []

    # -- configuration -------------------------------------------------------------
    def configure(self, config: StepConfig, rules: StepRules) -> bool:
        """
        Use new settings from the next reading on; return whether the estimator restarted.

        A changed estimator or estimator setting (beyond the noise) starts it afresh,
        and so does a changed calibration (the readings change scale); a changed noise
        alone keeps the estimate.
        """
        c = self.controller
        c.set_law(config.law)
        c.gate = config.gate
        key = _estimator_key(config)
        recalibrated = ((rules.range_offset, rules.range_scale)
                        != (self.rules.range_offset, self.rules.range_scale))
        restart = key != self._key or recalibrated
        self._key = key
        if restart:
            c.set_estimator(config.make_estimator())
        else:
            c.estimator.set_noise_std(config.noise_std)
        self.noise_std = config.noise_std
        self.rules = rules
        self.safety.config = rules.safety
        return restart

    def set_noise_std(self, std: float) -> None:
        """Assume range noise ``std`` [m] in the estimator and the gate, keeping the estimate."""
        c = self.controller
        c.estimator.set_noise_std(std)
        if c.gate is not None:
            c.gate = replace(c.gate, noise_std=std)
        self.noise_std = std

    # -- inputs --------------------------------------------------------------------
    def reading(self, stamp: float, value: float, *, min_range: float | None = None,
                max_range: float | None = None, variance: float = 0.0,
                ros_now: float, steady_now: float, sim_time: bool = False) -> ControlOutput:
        """Judge one reading and fold it into the estimate; return the command that answers it."""
        self.received += 1
        rules, c = self.rules, self.controller
        value, min_range, max_range = rules.calibrate(value, min_range, max_range)
        accepted_before = c.accepted
        future = not stamp <= ros_now + rules.max_future     # NaN stamps are future too
        stepped = False
        if not future:
            self._odometry_stale(stamp)
        if stamp == self._last_stamp and value == self._last_value:
            out = c.refuse('duplicate')
        elif future and math.isfinite(stamp):
            self.future_stamps += 1
            out = c.last
        elif future:
            out = c.on_range(stamp, value, min_range=min_range, max_range=max_range,
                             now=ros_now)      # refused as invalid
        else:
            valid = not reading_problem(value, min_range, max_range)
            stepped = valid and self._before(stamp)
            told = self.noise_std
            tried = valid and rules.noise_from_variance and self._noise_from(variance)
            close = valid and value < rules.min_separation
            if close:
                self.safety.too_close(value, rules.min_separation, steady_now)
            out = c.on_range(stamp, value, min_range=min_range, max_range=max_range,
                             now=ros_now, trusted=close)
            if tried and c.accepted == accepted_before:
                self.set_noise_std(told)        # a refused reading changes nothing
            elif tried:
                self.variance_std = self.noise_std
        accepted = c.accepted > accepted_before
        if accepted:
            self._last_stamp, self._last_value = stamp, value
            if self.first_range is None:
                self.first_range = float(value)
        suspect = stepped or (not accepted and (future or out.reason in SUSPECT))
        safety = self.safety
        safety.set_clock(sim_time=sim_time, ros_now=ros_now, steady_now=steady_now)
        safety.reading(accepted=accepted, steady_now=steady_now, ros_now=ros_now,
                       suspect=suspect)
        self._judge(steady_now, ros_now)
        return self.safe_output() if self.timed_out else out

    def _odometry_stale(self, stamp: float) -> None:
        """Fall back to the commands when the odometry lags this reading beyond the timeout."""
        last = self._odometry_stamp
        if not self._odometry_live or last is None or not stamp - last > self.rules.safety.timeout:
            return
        self._odometry_live = False
        self.odometry_fallbacks += 1
        self.controller.on_odometry_lost()
        self.events.append((Level.WARN, f'odometry {stamp - last:.2f} s behind the range (stopped '
                                        'or refused): the estimator dead-reckons the commands '
                                        'until it is back'))

    def _before(self, stamp: float) -> bool:
        """Restart the estimator on a clock step or a stale estimate; True for a step."""
        last = self._last_stamp
        if last is None:
            return False
        gap = stamp - last
        timeout = self.rules.safety.timeout
        if gap > max(self.rules.stamp_step, timeout) or gap < -timeout:
            self.clock_steps += 1
            self.controller.restart()
            self._restarted_at = stamp
            self.events.append((Level.WARN, f'range stamps stepped by {gap:+.3f} s (the sender '
                                            'changed clocks): estimator restarted on the new '
                                            f'clock ({self.clock_steps} steps so far)'))
            return True
        if gap > timeout:
            self.controller.restart()     # stale: the readings after a silence start afresh
            self._restarted_at = stamp
        return False

    def _noise_from(self, variance: float) -> bool:
        """Assume the noise of a reading's Range.variance (when set and sane); True if changed."""
        if not (math.isfinite(variance) and variance > 0.0):
            return False
        std = math.sqrt(variance) / self.rules.range_scale     # in calibrated metres
        if not 1e-6 <= std <= 100.0 or std == self.noise_std:
            return False
        self.set_noise_std(std)
        return True

    def odometry(self, t: float, x: float, y: float, theta: float, v: float,
                 w: float) -> bool:
        """Judge one sample of the robot's own odometry; pass it on; return True if taken."""
        v_max, w_max = odometry_bounds(self.controller.law)
        last = self._last_stamp
        why = ''
        if not all(math.isfinite(f) for f in (t, x, y, theta, v, w)):
            why = 'odometry_invalid'
        elif abs(v) > v_max or abs(w) > w_max:
            why = 'odometry_absurd'
        elif last is not None and abs(t - last) > self.rules.odometry_skew:
            why = 'odometry_clock'
        if why:
            self.odometry_refused[why] += 1
            if self.odometry_refused[why] == 1:
                self.events.append((Level.WARN, f'{why.replace("_", " ")}: sample refused '
                                                f'(stamp {t:.3f} s, v {v!r}, w {w!r}; last '
                                                f'range stamp {last}); counted in diagnostics'))
            return False
        self.odometry_accepted += 1
        self._odometry_stamp = t
        if not self._odometry_live and self.odometry_fallbacks:
            self.events.append((Level.INFO, 'odometry is back: the estimator takes its turning '
                                            'from it again'))
        self._odometry_live = True
        self.controller.on_odometry(t, x, y, theta, v, w)
        return True

    def odometry_age(self) -> float | None:
        """Return how far [s] the last accepted odometry lags the last range (None: none)."""
        if self._odometry_stamp is None or self._last_stamp is None:
            return None
        return self._last_stamp - self._odometry_stamp

    def clock_jump(self, *, ros_now: float, steady_now: float) -> None:
        """
        Forget the estimate and re-anchor the rules: the ROS clock jumped.

        The first reading on the new clock may come before the jump is heard (two
        topics, no order between them): when the last accepted reading already
        started the estimator afresh and lies within ``range_timeout`` of the new
        clock, the jump is in the estimate already and it is kept, so either order
        gives the same commands (a forward jump beyond ``max_future`` excepted: a
        reading that early is refused as a future stamp).
        """
        last = self._last_stamp
        if not (last is not None and last == self._restarted_at
                and abs(ros_now - last) <= self.rules.safety.timeout):
            self.controller.restart()
            self._last_stamp = None
        self.safety.jump(ros_now=ros_now, steady_now=steady_now)

    def watchdog(self, *, ros_now: float, steady_now: float, sim_time: bool = False,
                 publishers: int | None = None) -> ControlOutput | None:
        """
        Check the safety rules between readings (every ``WATCHDOG_PERIOD`` of steady time).

        :param publishers: publishers on the range topic, when counted.
        :return: the safe command when one must go out now (entering the safe
            behaviour, then every ``SAFE_REPEAT`` checks), else None.
        """
        self._ticks += 1
        safety = self.safety
        if publishers is not None:
            safety.publishers = publishers
        safety.set_clock(sim_time=sim_time, ros_now=ros_now, steady_now=steady_now)
        was = self.timed_out
        self._judge(steady_now, ros_now)
        if self.timed_out and (not was or self._ticks % SAFE_REPEAT == 0):
            return self.safe_output()
        return None

    def silent_beyond_timeout(self, steady_now: float) -> bool:
        """Tell whether no reading was accepted for longer than ``range_timeout``."""
        return self.safety.silent_for(steady_now) > self.rules.safety.timeout

    def control_tick(self, ros_now: float) -> ControlOutput | None:
        """Return the fixed-rate command from the prediction (None while unsafe)."""
        if self.timed_out:
            return None          # the watchdog commands while the estimate may not drive
        return self.controller.on_tick(ros_now)

    # -- the verdict ---------------------------------------------------------------
    def refusals(self) -> str:
        """Return the refused readings by reason, most frequent first."""
        counts = dict(self.controller.rejected)
        if self.future_stamps:
            counts['future_stamp'] = self.future_stamps
        return ', '.join(f'{k} {v}' for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))

    def fault(self, reason: str) -> None:
        """Enter the safe behaviour for ``reason`` (an internal fault) until a fresh reading."""
        if not self.timed_out:
            self.timeouts += 1
        self.timed_out = True
        self.unsafe_reason = reason
        self._entered_at = self.controller.accepted
        self.controller.restart()
        self.events.append((Level.ERROR, f'{reason}: {self.rules.timeout_action} until a '
                                         'reading is accepted again'))

    def _judge(self, steady: float, ros_now: float) -> None:
        """
        Apply the safety verdict: enter or leave the safe behaviour.

        The safe behaviour ends only with a reading accepted after it began: a verdict
        that clears by itself (a longer ``range_timeout`` set at run time, a second
        publisher gone) never resumes driving on an old estimate.
        """
        reason, stale = self.safety.verdict(steady_now=steady, ros_now=ros_now,
                                            refused=self.refusals)
        if reason and stale and (not self.timed_out or not self._stale):
            # a silence: the estimate is out of date; the readings that clear the verdict
            # build a fresh one (no stale derivative survives)
            self.controller.restart()
        self._stale = bool(reason) and stale
        if reason and not self.timed_out:
            self.timed_out = True
            self.timeouts += 1
            self._entered_at = self.controller.accepted
            self.events.append((Level.ERROR, f'{reason}: {self.rules.timeout_action} until it '
                                             'clears'))
        elif not reason and self.timed_out:
            if self.controller.accepted <= self._entered_at:
                return          # cleared, but no fresh reading yet: stay safe
            self.timed_out = False
            self.events.append((Level.INFO, 'range is back: tracking resumed'))
        self.unsafe_reason = reason

    def safe_output(self) -> ControlOutput:
        """Return the safe command: stop, or circle at speed and +umax."""
        law = self.controller.law
        circle = self.rules.timeout_action == 'circle'
        nan = math.nan
        return ControlOutput(False, 'timeout', nan, nan, nan, law.speed if circle else 0.0,
                             law.max_turn_rate if circle else 0.0)

    def take_events(self) -> list[tuple[Level, str]]:
        """Return and forget the queued (level, text) events."""
        events, self.events = self.events, []
        return events
