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
Falsification: search the declared bounds for the target that hurts the closed loop most.

The search space of one params file (:class:`SearchSpace`):

* the target's behaviour, one of :data:`FAMILIES`: ``piecewise`` (speed and
  turn-rate commands held over :data:`SEGMENTS` equal segments) or a
  closed-loop adversary that reacts to the pursuer's pose — ``mimic`` (copies
  its heading), ``evasive`` (flees), ``cut_inside`` (turns into it) — with its
  gain, a heading offset and a speed fraction;
* the start: distance (meeting condition (6) when the theorem applies at all),
  bearing and both headings;
* the seed of the sensor's noise.

(The failure rates, :mod:`~.rates`, also draw ``file``: the params file's own
target model and settings from a drawn start; the search does not.)

A candidate is a family, a point of the unit cube [0, 1]^:data:`DIM` and a seed.
Every command is saturated by the target's kinematics to the bounds the pursuer
declares (``target.*``), so no candidate leaves them. The objective is the
scalar simulator's metric of the run (:meth:`SimResult.metrics`): ``final``, the
largest |d - d0| over the last 50 s, ``settle``, the settling time, or
``nearest``, how far inside d0 the run came (d0 minus its smallest range: a
search for a collision). Every outcome also keeps the run's nearest approach
and the largest growth of its range, whatever the objective. The
simulator is the user's own loop (estimator, sensor noise and rate, latency,
actuator lag): what ``simulate`` runs, so a case written by :func:`case_tables`
reproduces the value exactly.

The optimiser is the cross-entropy method (:func:`cross_entropy`): per family a
Gaussian over the cube and a categorical distribution over families, refitted to
the best fifth of each generation, with elitism: after the first generation half
of each is drawn close around the best candidate so far. Why: the objective is
a non-smooth function of a bang-bang loop (no gradient), the space mixes a categorical choice with
continuous settings (CMA-ES and differential evolution take only the latter),
each generation is one batch of independent runs (parallel over processes or a
Dask cluster without changing the result), and the draws come from one seeded
generator (the same seed gives the same search on any number of workers).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .theory import Bounds, check
from ..kinematics import UnicycleLimits, UnicycleState
from ..world.batch_loop import BatchRuns, each_run
from ..world.simulator import Scenario, SimResult, simulate
from ..world.targets import ADVERSARIES, run_length

__all__ = ['DIM', 'FAMILIES', 'FILE_MODEL', 'OBJECTIVES', 'SEGMENTS', 'Candidate', 'Outcome',
           'SearchResult', 'quick_worst', 'SearchSpace', 'batch_outcomes', 'case_tables',
           'cross_entropy',
           'evaluate', 'least_start_distance', 'outcome_of', 'scenario_of', 'search_space']

FAMILIES = ('piecewise',) + ADVERSARIES
FILE_MODEL = 'file'          # a candidate of the params file's own target model (the rates')
OBJECTIVES = ('final', 'settle', 'nearest')
SEGMENTS = 6
START, ADVERSARY = 4, 3                       # cube coordinates of the start, of an adversary
DIM = START + ADVERSARY + 2 * SEGMENTS
GAIN_RANGE = (0.5, 50.0)                      # [1/s], searched on a log scale
OFFSET_RANGE = 0.25                            # [rad], +- this
SPREAD = 5.0                                  # [m] of start distances beyond the lower bound


@dataclass(frozen=True)
class SearchSpace:
    """
    What may vary, around a base scenario.

    :param base: the params file's scenario (the user's loop).
    :param limits: the target bounds the pursuer declares (vmax_1, umax_1, amax_1).
    :param r_range: start distances [m].
    :param meets_6: the lower end meets condition (6) (the theorem applies).
    :param objective: ``final``, ``settle`` or ``nearest`` (see the module).
    :param band: settling band [m] of the metrics.
    """

    base: Scenario
    limits: UnicycleLimits
    r_range: tuple[float, float]
    meets_6: bool
    objective: str = 'final'
    band: float = 0.05


@dataclass(frozen=True)
class Candidate:
    """A family, a point of the unit cube and a sensor seed."""

    family: str
    x: tuple[float, ...]
    seed: int


@dataclass(frozen=True)
class Outcome:
    """The value of one candidate and the metrics behind it."""

    value: float
    final_error: float
    settle_time: float
    steady_rms: float
    nearest: float = math.nan     # [m] smallest true range of the run
    farthest: float = math.nan    # [m] largest true range minus the first


@dataclass
class SearchResult:
    """Every evaluated candidate with its outcome, in order; the best one."""

    evaluated: list[tuple[Candidate, Outcome]] = field(default_factory=list)
    generations: int = 0

    @property
    def best(self) -> tuple[Candidate, Outcome] | None:
        """Return the candidate with the largest value (the first one on ties)."""
        if not self.evaluated:
            return None
        return max(self.evaluated, key=lambda co: co[1].value)


def search_space(base: Scenario, bounds: Bounds, *, objective: str = 'final',
                 band: float = 0.05) -> SearchSpace:
    """
    Return the space of a params file's scenario and the bounds its pursuer declares.

    Start distances meet (6) when the theorem holds for some lambda at a large
    enough d(0); otherwise they range over the ones the user could meet.
    """
    if objective not in OBJECTIVES:
        raise ValueError(f'objective must be one of {", ".join(OBJECTIVES)}, got {objective!r}')
    s = base.pursuer_start
    r_file = math.hypot(base.target_start.x - s.x, base.target_start.y - s.y)
    need = least_start_distance(bounds)
    if need is not None:
        r_lo, r_hi = need, need + SPREAD
    else:
        r_lo, r_hi = 0.5 * bounds.d0, max(r_file, bounds.d0) + SPREAD
    limits = UnicycleLimits(bounds.vmax1, bounds.umax1, bounds.amax1)
    return SearchSpace(base, limits, (r_lo, r_hi), need is not None, objective, band)


def least_start_distance(bounds: Bounds) -> float | None:
    """Return (to 0.1 %) the least d(0) at which the theorem holds, or None if none does."""
    def holds(d: float) -> bool:
        return check(replace(bounds, d_init=d)).holds
    hi = 1e6
    if not holds(hi):
        return None
    lo = 0.0
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def scenario_of(space: SearchSpace, c: Candidate) -> Scenario:
    """Return the scenario a candidate stands for."""
    x = c.x
    r = space.r_range[0] + x[0] * (space.r_range[1] - space.r_range[0])
    bearing, heading_p, heading_t = (2.0 * math.pi * v - math.pi for v in x[1:START])
    lim = space.limits
    a = x[START:START + ADVERSARY]
    speed_fraction = float(a[2])
    settings: dict[str, Any]
    if c.family == FILE_MODEL:         # the params file's own target, from another start
        model, settings = space.base.target_model, dict(space.base.target_settings)
        speed_fraction = (min(space.base.target_start.v / lim.max_speed, 1.0)
                          if lim.max_speed > 0.0 else 0.0)
        p0 = UnicycleState(0.0, 0.0, heading_p)
        t0 = UnicycleState(r * math.cos(bearing), r * math.sin(bearing), heading_t,
                           speed_fraction * lim.max_speed)
        return replace(space.base, pursuer_start=p0, target_start=t0, target_limits=lim,
                       sensor_seed=c.seed, target_seed=c.seed)
    if c.family == 'piecewise':
        seg = x[START + ADVERSARY:]
        step = space.base.duration / SEGMENTS
        model, settings = 'scripted', {
            'times': [k * step for k in range(SEGMENTS)],
            'speeds': [float(v) * lim.max_speed for v in seg[:SEGMENTS]],
            'turn_rates': [(2.0 * float(v) - 1.0) * lim.max_turn_rate for v in seg[SEGMENTS:]]}
        speed_fraction = float(seg[0])
    else:
        g_lo, g_hi = GAIN_RANGE
        model, settings = c.family, {
            'gain': math.exp(math.log(g_lo) + float(a[0]) * math.log(g_hi / g_lo)),
            'offset': (2.0 * float(a[1]) - 1.0) * OFFSET_RANGE,
            'speed_fraction': speed_fraction}
    p0 = UnicycleState(0.0, 0.0, heading_p)
    t0 = UnicycleState(r * math.cos(bearing), r * math.sin(bearing), heading_t,
                       speed_fraction * lim.max_speed)
    return replace(space.base, pursuer_start=p0, target_start=t0, target_limits=lim,
                   target_model=model, target_settings=settings, sensor_seed=c.seed)


def outcome_of(space: SearchSpace, result: SimResult) -> Outcome:
    """Return the objective and metrics of a run."""
    m = result.metrics(space.band)
    settle = m.settle_time if math.isfinite(m.settle_time) else result.scenario.duration
    nearest = float(result.d.min())
    value = {'final': m.steady_max, 'settle': settle,
             'nearest': space.base.law.d0 - nearest}[space.objective]
    return Outcome(float(value), float(m.steady_max), float(m.settle_time),
                   float(m.steady_rms), nearest, float(result.d.max() - result.d[0]))


def evaluate(space: SearchSpace, c: Candidate) -> Outcome:
    """Simulate one candidate (a top-level function: it runs in worker processes)."""
    return outcome_of(space, simulate(scenario_of(space, c)))


def batch_outcomes(space: SearchSpace, candidates: Sequence[Candidate]) -> list[Outcome]:
    """
    Return :func:`evaluate` of each candidate, the runs advanced together where they can.

    The scenarios :func:`~rangeguide_ros.core.world.batch_loop.batched` picks run
    as one batch with the scalar simulator's decisions and figures, bit for bit
    (``test_batch_loop.py``); a run that leaves the batch's path, and every other
    candidate, is simulated alone. A top-level function: a worker takes a batch.
    """
    d0 = space.base.law.d0

    def from_batch(b: BatchRuns, k: int, scenario: Scenario) -> Outcome:
        steady = b.steady
        assert steady is not None
        settle = float(steady.settle_time[k])
        value = {'final': float(steady.largest[k]),
                 'settle': settle if math.isfinite(settle) else scenario.duration,
                 'nearest': d0 - float(b.nearest[k])}[space.objective]
        return Outcome(value, float(steady.largest[k]), settle, float(steady.rms[k]),
                       float(b.nearest[k]), float(b.farthest[k]))
    return each_run([scenario_of(space, c) for c in candidates], from_batch,
                    lambda sc: outcome_of(space, simulate(sc)), tolerance=space.band,
                    hold=0.0, window=50.0, band=space.band)


def case_tables(result: SimResult) -> tuple[list[float], list[float], list[float]]:
    """Return a run's target commands as a scripted table (times, speeds, turn rates)."""
    cmd = result.target_command
    return run_length(result.t.tolist(), cmd[:, 0].tolist(), cmd[:, 1].tolist())


def _draw(rng: np.random.Generator, n: int, probs: np.ndarray, mean: np.ndarray,
          std: np.ndarray) -> list[Candidate]:
    families = rng.choice(len(FAMILIES), size=n, p=probs)
    out = []
    for f in families:
        x = np.clip(mean[f] + std[f] * rng.standard_normal(DIM), 0.0, 1.0)
        out.append(Candidate(FAMILIES[f], tuple(float(v) for v in x),
                             int(rng.integers(0, 2 ** 31 - 1))))
    return out


def _around(rng: np.random.Generator, best: Candidate, n: int, std: float) -> list[Candidate]:
    """Return n candidates of the best one's family near it (the elitist half of a generation)."""
    out = []
    for _ in range(n):
        x = np.clip(np.array(best.x) + std * rng.standard_normal(DIM), 0.0, 1.0)
        out.append(Candidate(best.family, tuple(float(v) for v in x),
                             int(rng.integers(0, 2 ** 31 - 1))))
    return out


def _seeds(rng: np.random.Generator) -> list[Candidate]:
    """Return the first candidates: each adversary at its plain setting, a full-turn script."""
    x = np.full(DIM, 0.5)
    x[0], x[START + 2] = 0.0, 1.0                 # nearest start, full speed
    x[START] = math.log(5.0 / GAIN_RANGE[0]) / math.log(GAIN_RANGE[1] / GAIN_RANGE[0])
    x[START + ADVERSARY:START + ADVERSARY + SEGMENTS] = 1.0
    x[START + ADVERSARY + SEGMENTS:] = 1.0
    return [Candidate(f, tuple(float(v) for v in x), int(rng.integers(0, 2 ** 31 - 1)))
            for f in FAMILIES]


def cross_entropy(space: SearchSpace,
                  evaluate_many: Callable[[Sequence[Candidate]], Iterable[Outcome]], *,
                  population: int = 16, generations: int = 8, seed: int = 0,
                  elite_fraction: float = 0.2, smoothing: float = 0.7, local: float = 0.03,
                  stop: Callable[[SearchResult], bool] | None = None) -> SearchResult:
    """
    Maximise the objective over the space with the cross-entropy method.

    :param evaluate_many: evaluates a batch of candidates, returning outcomes in order
        (in this process, on worker processes or on a Dask cluster).
    :param local: after the first generation, half of each one is drawn around the best
        candidate so far (this standard deviation on the unit cube), half from the fitted
        distributions: the search climbs the sharp ridges a bang-bang loop has while it
        keeps exploring.
    :param stop: asked after each generation; True ends the search (a time budget).
    :return: every candidate evaluated, in order; an interrupted search
        (KeyboardInterrupt) keeps what finished before it in ``evaluated``.
    """
    if population < 2 or generations < 1:
        raise ValueError('need population >= 2 and generations >= 1')
    rng = np.random.default_rng(seed)
    k = len(FAMILIES)
    probs = np.full(k, 1.0 / k)
    first = _seeds(rng)
    mean = np.array([c.x for c in first])      # each family starts around its plain setting
    std = np.full((k, DIM), 0.15)
    n_elite = max(2, int(math.ceil(elite_fraction * population)))
    result = SearchResult()
    for g in range(generations):
        if g == 0:
            batch = list(first[:population])
        else:
            best = result.best
            assert best is not None, 'the first generation found a best case'
            batch = _around(rng, best[0], population // 2, local)
        batch += _draw(rng, population - len(batch), probs, mean, std)
        for c, o in zip(batch, evaluate_many(batch)):
            result.evaluated.append((c, o))
        result.generations = g + 1
        scored = result.evaluated[-len(batch):]
        elites = sorted(scored, key=lambda co: -co[1].value)[:n_elite]
        counts = np.array([sum(c.family == f for c, _ in elites) for f in FAMILIES], float)
        probs = smoothing * counts / counts.sum() + (1.0 - smoothing) * probs
        probs = np.maximum(probs, 0.02)
        probs /= probs.sum()
        for i, f in enumerate(FAMILIES):
            xs = np.array([c.x for c, _ in elites if c.family == f])
            if len(xs):
                mean[i] = smoothing * xs.mean(axis=0) + (1.0 - smoothing) * mean[i]
            if len(xs) >= 2:
                std[i] = np.maximum(smoothing * xs.std(axis=0) + (1.0 - smoothing) * std[i],
                                    0.02)
        if stop is not None and stop(result):
            break
    return result


def quick_worst(space: SearchSpace, runner: Any, runs: int, seed: int = 0,
                progress: Any = None) -> tuple[Candidate, Outcome] | None:
    """
    Return the worst case of a short search: generations of 8, :func:`quick_runs` in all.

    :param runner: has ``run_batched(fn, items, *args, progress=)`` (a
        :class:`~rangeguide_ros.app.parallel.Runner`): a generation goes out in batches
        (:func:`batch_outcomes`).
    :param progress: stepped once a run (an :class:`~rangeguide_ros.app.progress.Progress`).
    """
    return cross_entropy(space, lambda batch: runner.run_batched(batch_outcomes, batch, space,
                                                                 progress=progress),
                         population=8, generations=max(runs // 8, 1), seed=seed).best


def quick_runs(runs: int) -> int:
    """Return how many runs :func:`quick_worst` makes when asked for ``runs``."""
    return 8 * max(runs // 8, 1)
