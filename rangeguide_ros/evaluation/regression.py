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

:func:`~rangeguide_ros.bag.run.read_run` (the one bag reader) gives the run:
the range stream, the recorded commands (``cmd_vel`` as ``Twist`` or
``TwistStamped``, or ``guidance/command``), the pursuer's odometry and, where the
bag has both odometries, the ground-truth range. :func:`replay` runs the pursuer's own step
(:class:`~rangeguide_ros.core.guidance.step.PursuerStep`, with the rules of the
params file) on what the node saw, in the recorded order (log time): the
ranges with their stamps and log times (the node's arrival clock), the
robot's odometry (with ``ego_motion: odometry``), and the watchdog checks at
the stamps of the recorded commands that answer no range (the watchdog's
stops: they are compared too), and the jumps of a recorded ``/clock``.
:func:`compare` pairs recorded and new commands
(by stamp when the commands carry the range's stamp, else each range with the
first command logged after it) and finds the first divergence. No ROS needed.
"""

from __future__ import annotations

from bisect import bisect_left
from collections import Counter
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..bag.run import RecordedRun
from ..bag.storage import BagError
from ..core.guidance.controller import ControlOutput
from ..core.guidance.safety import SafetyConfig
from ..core.guidance.step import PursuerStep, StepRules
from ..params.pursuer_config import PursuerConfig

__all__ = ['Comparison', 'Divergence', 'compare', 'replay', 'what_if']


def _rules(config: PursuerConfig) -> StepRules:
    """Return the step rules of ``config``'s parameters (the node's defaults without them)."""
    if config.params:
        return StepRules.from_params(config.params)
    return StepRules(SafetyConfig(timeout=0.5))


STAMP_TOLERANCE = 1e-6   # [s] two stamps this close are one message's stamp


def _canonical(run: RecordedRun) -> Callable[[float], float]:
    """
    Return a map from a stamp to the range stamp it is (within :data:`STAMP_TOLERANCE`).

    A stamp of 1.8e9 s (the epoch) is a float with 0.24 us of resolution, and ``sec +
    nanosec 1e-9`` and ``ns 1e-9`` may differ in their last bits: a command answering
    a range carries that range's stamp, but not always the same float. Stamps that
    are no range's map to themselves.
    """
    stamps = sorted({stamp for _, stamp, _, _, _ in run.ranges})

    def of(stamp: float) -> float:
        i = bisect_left(stamps, stamp)
        near = [stamps[j] for j in (i - 1, i) if 0 <= j < len(stamps)]
        best = min(near, key=lambda x: abs(x - stamp), default=None)
        return best if best is not None and abs(best - stamp) <= STAMP_TOLERANCE else stamp
    return of


def _watchdog_stamps(run: RecordedRun) -> list[tuple[int, float]]:
    """
    Return (log time, stamp) of the recorded commands that answer no range: the watchdog's.

    Those are the commands of a stamp beyond one for each range of that stamp: in
    lockstep simulated time the watchdog may run at a range's stamp before that range
    arrives (its stop comes first, so the first commands of a stamp are taken).
    """
    of = _canonical(run)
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

    As the pursuer's jump callback: any backward step, a forward one beyond
    ``forward`` [s] (``range_timeout``). A forward jump is placed at the clock it
    jumps to (the readings on the new clock come after it; the recorder may log the
    ``/clock`` message itself before its own clock follows), a backward one at its
    log time.
    """
    jumps, last = [], None
    for log, now in run.clock:
        if last is not None and (now < last or now - last > forward):
            jumps.append((max(log, round(now * 1e9)) if now > last else log, now))
        last = now
    return jumps


def replay(run: RecordedRun, config: PursuerConfig, *, odometry: bool | None = None
           ) -> list[tuple[int, float, ControlOutput]]:
    """
    Return (log time, stamp, decision) for every range and recorded watchdog stop.

    The pursuer's step of ``config`` takes the ranges (arrival: their log time), the
    odometry when ``config`` reads it (``ego_motion: odometry``; ``odometry`` forces
    it on or off) and the watchdog checks at the recorded stops' stamps, in time
    order (odometry before a range logged at the same time, as the plant sends them).
    A range is placed at its log time (when it reached the pursuer, within transport
    latency); a watchdog check at its stop's stamp (the pursuer's clock when it ran;
    the log time if earlier): a stop logged after a range may have been made before it
    (in lockstep simulated time a silence passes faster than the recorder's clock
    follows; the live trio showed it), and at the same time as a range it comes first.
    A recorded ``/clock`` that jumps (:func:`_clock_jumps`) restarts the step as the
    node's jump callback does, before anything else at its time.
    A watchdog check's decision is the safe command while the rules say unsafe, else
    the held command marked ``accepted=False, reason='tracking'``.
    """
    run.require_ranges()
    if odometry is None:
        odometry = config.params.get('ego_motion') == 'odometry'
    t0 = run.ranges[0][0] * 1e-9 if run.ranges else 0.0
    step = PursuerStep(config, _rules(config), t0)
    # kinds in the order of one lockstep step: /clock, odometry, watchdog stop, range
    events: list[tuple[int, int, int]] = [(log, 3, k) for k, (log, *_) in enumerate(run.ranges)]
    if odometry:
        events += [(log, 1, k) for k, (log, *_) in enumerate(run.odometry)]
    stops = _watchdog_stamps(run)
    events += [(min(log, round(stamp * 1e9)), 2, k) for k, (log, stamp) in enumerate(stops)]
    jumps = _clock_jumps(run, step.rules.safety.timeout)
    events += [(at, 0, k) for k, (at, _) in enumerate(jumps)]
    events.sort()
    out: list[tuple[int, float, ControlOutput]] = []
    for log, kind, k in events:
        now = log * 1e-9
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
    return out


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
        return (f'first divergence at stamp {self.stamp:.3f} s (log {self.log_time:.3f} s): '
                f'recorded (v {self.recorded[0]:.4g}, u {self.recorded[1]:.4g}), now '
                f'(v {self.new[0]:.4g}, u {self.new[1]:.4g}); ranges around it: {around}')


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
                'tolerance': self.tolerance, 'ok': self.ok, 'first_divergence': first}


def _pairs(run: RecordedRun, decisions: list[tuple[int, float, ControlOutput]]
           ) -> tuple[str, list[tuple[int, tuple[float, float], tuple[float, float]]]]:
    """Return the pairing used and (range index, recorded, new) for each paired range."""
    stamped = [c for c in run.commands if c[1] is not None]
    if stamped:
        of = _canonical(run)
        by_stamp: dict[float, list[tuple[float, float]]] = {}
        for log, stamp, v, u in stamped:       # the commands of one stamp, in log order
            by_stamp.setdefault(of(stamp), []).append((v, u))
        pairs, taken = [], {}
        for k, (_, stamp, out) in enumerate(decisions):   # each with the next of its stamp
            key = of(stamp)
            n = taken.get(key, 0)
            if n < len(by_stamp.get(key, ())):
                pairs.append((k, by_stamp[key][n], (out.speed, out.turn_rate)))
                taken[key] = n + 1
        if len(pairs) >= 0.5 * len(decisions):
            return 'by stamp', pairs
    logs = [c[0] for c in run.commands]
    pairs = []
    for k, (log, _, out) in enumerate(decisions):
        j = bisect_left(logs, log)
        nxt = decisions[k + 1][0] if k + 1 < len(decisions) else math.inf
        if j < len(logs) and logs[j] < nxt:
            pairs.append((k, run.commands[j][2:], (out.speed, out.turn_rate)))
    return 'by order (each range with the first command logged after it)', pairs


def compare(run: RecordedRun, decisions: list[tuple[int, float, ControlOutput]], *,
            tolerance: float = 0.0) -> Comparison:
    """
    Compare the recorded commands with the replayed decisions.

    :raises BagError: if the bag has no recorded commands.
    """
    if run.command_topic is None or not run.commands:
        raise BagError(f'{run.bag}: no recorded commands to compare with (use --against to '
                       'compare two configurations instead)')
    pairing, pairs = _pairs(run, decisions)
    matched, largest, first = 0, 0.0, None
    for k, rec, new in pairs:
        diff = max(abs(rec[0] - new[0]), abs(rec[1] - new[1]))
        largest = max(largest, diff)
        if diff <= tolerance:
            matched += 1
        elif first is None:
            lo, hi = max(0, k - 2), min(len(run.ranges), k + 3)
            first = Divergence(decisions[k][1], decisions[k][0] * 1e-9, rec, new,
                               tuple((r[1], r[2]) for r in run.ranges[lo:hi]))
    return Comparison(run.bag, pairing, len(pairs), matched, largest, tolerance, first)


def what_if(run: RecordedRun, configs: dict[str, PursuerConfig]) -> dict[str, dict[str, Any]]:
    """
    Replay the same ranges through several configurations; summarise each.

    Per configuration: the decisions, switches per second of the turn rate, the
    RMS of d_hat - d0 (the range error the pursuer believes), and where the bag has
    ground truth, the RMS of d_hat - d (how well its estimator tracks the truth).
    """
    out = {}
    span = max((run.ranges[-1][1] - run.ranges[0][1]), 1e-9)
    for name, config in configs.items():
        decisions = replay(run, config)
        u = np.array([d.turn_rate for _, _, d in decisions])
        signs = np.sign(u[np.isfinite(u)])
        signs = signs[signs != 0]
        t = np.array([s for _, s, _ in decisions])
        d_hat = np.array([d.d_hat for _, _, d in decisions])
        ok = np.isfinite(d_hat)
        summary = {'decisions': decisions, 't': t, 'u': u, 'd_hat': d_hat,
                   'switches_per_second': float(np.count_nonzero(np.diff(signs))) / span,
                   'believed_rms': float(np.sqrt(np.mean((d_hat[ok] - config.law.d0) ** 2)))
                   if ok.any() else math.nan, 'estimate_rms': None}
        if run.truth is not None and ok.any():
            truth = np.interp(t[ok], *run.truth)
            summary['estimate_rms'] = float(np.sqrt(np.mean((d_hat[ok] - truth) ** 2)))
        out[name] = summary
    return out
