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
How often does the closed loop fail? Failure rates over random runs, with confidence.

A run (:class:`~rangeguide_ros.core.world.simulator.SimResult`) is judged by
:func:`judge_run` for three failures:

* **collision**: the true range falls below the pursuer's ``min_separation``;
* **lost**: |d - d0| exceeds ``lost_band`` (1 m) in the run's last
  :data:`LOST_WINDOW` (50 s, or the last third of a shorter run: the window of
  the metrics), or it never comes within ``tolerance`` (the params file's own
  tolerance, :func:`~rangeguide_ros.params.scenario.settling_band`: 0.05 m with an
  ideal sensor, 0.10 m with noise);
* **runaway**: d grows beyond its start plus ``runaway_margin`` (5 m).

Beside the verdicts, each run's settling time: the start of its first stretch of
``settle_hold`` = 10 s within the tolerance without a break (crossing d0 on the
way in is not settling; inf: never). Until 2026-12-24 "lost" was "never settled
in that sense, or beyond 1 m after it": on ``uwb_multipath`` every one of 205
runs so called of 10 000 tracked at the sensor's own error (0.075 m RMS), while
a settled run could stray to 1 m unflagged before its end.

:func:`clopper_pearson_upper` gives the exact one-sided binomial upper bound of
a rate seen k times in n runs (Clopper-Pearson): with k = 0 and n = 10 000 the
95 % bound is 3.0e-4. :func:`rate_candidates` draws runs uniformly from a
params file's falsification space (:mod:`~rangeguide_ros.core.analysis.falsify`: target
behaviour, start and sensor seed within the declared bounds), from start
distances of at least :func:`escape_distance`.

Why a least start distance: with range alone the pursuer cannot tell on which
side the target is, so its first full-rate turn may be towards it. Heading
straight at the target, a turn of radius R = v_2 / umax_2 brings it up to 2R
closer before it heads away, and the target closes up to v_1 pi / umax_2 during
that half turn. Before that, the sign of d' is unknown until the readings tell
it (:func:`detection_time`: two sensor periods at least, and with noise the time
a straight-line fit's slope needs to resolve the closing speed): meanwhile the
range may close at v_1 + v_2 (0.26 m at 5 Hz with Table I's speeds; 0.16 m for
``robot.yaml``, told 0.1 m of noise at 50 Hz: the filter weighs the readings by the
larger of the told and the true noise). Without that term ``falsify`` found a
5 Hz run from 1.97 m falling to 0.48 m against 0.5 m, and a ``robot.yaml`` run
from 1.43 m falling to 0.499 m. From nearer than min_separation plus all three, no
range-only law at constant speed can promise the separation; from farther, a
collision is a failure of the loop (estimator, law, rules), which is what the
rate measures.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Sequence

import numpy as np

from .falsify import Candidate, DIM, FAMILIES, FILE_MODEL, scenario_of, SearchSpace
from .theory import Bounds
from ..world.batch_loop import BatchRuns, each_run
from ..world.simulator import Scenario, SimResult, simulate

__all__ = ['Judgement', 'LOST_BAND', 'LOST_WINDOW', 'RATE_FAMILIES', 'RUNAWAY_MARGIN',
           'RunVerdict', 'batch_verdicts', 'clopper_pearson_upper', 'detection_time',
           'escapable', 'escape_distance', 'judge_run', 'rate_candidates', 'run_verdict',
           'scenario_verdicts']

RUNAWAY_MARGIN = 5.0     # [m] a range growing beyond its start plus this has run away
LOST_BAND = 1.0          # [m] |d - d0| beyond this in the last window: lost
LOST_WINDOW = 50.0       # [s] the last window (the metrics' steady state)
SETTLE_HOLD = 10.0       # [s] within the tolerance without a break: settled
# what the rates draw: the falsifier's families and the params file's own target model
RATE_FAMILIES = FAMILIES + (FILE_MODEL,)


def detection_time(closing: float, period: float, noise_std: float) -> float:
    """
    Return how long [s] readings take to tell the sign of a range closing at ``closing`` m/s.

    At least two sensor periods; with noise ``noise_std`` [m], the time a straight-line
    fit needs for its slope's standard deviation, noise * sqrt(12 T) / t^1.5, to fall
    to half the closing speed.
    """
    if period <= 0.0:
        return 0.0
    fit = (2.0 * noise_std * math.sqrt(12.0 * period) / closing) ** (2.0 / 3.0) \
        if noise_std > 0.0 and closing > 0.0 else 0.0
    return max(2.0 * period, fit)


def escape_distance(min_separation: float, vmax2: float, umax2: float, vmax1: float,
                    period: float = 0.0, noise_std: float = 0.0) -> float:
    """
    Return the least start distance [m] from which a half turn keeps ``min_separation``.

    ``period`` [s] and ``noise_std`` [m] are the sensor's: before d' has a sign
    (:func:`detection_time`) the range may close at vmax1 + vmax2.
    """
    closing = vmax1 + vmax2
    return (min_separation + 2.0 * vmax2 / umax2 + vmax1 * math.pi / umax2
            + closing * detection_time(closing, period, noise_std))


def escapable(space: SearchSpace, bounds: Bounds, min_separation: float) -> SearchSpace:
    """Return ``space`` with start distances of at least :func:`escape_distance`."""
    base = space.base       # the estimator resolves d' no faster than its told noise lets it
    least = escape_distance(min_separation, bounds.vmax2, bounds.umax2, bounds.vmax1,
                            1.0 / base.sensor.rate_hz,
                            max(base.sensor.noise_std, base.told_noise_std))
    lo, hi = space.r_range
    return replace(space, r_range=(max(lo, least), max(hi, least + 1.0)))


@dataclass(frozen=True)
class RunVerdict:
    """
    The failures of one run and what they rest on.

    ``nearest`` [m] is the smallest true range; ``settle_time`` [s] the start of the
    first stretch of ``settle_hold`` seconds within the tolerance (inf: never);
    ``worst_after_settle`` [m] the largest |d - d0| after it; ``farthest`` [m] the
    largest d minus its start; ``tail_error`` [m] the largest |d - d0| over the last
    window; ``within`` whether |d - d0| ever came within the tolerance.
    """

    collision: bool
    lost: bool
    runaway: bool
    nearest: float
    settle_time: float
    worst_after_settle: float
    farthest: float
    tail_error: float = math.nan
    within: bool = True


def _settled_at(t: np.ndarray, inside: np.ndarray, hold: float) -> int | None:
    """Return the index where the first stretch inside the band lasting ``hold`` begins."""
    start = None
    for k in range(len(t)):
        if not inside[k]:
            start = None
        elif start is None:
            start = k
        if start is not None and t[k] - t[start] >= hold:
            return start
    return None


@dataclass(frozen=True)
class Judgement:
    """How runs are judged: the tolerance and lost band [m], the windows [s]."""

    tolerance: float = 0.1
    lost_band: float = LOST_BAND
    lost_window: float = LOST_WINDOW
    settle_hold: float = SETTLE_HOLD
    runaway_margin: float = RUNAWAY_MARGIN

    def describe(self) -> str:
        """Return the definition of "lost" these settings give, in one line."""
        return (f'|d - d0| > {self.lost_band:g} m in the last {self.lost_window:g} s, or '
                f'never within {self.tolerance:g} m')


def judge_run(result: SimResult, min_separation: float,
              judgement: Judgement = Judgement()) -> RunVerdict:
    """Return the :class:`RunVerdict` of a run against ``min_separation`` [m]."""
    d, t = result.d, result.t
    j = judgement
    d0 = result.scenario.law.d0
    err = np.abs(d - d0)
    inside = err <= j.tolerance
    k = _settled_at(t, inside, j.settle_hold)
    settle = float(t[k]) if k is not None else math.inf
    after = float(err[k:].max()) if k is not None else math.nan
    window = min(j.lost_window, (float(t[-1]) - float(t[0])) / 3.0)
    tail = float(err[t >= t[-1] - window].max())
    within = bool(inside.any())
    farthest = float(d.max() - d[0])
    return RunVerdict(collision=bool(d.min() < min_separation),
                      lost=bool(not within or tail > j.lost_band),
                      runaway=bool(farthest > j.runaway_margin), nearest=float(d.min()),
                      settle_time=settle, worst_after_settle=after, farthest=farthest,
                      tail_error=tail, within=within)


def run_verdict(space: SearchSpace, min_separation: float, judgement: Judgement,
                c: Candidate) -> RunVerdict:
    """Simulate one candidate and judge it (a top-level function: it runs in workers)."""
    return judge_run(simulate(scenario_of(space, c)), min_separation, judgement)


def batch_verdicts(space: SearchSpace, min_separation: float, judgement: Judgement,
                   candidates: Sequence[Candidate]) -> list[RunVerdict]:
    """
    Return :func:`run_verdict` of each candidate, the runs advanced together where they can.

    Candidates whose scenarios :func:`~rangeguide_ros.core.world.batch_loop.batched`
    picks run as one batch (the same verdicts, bit for bit: ``test_batch_loop.py``);
    a run that leaves the batch's path, and every other candidate, is simulated alone.
    A top-level function: a worker takes a batch.
    """
    return scenario_verdicts([scenario_of(space, c) for c in candidates], min_separation,
                             judgement)


def scenario_verdicts(scenarios: Sequence[Scenario], min_separation: float,
                      judgement: Judgement) -> list[RunVerdict]:
    """Return :func:`judge_run` of each scenario's run (see :func:`batch_verdicts`)."""
    j = judgement

    def from_batch(b: BatchRuns, k: int, _: Scenario) -> RunVerdict:
        within, tail = bool(b.within[k]), float(b.tail_error[k])
        return RunVerdict(collision=bool(b.nearest[k] < min_separation),
                          lost=bool(not within or tail > j.lost_band),
                          runaway=bool(b.farthest[k] > j.runaway_margin),
                          nearest=float(b.nearest[k]), settle_time=float(b.settle_time[k]),
                          worst_after_settle=float(b.worst_after_settle[k]),
                          farthest=float(b.farthest[k]), tail_error=tail, within=within)
    return each_run(scenarios, from_batch,
                    lambda sc: judge_run(simulate(sc), min_separation, judgement),
                    tolerance=j.tolerance, hold=j.settle_hold, window=j.lost_window)


def rate_candidates(n: int, seed: int) -> list[Candidate]:
    """Return n candidates drawn uniformly: family (:data:`RATE_FAMILIES`), cube, seed."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        family = RATE_FAMILIES[int(rng.integers(len(RATE_FAMILIES)))]
        x = tuple(float(v) for v in rng.random(DIM))
        out.append(Candidate(family, x, int(rng.integers(0, 2 ** 31 - 1))))
    return out


def _binomial_cdf(k: int, n: int, p: float) -> float:
    """Return P(X <= k) for X ~ Binomial(n, p)."""
    if p <= 0.0:
        return 1.0
    if p >= 1.0:
        return 1.0 if k >= n else 0.0
    lp, lq = math.log(p), math.log1p(-p)
    terms = [math.lgamma(n + 1) - math.lgamma(i + 1) - math.lgamma(n - i + 1) + i * lp
             + (n - i) * lq for i in range(k + 1)]
    top = max(terms)
    return min(1.0, math.exp(top) * sum(math.exp(x - top) for x in terms))


def clopper_pearson_upper(k: int, n: int, confidence: float = 0.95) -> float:
    """
    Return the exact one-sided upper confidence bound of a rate seen k times in n runs.

    The p with P(X <= k; n, p) = 1 - confidence (Clopper-Pearson); 1 for k = n.

    :raises ValueError: for counts without meaning.
    """
    if not (isinstance(n, int) and n >= 1 and isinstance(k, int) and 0 <= k <= n):
        raise ValueError(f'need integers 0 <= k <= n, n >= 1; got k={k!r}, n={n!r}')
    if not 0.0 < confidence < 1.0:
        raise ValueError(f'confidence must lie in (0, 1), got {confidence!r}')
    alpha = 1.0 - confidence
    if k == n:
        return 1.0
    if k == 0:
        return 1.0 - alpha ** (1.0 / n)
    lo, hi = k / n, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if _binomial_cdf(k, n, mid) > alpha:
            lo = mid
        else:
            hi = mid
    return hi
