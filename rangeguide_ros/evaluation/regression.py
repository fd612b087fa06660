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
Bag-replay regression for anyone's recordings: what the pursuer would command now.

:func:`~rangeguide_ros.bag.run.read_run` (the one bag reader) gives the run.
:func:`replay` feeds it to the pursuer's own machine
(:class:`~rangeguide_ros.core.guidance.machine.PursuerMachine`) with the settings
of a params file, two ways:

* **recorded events** (a bag with the pursuer's ``guidance/events``, which the
  recorder, ``make bags`` and ``sim.launch.py record:=`` record by default): the
  very events the node's machine consumed, from its start (readings with their
  arrival times and backlogs, odometry, control and watchdog ticks, clock jumps
  as the node saw them, run-time parameter changes, stop at exit) go through
  the same machine: the same commands, bit for bit, stops included, unless the
  settings or the code changed. A parameter change replays as the recorded
  values over the params file's.
* **without them** (another recorder, ``ros2 bag record`` of some topics, an older
  bag): the ranges, the robot's odometry (with ``ego_motion: odometry``), the
  watchdog checks at the stamps of the recorded commands that answer no range,
  and the jumps of a recorded ``/clock``, in time order, arriving at their
  **stamps** when the bag is in simulated time (lockstep: a reading reaches the
  pursuer at its own stamp, whatever the recorder's clock said) and at their
  **log times** in real time (the recorder's clock: within transport latency of
  the pursuer's, and a few milliseconds can flip a sliding-mode command, so such
  a verdict is approximate). The verdict says which was used.

:func:`compare` pairs recorded and new commands (by stamp when the commands carry
one, else in order) and finds the first divergence. No ROS needed.
"""

from __future__ import annotations

from bisect import bisect_left
from collections import Counter
from dataclasses import dataclass, field
import math
from pathlib import Path
from statistics import median
from typing import Any, Callable, Mapping

import numpy as np

from ..bag.run import RecordedRun
from ..bag.storage import BagError
from ..core.errors import UserError
from ..core.guidance.controller import ControlOutput
from ..core.guidance.events import (Command, decode, Event, EventFormatError, Reconfigure,
                                    Start)
from ..core.guidance.machine import counts_as_clock_jump, PursuerMachine
from ..params.param_spec import PURSUER_PARAMS, resolve
from ..params.pursuer_config import convergence, PursuerSettings
from ..params.scenario import pursuer_settings_of

__all__ = ['Comparison', 'Divergence', 'Replay', 'Replayable', 'compare', 'recorded_parameters',
           'replay', 'what_if']

STAMP_TOLERANCE = 1e-6   # [s] two stamps this close are one message's stamp
# [ns] the pursuer sends its events once per watchdog period (50 ms), after the commands
# they made: a recording that stops may hold commands of the last periods without their
# events. Recorded commands logged this long before the last events message on have none.
EVENTS_TAIL = 200_000_000
EVENTS = 'recorded events'


@dataclass(frozen=True)
class Replayable:
    """
    What a recording is replayed with: the pursuer's parameters and their settings.

    ``settings`` are the tree without recorded events (with
    ``range_noise_from_variance``, the noise of the plant's sensor, which such a bag
    does not carry); with events the tree is built from ``pursuer`` as the node did.
    """

    pursuer: Mapping[str, Any]
    settings: PursuerSettings

    @classmethod
    def of_sections(cls, params: Mapping[str, Mapping[str, Any]]) -> Replayable:
        """Return it of resolved params-file sections (``load_params_file``)."""
        return cls(dict(params['pursuer']), pursuer_settings_of(params))

    @classmethod
    def of_pursuer(cls, pursuer: Mapping[str, Any]) -> Replayable:
        """Return it of resolved pursuer parameters alone."""
        return cls(dict(pursuer), PursuerSettings.from_params(pursuer))


@dataclass
class Replay:
    """
    The replayed decisions: (log time [ns], stamp [s], decision), and how they were made.

    ``source`` is :data:`EVENTS` or what the fallback used; ``notes`` what the reader
    should know (events missing, a change the params file refuses).
    """

    decisions: list[tuple[int, float, ControlOutput]]
    source: str
    notes: list[str] = field(default_factory=list)
    events: bool = False
    machine: PursuerMachine | None = None      # as it stands after the replay
    until: float = math.inf      # [ns] log time up to which every command has its events


def _canonical(stamps_of: list[float]) -> Callable[[float], float]:
    """
    Return a map from a stamp to the one of ``stamps_of`` it is (within 1 us), else itself.

    A stamp of 1.8e9 s (the epoch) is a float with 0.24 us of resolution, and ``sec +
    nanosec 1e-9`` and ``ns 1e-9`` may differ in their last bits: a command answering
    a range carries that range's stamp, but not always the same float.
    """
    stamps = sorted(set(stamps_of))

    def of(stamp: float) -> float:
        i = bisect_left(stamps, stamp)
        near = [stamps[j] for j in (i - 1, i) if 0 <= j < len(stamps)]
        best = min(near, key=lambda x: abs(x - stamp), default=None)
        return best if best is not None and abs(best - stamp) <= STAMP_TOLERANCE else stamp
    return of


# -- with the recorded events ------------------------------------------------------------

def _recorded_events(run: RecordedRun) -> tuple[list[tuple[int, Event]], list[str]]:
    """Return (log time, event) from the machine's start, in order, or [] and why not."""
    decoded: dict[int, tuple[int, Event]] = {}
    try:
        for log, text in run.events:
            for line in text.splitlines():     # one message holds one or more events
                n, event = decode(line)
                decoded.setdefault(n, (log, event))
    except EventFormatError as err:
        raise BagError(f'{run.bag}: {err}') from None
    if not decoded:
        return [], []
    numbers = sorted(decoded)
    if numbers[0] != 0 or not isinstance(decoded[0][1], Start):
        return [], [f"the recorded events begin at #{numbers[0]}, not at the pursuer's start"]
    if numbers[-1] != len(numbers) - 1:
        missing = numbers[-1] + 1 - len(numbers)
        return [], [f'{missing} of {numbers[-1] + 1} recorded events are missing']
    return [decoded[n] for n in numbers], []


def recorded_parameters(run: RecordedRun) -> dict[str, Any] | None:
    """
    Return the parameter values the recorded pursuer started with (None: not recorded).

    :raises BagError: one line, for recorded values the pursuer's parameters refuse.
    """
    events, _ = _recorded_events(run)
    if not events:
        return None
    start = events[0][1]
    assert isinstance(start, Start)
    try:
        return resolve(PURSUER_PARAMS, start.params)
    except UserError as err:
        raise BagError(f'{run.bag}: the recorded start parameters: {err}') from None


def _replay_events(events: list[tuple[int, Event]], config: Replayable) -> Replay:
    start = events[0][1]
    assert isinstance(start, Start)
    params = dict(config.pursuer)
    machine = PursuerMachine(PursuerSettings.from_params(params), start, check=convergence)
    decisions: list[tuple[int, float, ControlOutput]] = []
    notes: list[str] = []
    differ = sorted(k for k in set(start.params) | set(params)
                    if k in start.params and start.params[k] != params.get(k))
    if differ:
        notes.append('the pursuer started with other values of ' + ', '.join(
            f'{k} ({start.params[k]!r}, here {params.get(k)!r})' for k in differ[:8])
            + (f' and {len(differ) - 8} more' if len(differ) > 8 else ''))
    for log, event in events[1:]:
        if isinstance(event, Reconfigure):
            params.update(event.changed)
            try:
                settings = PursuerSettings.from_params(params)
            except UserError as err:
                raise BagError(f'the run-time change {dict(event.changed)} refused over the '
                               f'params file: {err}') from None
            event = Reconfigure(event.changed, event.ros_now, event.steady_now, settings)
        for action in machine.handle(event):
            if isinstance(action, Command):
                decisions.append((log, action.stamp, action.output))
    until = max(log for log, _ in events) - EVENTS_TAIL
    return Replay(decisions, EVENTS, notes, events=True, machine=machine, until=until)


# -- without them ------------------------------------------------------------------------

def _watchdog_stamps(run: RecordedRun) -> list[tuple[int, float]]:
    """
    Return (log time, stamp) of the recorded commands that answer no range: the watchdog's.

    Those are the commands of a stamp beyond one for each range of that stamp: in
    lockstep simulated time the watchdog may run at a range's stamp before that range
    arrives (its stop comes first, so the first commands of a stamp are taken).
    """
    of = _canonical([stamp for _, stamp, _, _, _ in run.ranges])
    keys = [None if stamp is None else of(stamp) for _, stamp, _, _ in run.commands]
    surplus = Counter(k for k in keys if k is not None)
    surplus.subtract(stamp for _, stamp, _, _, _ in run.ranges)
    stops = []
    for (log, stamp, _, _), key in zip(run.commands, keys):
        if key is not None and surplus[key] > 0:
            surplus[key] -= 1
            stops.append((log, stamp))
    return stops


def _clock_jumps(run: RecordedRun, forward: float) -> list[tuple[int, float]]:
    """
    Return (time [ns], new clock [s]) of the recorded ``/clock`` jumps the node reports.

    As the pursuer's jump callback (:func:`counts_as_clock_jump`). A forward jump is
    placed at the clock it jumps to (the readings on the new clock come after it; the
    recorder may log the ``/clock`` message itself before its own clock follows), a
    backward one at its log time.
    """
    jumps, last = [], None
    for log, now in run.clock:
        if last is not None and counts_as_clock_jump(now - last, forward):
            jumps.append((max(log, round(now * 1e9)) if now > last else log, now))
        last = now
    return jumps


def _simulated_time(run: RecordedRun) -> bool:
    """Tell whether the bag was recorded in simulated time (a /clock, or stamps from 0)."""
    if run.clock:
        return True
    stamps = [stamp for _, stamp, _, _, _ in run.ranges]
    return bool(stamps) and median(stamps) < 1e8      # years of seconds: a wall clock's epoch


def _replay_inferred(run: RecordedRun, settings: PursuerSettings, odometry: bool) -> Replay:
    simulated = _simulated_time(run)
    t0 = run.ranges[0][0] * 1e-9 if run.ranges else 0.0
    machine = PursuerMachine(settings, Start(t0, t0))
    step = machine.step
    # kinds in the order of one lockstep step: /clock, odometry, watchdog stop, range
    arrive = [round(stamp * 1e9) if simulated else log for log, stamp, *_ in run.ranges]
    events: list[tuple[int, int, int]] = [(at, 3, k) for k, at in enumerate(arrive)]
    if odometry:
        events += [(round(o[1] * 1e9) if simulated else o[0], 1, k)
                   for k, o in enumerate(run.odometry)]
    stops = _watchdog_stamps(run)
    events += [(min(log, round(stamp * 1e9)), 2, k) for k, (log, stamp) in enumerate(stops)]
    jumps = _clock_jumps(run, step.rules.safety.timeout)
    events += [(at, 0, k) for k, (at, _) in enumerate(jumps)]
    events.sort()
    out: list[tuple[int, float, ControlOutput]] = []
    for at, kind, k in events:
        now = at * 1e-9
        log = run.ranges[k][0] if kind == 3 else at
        if kind == 0:
            step.clock_jump(ros_now=jumps[k][1], steady_now=now)
        elif kind == 1:
            step.odometry(*run.odometry[k][1:])
        elif kind == 3:
            _, stamp, value, lo, hi = run.ranges[k]
            out.append((log, stamp, step.reading(stamp, value, min_range=lo, max_range=hi,
                                                 ros_now=now, steady_now=now)))
        else:
            stamp = stops[k][1]
            step.watchdog(ros_now=stamp, steady_now=now)    # now: the check's time
            held = step.controller.last._replace(accepted=False, reason='tracking')
            out.append((log, stamp, step.safe_output() if step.timed_out else held))
    source = ('no recorded events: arrival at the range stamps (simulated time)' if simulated
              else "no recorded events: arrival at the recorder's log times (real time: "
              'approximate)')
    return Replay(out, source, machine=machine)


def replay(run: RecordedRun, config: Replayable, *, odometry: bool | None = None) -> Replay:
    """
    Return the decisions the pursuer of ``config`` takes on ``run`` (see the module).

    :param odometry: without recorded events, feed the robot's odometry (default: when
        ``ego_motion: odometry``).
    :raises BagError: one line, for a bag without ranges or with unreadable events.
    """
    events, notes = _recorded_events(run)
    if events:
        return _replay_events(events, config)
    run.require_ranges()
    if odometry is None:
        odometry = config.settings.io.uses_odometry
    result = _replay_inferred(run, config.settings, odometry)
    result.notes = notes + result.notes
    return result


@dataclass(frozen=True)
class Divergence:
    """The first command that differs: when, what was recorded, what comes now."""

    stamp: float
    log_time: float
    recorded: tuple[float, float]
    new: tuple[float, float]
    ranges_around: tuple[tuple[float, float], ...]

    def describe(self) -> str:
        """Return the divergence in one line."""
        around = ', '.join(f'{t:.3f} s: {r:.4f} m' for t, r in self.ranges_around)
        rec, new = self.recorded, self.new
        if math.isnan(rec[0]):
            return (f'first divergence at stamp {self.stamp:.6f} s: a command (v {new[0]:.4g}, '
                    f'u {new[1]:.4g}) the recording lacks')
        digits = 4
        while digits < 17 and (f'{rec[0]:.{digits}g}', f'{rec[1]:.{digits}g}') == (
                f'{new[0]:.{digits}g}', f'{new[1]:.{digits}g}'):
            digits += 1          # as many digits as it takes to see the difference
        return (f'first divergence at stamp {self.stamp:.6f} s (log {self.log_time:.3f} s): '
                f'recorded (v {rec[0]:.{digits}g}, u {rec[1]:.{digits}g}), now '
                f'(v {new[0]:.{digits}g}, u {new[1]:.{digits}g}); ranges around it: {around}')


@dataclass(frozen=True)
class Comparison:
    """Recorded against new commands: how many compared, matched, first divergence."""

    bag: Path
    pairing: str
    compared: int
    matched: int
    largest: float
    tolerance: float
    first: Divergence | None
    source: str = EVENTS
    unreplayed: int = 0      # recorded commands the replay never gave (differences)
    new: int = 0             # replayed commands inside the recorded span it lacks (differences)
    unrecorded: int = 0      # replayed commands outside it (recorder not yet on, or gone)
    notes: tuple[str, ...] = ()
    tail: int = 0            # recorded commands after the last recorded events: not compared

    @property
    def ok(self) -> bool:
        """Tell whether every compared command is within tolerance (and some were)."""
        return self.compared > 0 and self.matched == self.compared

    def as_dict(self) -> dict[str, Any]:
        """Return plain data for JSON."""
        first = None if self.first is None else {
            'stamp': self.first.stamp, 'log_time': self.first.log_time,
            'recorded': list(self.first.recorded), 'new': list(self.first.new),
            'ranges_around': [list(x) for x in self.first.ranges_around]}
        return {'bag': str(self.bag), 'pairing': self.pairing, 'compared': self.compared,
                'matched': self.matched, 'largest_difference': self.largest,
                'tolerance': self.tolerance, 'ok': self.ok, 'first_divergence': first,
                'source': self.source, 'recorded_not_replayed': self.unreplayed,
                'replayed_not_recorded': self.new, 'replayed_outside_the_recording':
                self.unrecorded, 'recorded_after_the_events': self.tail,
                'notes': list(self.notes)}


def _pairs(run: RecordedRun, decisions: list[tuple[int, float, ControlOutput]], *,
           strict: bool, until: float = math.inf
           ) -> tuple[str, list[tuple[int, tuple[float, float], tuple[float, float]]], int, int]:
    """
    Return the pairing, the pairs and the recorded commands left (counted, and not).

    The pairs are (decision index, recorded, new); of the recorded commands left, those
    logged after ``until`` do not count.

    ``strict`` (recorded events): each recorded command logged up to ``until`` [ns] (the
    events' end, see :data:`EVENTS_TAIL`) must be one of the replay's (the ones left
    count as differences), and so must each replayed one within the recorded commands'
    span of stamps (:func:`compare` counts those).
    """
    stamped = [c for c in run.commands if c[1] is not None]
    if stamped:
        of = _canonical([stamp for _, stamp, _ in decisions])
        by_stamp: dict[float, list[tuple[int, float, float]]] = {}
        for log, stamp, v, u in stamped:       # the commands of one stamp, in log order
            by_stamp.setdefault(of(stamp), []).append((log, v, u))
        pairs, taken = [], Counter[float]()
        for k, (_, stamp, out) in enumerate(decisions):   # each with the next of its stamp
            n = taken[stamp]
            if n < len(by_stamp.get(stamp, ())):
                pairs.append((k, by_stamp[stamp][n][1:], (out.speed, out.turn_rate)))
                taken[stamp] = n + 1
        if strict or len(pairs) >= 0.5 * len(decisions):
            logs = [log for key, cmds in by_stamp.items() for log, _, _ in cmds[taken[key]:]]
            left = sum(log <= until for log in logs)
            return 'by stamp', pairs, left, len(logs) - left
    if strict:
        pairs = [(k, c[2:], (out.speed, out.turn_rate))
                 for k, (c, (_, _, out)) in enumerate(zip(run.commands, decisions))]
        return 'in order', pairs, max(0, len(run.commands) - len(decisions)), 0
    logs = [c[0] for c in run.commands]
    pairs = []
    for k, (log, _, out) in enumerate(decisions):
        j = bisect_left(logs, log)
        nxt = decisions[k + 1][0] if k + 1 < len(decisions) else math.inf
        if j < len(logs) and logs[j] < nxt:
            pairs.append((k, run.commands[j][2:], (out.speed, out.turn_rate)))
    return 'by order (each range with the first command logged after it)', pairs, 0, 0


def compare(run: RecordedRun, replayed: Replay, *, tolerance: float = 0.0) -> Comparison:
    """
    Compare the recorded commands with the replayed decisions.

    :raises BagError: if the bag has no recorded commands.
    """
    if run.command_topic is None or not run.commands:
        raise BagError(f'{run.bag}: no recorded commands to compare with (use --against to '
                       'compare two configurations instead)')
    decisions = replayed.decisions
    pairing, pairs, left, tail = _pairs(run, decisions, strict=replayed.events,
                                        until=replayed.until)
    notes = replayed.notes + ([f'{tail} recorded commands logged after the last recorded '
                               'events (the recorder stopped first) not compared'] if tail else [])
    extra: list[tuple[int, tuple[float, float], tuple[float, float]]] = []
    stamps = [c[1] for c in run.commands if c[1] is not None]
    if replayed.events and stamps:
        # a replayed command inside the recorded span that the recording lacks: a new one
        lo, hi = min(stamps) - STAMP_TOLERANCE, max(stamps) + STAMP_TOLERANCE
        paired = {k for k, _, _ in pairs}
        extra = [(k, (math.nan, math.nan), (out.speed, out.turn_rate))
                 for k, (_, stamp, out) in enumerate(decisions)
                 if k not in paired and lo <= stamp <= hi]
    matched, largest, first = 0, 0.0, None
    for k, rec, new in sorted(pairs + extra):
        diff = max(abs(rec[0] - new[0]), abs(rec[1] - new[1]))
        diff = math.inf if math.isnan(diff) else diff     # a command the recording lacks
        largest = max(largest, diff)
        if diff <= tolerance:
            matched += 1
        elif first is None:
            stamp = decisions[k][1]
            near = sorted(run.ranges, key=lambda r: abs(r[1] - stamp))[:5]
            first = Divergence(stamp, decisions[k][0] * 1e-9, rec, new,
                               tuple((r[1], r[2]) for r in sorted(near, key=lambda r: r[1])))
    return Comparison(run.bag, pairing, len(pairs) + left + len(extra), matched, largest,
                      tolerance, first, replayed.source, left, len(extra),
                      len(decisions) - len(pairs) - len(extra), tuple(notes), tail)


def what_if(run: RecordedRun, configs: dict[str, Replayable]) -> dict[str, dict[str, Any]]:
    """
    Replay the same ranges through several configurations; summarise each.

    Per configuration: the decisions, switches per second of the turn rate, the
    RMS of d_hat - d0 (the range error the pursuer believes), and where the bag has
    ground truth, the RMS of d_hat - d (how well its estimator tracks the truth).
    """
    out = {}
    span = max((run.ranges[-1][1] - run.ranges[0][1]), 1e-9)
    for name, config in configs.items():
        decisions = replay(run, config).decisions
        u = np.array([d.turn_rate for _, _, d in decisions])
        signs = np.sign(u[np.isfinite(u)])
        signs = signs[signs != 0]
        t = np.array([s for _, s, _ in decisions])
        d_hat = np.array([d.d_hat for _, _, d in decisions])
        ok = np.isfinite(d_hat)
        summary = {'decisions': decisions, 't': t, 'u': u, 'd_hat': d_hat,
                   'switches_per_second': float(np.count_nonzero(np.diff(signs))) / span,
                   'believed_rms': float(np.sqrt(np.mean(
                       (d_hat[ok] - config.settings.decisions.law.d0) ** 2)))
                   if ok.any() else math.nan, 'estimate_rms': None}
        if run.truth is not None and ok.any():
            truth = np.interp(t[ok], *run.truth)
            summary['estimate_rms'] = float(np.sqrt(np.mean((d_hat[ok] - truth) ** 2)))
        out[name] = summary
    return out
