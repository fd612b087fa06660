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
The scalar simulator's runs advanced together as arrays, where their decisions can be.

:func:`simulate` (:mod:`.simulator`) runs one scenario through the pursuer's
machine, one event at a time. For the scenarios :func:`batch_problem` accepts,
:func:`run_batch` advances N of them in lockstep with numpy and takes, run by
run and step by step, the same decisions with the same arithmetic: each run's
readings from its own sensor streams (:class:`~.sensor_batch.BatchChannel`, or the
range itself for an ideal sensor), d' from ``finite_difference``'s quotient or
kalman_turn (:class:`~rangeguide_ros.core.estimation.turning_batch.BatchTurnKalman`),
the gate's test on the filter's prediction (a refused reading skipped by that run's
filter, its command held; ``recover_after`` consecutive refusals that agree taken as
a real jump, the suspects first, :class:`_Suspects`), the law of
:mod:`~rangeguide_ros.core.guidance.law` itself (its functions take arrays), both
robots moved by
:func:`~rangeguide_ros.core.kinematics.step_arrays` (the same arcs as
:func:`~rangeguide_ros.core.kinematics.step`, speed ramps included), and the
range ``math.hypot`` element by element (numpy's hypot differs from it in the
last bit on 0.6 % of pairs).
``test_batch_loop.py`` holds every array equal, bit for bit, to :func:`simulate`'s.

Where a run would leave that path, the machine would decide otherwise than the
arrays do: a stream the stream rule distrusts (counted as the machine counts it,
:class:`_Stream`) or a silence the silence rule would see, suspects whose times
differ from their peers', a reading below ``min_separation`` (believed, and the
safety rule told), one the sensor does not deliver as a finite positive reading, an
odometry sample the machine refuses, or a filter that marks itself off (and, with
exact odometry as the filter's input, any refusal). Such a run is marked
``off_path`` from that step on and its figures are not to be used: the caller
simulates it alone (:func:`each_run`). Exact odometry at the range's rate on an
ideal plant (``robot.yaml``'s simulation) is followed: the filter's input is then
the motion of the interval before. Drives that lag move by
:class:`~.robot_batch.BatchPlant`, whose odometry samples (scale error, gyro bias,
noise, at their own rate) feed the filter's schedule when it is told the turn lag;
the law then decides on the estimate one lag ahead, and the layer's integrator
runs run by run. What :func:`batch_problem` names (odometry faults, odometry with
errors without a turn lag told, control ticks, latency, duplicates and reordering,
calibration) runs in the scalar simulator as before.

What a sweep needs of a run is kept as it goes (the whole series of N runs of
150 000 steps would not fit): the nearest and the farthest range, the first
stretch of ``hold`` seconds within ``tolerance`` of d0 (the settling time) and
the largest |d - d0| after its start, whether the run ever came within the
tolerance, and the largest |d - d0| over the last ``window`` seconds.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import Any, Callable, cast, Sequence, TypeVar

import numpy as np

from .robot_batch import BatchPlant, OdometryArrays
from .sensor import RangeSensorConfig
from .sensor_batch import BatchChannel
from .simulator import _TIME_TOL, Scenario
from .targets import (CutInside, Evasive, make_target_model, Mimic, Scripted, Sinusoidal,
                      Stationary, TargetModel)
from ..elementwise import arctan2, each
from ..estimation.base import RangeRateEstimator
from ..estimation.registry import make_estimator
from ..estimation.turning_batch import batch_refusal, BatchTurnKalman
from ..guidance.law import sliding_variable, turn_rate_command
from ..guidance.safety import SafetyConfig
from ..guidance.step import odometry_bounds
from ..kinematics import step_arrays, UnicycleState, wrap_angle

__all__ = ['BatchRuns', 'batch_problem', 'batched', 'each_run', 'MIN_BATCH', 'run_batch',
           'Steady']

T = TypeVar('T')

MIN_BATCH = 6    # fewer runs go one at a time: a step of the batch costs ~0.5 ms whatever N

_STEERING = {Mimic: 1, Evasive: 2, CutInside: 3}      # 0: a command table (scripted, still)
_SINE = 4                                             # sinusoidal


def batch_problem(s: Scenario) -> str:
    """Return why ``s`` cannot run in a batch ('' if it can)."""
    checks = (
        (s.estimator in ('finite_difference', 'kalman_turn'), f'estimator {s.estimator}'),
        (s.estimator != 'finite_difference' or not s.estimator_settings,
         'finite_difference with settings'),
        (s.estimator != 'finite_difference' or s.sensor == _ideal(s.sensor),
         'finite_difference on a sensor that is not ideal'),
        (s.faults.latency == 0.0 and s.faults.duplicate_probability == 0.0
         and s.faults.reorder_probability == 0.0 and s.faults.clock_stall is None,
         'transport faults'),
        (s.control_rate_hz is None, 'a control rate'),
        (not s.odometry.enabled or s.odometry.fault == 'none', 'odometry faults'),
        (not s.odometry.enabled or _exact_odometry(s) or _turn_lag(s) > 0.0,
         'odometry with errors, at another rate than the range or on a lagged plant, '
         'without a turn lag told'),
        (not s.exact_rate, 'the exact-rate floor'),
        (s.rules.range_offset == 0.0 and s.rules.range_scale == 1.0, 'a calibration'),
        (1.0 / s.sensor.rate_hz < s.rules.safety.timeout,      # else each reading restarts
         'a range_timeout within a sensor period'))
    problem = next((why for ok, why in checks if not ok), '')
    if not problem and s.estimator == 'kalman_turn':
        problem = batch_refusal(_filters([s]))
    return problem


def _filters(scenarios: Sequence[Scenario]) -> list[RangeRateEstimator]:
    """
    Return a fresh scalar filter a scenario: one made for each distinct set of settings.

    A batch reads their settings and never runs them (:class:`BatchTurnKalman`), so
    runs that name the same settings share one: a sweep's thousands of runs made a
    filter each (0.4 ms apiece, twice: :func:`batch_problem` asks too).
    """
    out = []
    for s in scenarios:
        key = (s.estimator, tuple(sorted(s.estimator_settings.items())))
        try:
            out.append(_made[key])
        except KeyError:
            if len(_made) >= _MADE_MAX:         # a search drawing the settings too
                _made.clear()
            out.append(_made.setdefault(key, make_estimator(s.estimator,
                                                            **dict(s.estimator_settings))))
        except TypeError:                      # a setting that does not hash
            out.append(make_estimator(s.estimator, **dict(s.estimator_settings)))
    return out


_made: dict[tuple[str, tuple[tuple[str, Any], ...]], RangeRateEstimator] = {}
_MADE_MAX = 256


def _turn_lag(s: Scenario) -> float:
    """Return the turn lag [s] kalman_turn is told (0: none, or another estimator)."""
    return float(s.estimator_settings.get('turn_lag', 0.0)) if s.estimator == 'kalman_turn' \
        else 0.0


def _exact_odometry(s: Scenario) -> bool:
    """
    Tell whether the odometry reports, once a reading, exactly the motion applied.

    Without errors or faults, at the range's rate, on an ideal plant, no turn lag told:
    its one sample an interval comes at the interval's end (the next reading's time)
    with the speed and turn rate the plant applied over it, so kalman_turn's input over
    each interval is the previous interval's (the commands themselves are not its
    input then).
    """
    o = s.odometry
    return (o.rate_hz == s.sensor.rate_hz and o.fault == 'none' and o.scale_error == 0.0
            and o.gyro_bias == 0.0 and o.speed_noise == 0.0 and o.turn_noise == 0.0
            and s.estimator == 'kalman_turn' and s.actuator.ideal and _turn_lag(s) == 0.0)


def batched(scenarios: Sequence[Scenario]) -> list[int]:
    """
    Return the indices of the scenarios worth advancing together (the rest run alone).

    Those :func:`batch_problem` accepts, if there are at least :data:`MIN_BATCH` of
    them: below that the batch's fixed cost a step exceeds the scalar loop's.
    """
    together = [i for i, sc in enumerate(scenarios) if not batch_problem(sc)]
    return together if len(together) >= MIN_BATCH else []


def each_run(scenarios: Sequence[Scenario], from_batch: Callable[[BatchRuns, int, Scenario], T],
             alone: Callable[[Scenario], T], **batch_args: Any) -> list[T]:
    """
    Return one result a scenario: from the batch where it followed the run, else alone.

    The scenarios :func:`batched` picks run together (:func:`run_batch` with
    ``batch_args``); ``from_batch(runs, k, scenario)`` reads run k's result off them,
    unless the run left the batch's path. Those runs, and every other scenario, go to
    ``alone`` (the scalar simulator).
    """
    together = batched(scenarios)
    out: list[T | None] = [None] * len(scenarios)
    if together:
        runs = run_batch([scenarios[i] for i in together], **batch_args)
        for k, i in enumerate(together):
            if not runs.off_path[k]:
                out[i] = from_batch(runs, k, scenarios[i])
    return [o if o is not None else alone(sc) for o, sc in zip(out, scenarios)]


def _ideal(sensor: RangeSensorConfig) -> RangeSensorConfig:
    return RangeSensorConfig(rate_hz=sensor.rate_hz, min_range=sensor.min_range,
                             max_range=sensor.max_range)


@dataclass
class BatchRuns:
    """
    What N runs kept, one array entry per run (see the module docstring).

    ``settle_time`` [s] is inf for a run that never settled and ``worst_after_settle``
    [m] NaN then; ``off_path`` marks the runs whose figures must come from the
    scalar simulator. With ``record``, ``series`` holds per step (t, d, u, the
    pursuer's x, y, theta and the target's x, y, theta), each (steps, N).
    """

    nearest: np.ndarray
    first: np.ndarray
    farthest: np.ndarray
    within: np.ndarray
    settle_time: np.ndarray
    worst_after_settle: np.ndarray
    tail_error: np.ndarray
    off_path: np.ndarray
    series: dict[str, np.ndarray] | None = None
    steady: Steady | None = None


@dataclass
class Steady:
    """
    Each run's :func:`~rangeguide_ros.core.metrics.compute_metrics` figures a search needs.

    ``settle_time`` [s] after which |d - d0| stays within the band (inf: the last
    sample is outside); ``rms`` and ``largest`` |d - d0| [m] over the steady window
    (the last 50 s, or the last third of a shorter run): the same arithmetic, so
    the same bits.
    """

    settle_time: np.ndarray
    rms: np.ndarray
    largest: np.ndarray


def _same(scenarios: Sequence[Scenario]) -> None:
    """Refuse a batch whose runs differ where the arrays need one value."""
    s0 = scenarios[0]
    for s in scenarios:
        problem = batch_problem(s)
        if problem:
            raise ValueError(f'not a batch scenario: {problem}')
        if (s.sensor, s.faults, s.estimator, s.duration, s.pursuer_limits, s.target_limits,
                s.law.speed, s.law.max_turn_rate, s.law.boundary_layer, s.law.layer_integral,
                s.gate, s.rules, s.actuator, s.odometry) != (
                s0.sensor, s0.faults, s0.estimator, s0.duration, s0.pursuer_limits,
                s0.target_limits, s0.law.speed, s0.law.max_turn_rate, s0.law.boundary_layer,
                s0.law.layer_integral, s0.gate, s0.rules, s0.actuator, s0.odometry):
            raise ValueError('a batch needs one sensor and its faults, estimator, duration, '
                             'set of limits, speed, turn rate, boundary layer and its '
                             'integrator, gate, set of rules, plant and odometry')


Targets = tuple[dict[str, np.ndarray], list[tuple[int, TargetModel]]]


def _targets(scenarios: Sequence[Scenario]) -> Targets:
    """
    Return the target models as arrays (kind, speed, gain, offset, command table), and others.

    Scripted, still, sinusoidal and the three steering adversaries are arrays (a
    sinusoid's ``gain`` its amplitude, ``offset`` its phase, ``period``); any other
    model (random, straight, ...) is returned with its run's index and asked for its
    command run by run, as the scalar simulator asks it.
    """
    models = [make_target_model(s.target_model, s.target_limits, seed=s.target_seed,
                                **dict(s.target_settings)) for s in scenarios]
    tables = [m for m in models if isinstance(m, Scripted)]
    width = max((len(m.times) for m in tables), default=1)
    n = len(models)
    out = {'kind': np.zeros(n, dtype=int), 'speed': np.zeros(n), 'gain': np.zeros(n),
           'offset': np.zeros(n), 'period': np.ones(n), 'times': np.full((n, width), math.inf),
           'speeds': np.zeros((n, width)), 'turns': np.zeros((n, width))}
    others: list[tuple[int, TargetModel]] = []
    for i, m in enumerate(models):
        if isinstance(m, (Mimic, Evasive, CutInside)):
            out['kind'][i] = _STEERING[type(m)]
            out['speed'][i], out['gain'][i], out['offset'][i] = m.speed, m.gain, m.offset
        elif isinstance(m, Sinusoidal):
            out['kind'][i] = _SINE
            out['speed'][i], out['gain'][i] = m.limits.max_speed, m.amplitude
            out['offset'][i], out['period'][i] = m.phase, m.period
        elif isinstance(m, Scripted):
            k = len(m.times)
            out['times'][i, :k], out['speeds'][i, :k], out['turns'][i, :k] = (
                m.times, m.speeds, m.turn_rates)
        elif isinstance(m, Stationary):
            out['times'][i, 0] = 0.0            # one segment of (0, 0): what it commands
        else:
            out['kind'][i] = -1
            others.append((i, m))
    return out, others


class _Differences:
    """The ``finite_difference`` estimator of N runs: the quotient of the last two readings."""

    def __init__(self, n: int) -> None:
        """Start with no reading."""
        self.d = self.rate = np.zeros(n)
        self.t: float | None = None
        self.off = np.zeros(n, dtype=bool)      # it never leaves the path itself
        self.skips = False                      # every run takes every reading

    @property
    def last(self) -> float:
        """Return the time [s] of the last reading (every run's)."""
        assert self.t is not None
        return self.t

    def expected(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Return the reading each run expects at t [s] and the noise it uses (None)."""
        assert self.t is not None
        return self.d + self.rate * max(0.0, t - self.t), None

    def update(self, t: float, z: np.ndarray,
               take: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Take the readings z [m] at t [s] (every run: ``take`` unused); return d_hat, d'_hat."""
        self.rate = np.zeros(z.size) if self.t is None else (z - self.d) / (t - self.t)
        self.d, self.t = z, t
        return z, self.rate

    def decision(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Return what the law decides on at t [s]: the estimate itself (None)."""
        return None

    def command(self, t: float, speed: float, u: np.ndarray, decided: np.ndarray,
                applied: np.ndarray | None = None) -> None:
        """Take the command: nothing to do (the quotient takes no input)."""

    def odometry(self, sample: OdometryArrays) -> None:
        """Take odometry: never (finite differences take none)."""


class _Turning:
    """
    kalman_turn of N runs (:class:`~..estimation.turning_batch.BatchTurnKalman`).

    Its input: the commands; with exact odometry on an ideal plant
    (:func:`_exact_odometry`) the motion the odometry reported at the interval's start
    (the first sample's speed and no turn, then the applied speed and turn rate of the
    interval before; a refused reading would leave two input pieces to the next, so
    such a run leaves the path); with a turn lag told, the schedule of commands one lag
    ahead of each reading and of odometry samples, as the scalar filter keeps it (the
    law decides on the estimate predicted one lag ahead).
    """

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        """Make the filters the scenarios name, one a run."""
        self.kf = BatchTurnKalman(_filters(scenarios))
        self.off = self.kf.off
        self.t: float | None = None
        s0 = scenarios[0]
        self.lead = self.kf.lag                 # the controller's command_lead
        self.odometry_input = s0.odometry.enabled
        self.exact = self.odometry_input and self.lead == 0.0     # _exact_odometry
        self.skips = not self.exact             # a run refused a reading skips it
        self._turn_limit = s0.pursuer_limits.max_turn_rate
        self._applied = np.zeros(len(scenarios))    # the turn rate of the last interval

    @property
    def last(self) -> np.ndarray:
        """Return each run's last reading time [s]."""
        return self.kf.last

    def expected(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Return the reading each run expects at t [s] and the noise it uses [m]."""
        return self.kf.predict_reading(t), self.kf.noise_std()

    def update(self, t: float, z: np.ndarray,
               take: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Take the readings z [m] at t [s] (runs in ``take``); return d_hat and d'_hat."""
        self.kf.update(t, z, take)
        self.off, self.t = self.kf.off, t
        return self.kf.estimate()

    def decision(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Return d and d' each run decides on at t [s] (predicted one lag ahead), or None."""
        return self.kf.predict(t + self.lead) if self.lead > 0.0 else None

    def command(self, t: float, speed: float, u: np.ndarray, decided: np.ndarray,
                applied: np.ndarray | None = None) -> None:
        """
        Take the command of the runs that ``decided`` at t [s]: their input from then on.

        ``applied``: the speed [m/s] the pursuer moved at over the interval that ended
        (with exact odometry, the input is that speed and the interval's turn rate).
        """
        if self.lead > 0.0:
            self.kf.command_at(t + self.lead, speed, u, np.flatnonzero(decided),
                               self.odometry_input)
        elif not self.exact:
            self.kf.command(speed, u)
        else:
            assert applied is not None
            self.kf.command(applied, self._applied)
            self._applied = np.clip(u, -self._turn_limit, self._turn_limit)

    def odometry(self, sample: OdometryArrays) -> None:
        """Take every run's odometry sample (a turn lag told: the schedule's input)."""
        self.kf.odometry(sample.t, sample.v, sample.w)
        self.off = self.kf.off


class _Suspects:
    """
    The gate's suspects of every run (``GuidanceController._is_outlier``).

    Consecutive refused readings that agree with each other (each within the gate's
    width of the one before); the ``recover_after``-th is taken as real, the ones
    before it go to the filter first. The runs are sampled in lockstep: a run's
    suspects are its last refused readings, at times its peers share.
    """

    def __init__(self, n: int, recover_after: int) -> None:
        """Start with no suspect."""
        self.need = recover_after
        self.t = np.zeros((max(recover_after - 1, 1), n))
        self.z = np.zeros((max(recover_after - 1, 1), n))
        self.count = np.zeros(n, dtype=int)
        self.streak = np.zeros(n, dtype=int)     # refusals since the last accepted reading
        self._rows = np.arange(n)

    def judge(self, t: float, z: np.ndarray, refused: np.ndarray,
              width: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """Return the refused runs whose reading at t [s] is the jump taken as real."""
        last = np.maximum(self.count - 1, 0)
        prev_t, prev_z = self.t[last, self._rows], self.z[last, self._rows]
        apart = refused & (self.count > 0) & (np.abs(z - prev_z) > width(t - prev_t))
        self._new = np.where(apart, 0, self.count) + refused
        return refused & (self._new >= self.need)

    def shared(self, runs: np.ndarray) -> bool:
        """Tell whether the suspects of ``runs`` came at the same times."""
        return all(np.unique(self.t[j, runs]).size <= 1 for j in range(self.need - 1))

    def keep(self, t: float, z: np.ndarray, refused: np.ndarray) -> None:
        """Keep the refused readings at t [s] as suspects; forget them where accepted."""
        slot = np.flatnonzero(refused)
        self.t[self._new[slot] - 1, slot] = t
        self.z[self._new[slot] - 1, slot] = z[slot]
        self.count = np.where(refused, self._new, 0)
        self.streak = np.where(refused, self.streak + 1, 0)


class _Stream:
    """
    The stream rule of every run (``SafetyMonitor.verdict``): refusals in the last window.

    Every run on the path receives a reading at each of ``times``; the rule counts the
    suspect ones (the gate's refusals) among those at or after ``t - window`` and finds
    the stream inconsistent with one target at ``min_refusals`` of them and at least
    ``refuse_fraction`` of the readings: the machine then takes its safe behaviour, off
    the batch's path.
    """

    def __init__(self, n: int, times: Sequence[float], safety: SafetyConfig) -> None:
        """Count nothing yet."""
        self.times, self.safety = times, safety
        self.span = int(math.ceil(safety.window / (times[1] - times[0]))) + 3 \
            if len(times) > 1 else 2
        self.counts = np.zeros((self.span, n), dtype=int)   # refusals up to each step (ring)

    def untrusted(self, k: int, refused: np.ndarray) -> np.ndarray:
        """Count the refusals of step k; return the runs whose stream the rule distrusts."""
        total = (self.counts[(k - 1) % self.span] if k else 0) + refused
        self.counts[k % self.span] = total
        c = self.safety
        first = bisect.bisect_left(self.times, self.times[k] - c.window)   # _trim keeps it
        assert k - first + 2 <= self.span, 'the window outgrew its ring'
        bad = total - (self.counts[(first - 1) % self.span] if first else 0)
        return (bad >= c.min_refusals) & (bad >= c.refuse_fraction * (k - first + 1))


def _hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Return ``math.hypot`` of each pair (the scalar simulator's range, to the bit)."""
    return each(math.hypot, x, y)


def run_batch(scenarios: Sequence[Scenario], *, tolerance: float, hold: float, window: float,
              record: bool = False, band: float | None = None) -> BatchRuns:
    """
    Run the scenarios together; return what each kept (see :class:`BatchRuns`).

    :param tolerance: the band on |d - d0| [m] of ``within`` and the settling time.
    :param hold: how long [s] a run stays within it to have settled.
    :param window: the last window [s] of ``tail_error`` (at most a third of the run).
    :param band: given, the metrics' settling band [m]: :attr:`BatchRuns.steady` holds
        the figures of :class:`Steady`.
    :raises ValueError: for scenarios :func:`batch_problem` refuses or that differ in
        what the batch shares.
    """
    _same(scenarios)
    s0 = scenarios[0]
    n = len(scenarios)
    period = 1.0 / s0.sensor.rate_hz
    times = []
    k = 0
    while k * period <= s0.duration + _TIME_TOL:      # the scalar loop's event times
        times.append(k * period)
        k += 1
    t_end = times[-1]
    tail_from = t_end - min(window, (t_end - times[0]) / 3.0)
    steady_from = t_end - min(50.0, (t_end - times[0]) / 3.0)    # compute_metrics' window
    d0 = np.array([s.law.d0 for s in scenarios])
    gamma = np.array([s.law.gamma for s in scenarios])
    delta = np.array([s.law.delta for s in scenarios])
    umax, phi, speed = s0.law.max_turn_rate, s0.law.boundary_layer, s0.law.speed
    p_lim, t_lim, gate = s0.pursuer_limits, s0.target_limits, s0.gate
    min_separation = s0.rules.min_separation    # a reading below it is believed: off the path
    lo, hi = s0.sensor.min_range, s0.sensor.max_range
    px = np.array([s.pursuer_start.x for s in scenarios], dtype=float)
    py = np.array([s.pursuer_start.y for s in scenarios], dtype=float)
    pth = np.array([s.pursuer_start.theta for s in scenarios], dtype=float)
    pv = np.full(n, float(speed))
    estimator: _Turning | _Differences = (_Turning(scenarios) if s0.estimator == 'kalman_turn'
                                          else _Differences(n))
    # the odometry's samples go to the filter (a turn lag told), or it is exact (the
    # interval before's motion) or off
    odometry = s0.odometry.enabled and isinstance(estimator, _Turning) and not estimator.exact
    plant = None if s0.actuator.ideal and not odometry else BatchPlant(   # drives that lag
        [UnicycleState(x, y, th, v) for x, y, th, v in zip(px, py, pth, pv)], p_lim,
        s0.actuator, s0.odometry, [s.sensor_seed for s in scenarios])
    if odometry and plant is not None:
        estimator.odometry(cast(OdometryArrays, plant.first_odometry(0.0)))
    k_i = s0.law.layer_integral if phi > 0.0 else 0.0     # the layer's integrator
    integral, integral_t = np.zeros(n), np.full(n, math.nan)
    held = (np.zeros(n), np.zeros(n))         # what the last decision was on (d, d')
    tx, ty, tth, tv = (np.array([getattr(s.target_start, f) for s in scenarios], dtype=float)
                       for f in ('x', 'y', 'theta', 'v'))
    tg, others = _targets(scenarios)
    kinds = [(kind, tg['kind'] == kind) for kind in (1, 2, 3) if (tg['kind'] == kind).any()]
    sines = np.flatnonzero(tg['kind'] == _SINE)
    rows = np.arange(n)
    ideal = s0.sensor == _ideal(s0.sensor) and s0.faults.burst_probability == 0.0
    channel = None if ideal else BatchChannel(s0.sensor, s0.faults,
                                              [s.sensor_seed for s in scenarios])
    off = np.zeros(n, dtype=bool)
    refused = np.zeros(n, dtype=bool)                           # by the gate
    suspects = _Suspects(n, gate.recover_after if gate is not None else 1)
    safety, skew = s0.rules.safety, s0.rules.odometry_skew
    v_absurd, w_absurd = odometry_bounds(s0.law)     # PursuerStep.odometry's refusal
    stream = _Stream(n, times, safety)
    u = np.zeros(n)
    nearest, farthest = np.full(n, math.inf), np.full(n, -math.inf)
    within = np.zeros(n, dtype=bool)
    start = np.full(n, math.nan)              # the current stretch within the band began
    run_max = np.zeros(n)                     # largest |d - d0| since that start
    settle, after = np.full(n, math.inf), np.full(n, math.nan)
    tail = np.full(n, -math.inf)
    last_out = np.full(n, -1)                 # the last step outside ``band``
    steady_err: list[np.ndarray] = []
    series: dict[str, list[np.ndarray]] = {name: [] for name in (
        'd', 'z', 'd_hat', 'd_dot_hat', 'u', 'px', 'py', 'pth', 'tx', 'ty',
        'tth')} if record else {}
    first = np.zeros(n)
    ends = (px, py, tx, ty)                   # both robots at the last sample
    for k, t in enumerate(times):
        d = _hypot(px - tx, py - ty)
        if channel is None:
            z = d
            off |= (z < lo) | (z > hi)          # the sensor cannot report it
        else:                                   # both ends' travel since the last sample
            travel = _hypot(px - ends[0], py - ends[1]) + _hypot(tx - ends[2], ty - ends[3])
            z, delivered = channel.step(t, d, travel)
            off |= ~delivered
            ends = (px, py, tx, ty)
        if k == 0:
            first = d
        elif gate is not None:          # the gate's test of the reading
            expected, noise = estimator.expected(t)
            used = gate.noise_std if noise is None else np.maximum(noise, gate.noise_std)
            refused = ~(np.abs(z - expected) <= gate.spread(t - estimator.last, used)) & ~off
            if estimator.skips:         # the command held, the filter as it was
                real = suspects.judge(t, z, refused, lambda dt: gate.spread(dt, used))
                refused &= ~real
                # a silence the rules would see before the next reading: the machine's own
                off |= refused & ((suspects.streak + 2) * period >= safety.timeout - _TIME_TOL)
                real &= ~off
                if real.any() and not suspects.shared(real):
                    off |= real         # suspects at other times than their peers'
                    real = np.zeros_like(real)
                if real.any():          # the suspects first, then this reading
                    for j in range(suspects.need - 1):
                        estimator.update(float(suspects.t[j, real][0]), suspects.z[j], real)
                    off |= estimator.off
                suspects.keep(t, z, refused & ~off)
            else:
                off |= refused
            refused = refused & ~off
        off |= stream.untrusted(k, refused) & ~off     # the machine's safe behaviour
        off |= z < min_separation           # believed (the machine's rule)
        d_hat, rate = estimator.update(t, np.where(off, d, z), ~refused)
        ahead = estimator.decision(t)
        if ahead is not None:            # a refused reading: the last decision's, held
            d_hat = np.where(refused, held[0], ahead[0])
            rate = np.where(refused, held[1], ahead[1])
        held = (d_hat, rate)
        off |= estimator.off
        sigma = sliding_variable(d_hat, rate, d0, gamma, delta)
        if k_i > 0.0:                    # GuidanceController._integrated, run by run
            inside = (~refused & (t > integral_t) & np.isfinite(sigma)
                      & (np.abs(sigma + k_i * integral) < phi))
            integral = np.where(inside, integral + sigma * (t - integral_t), integral)
            integral_t = np.where(refused, integral_t, t)
            sigma = sigma + k_i * integral
        u = np.where(refused, u, turn_rate_command(sigma, umax, phi))
        off |= ~np.isfinite(u)           # the machine stops instead
        estimator.command(t, speed, u, ~refused, pv)
        # the judgement of the run so far
        err = np.abs(d - d0)
        inside = err <= tolerance
        nearest, farthest = np.minimum(nearest, d), np.maximum(farthest, d)
        within |= inside
        if t >= tail_from:
            tail = np.maximum(tail, err)
        if band is not None:
            last_out = np.where(~(err <= band), k, last_out)
            if t >= steady_from:
                steady_err.append(d - d0)
        open_ = np.isinf(settle)
        begun = open_ & inside & np.isnan(start)
        start = np.where(open_ & ~inside, math.nan, np.where(begun, t, start))
        run_max = np.where(begun, err, np.maximum(run_max, err))
        done = open_ & inside & (t - start >= hold)
        settle = np.where(done, start, settle)
        after = np.where(open_, np.where(done, run_max, after), np.fmax(after, err))
        # the target's command, from both poses at t
        index = np.maximum((tg['times'] <= t + Scripted.TOLERANCE).sum(axis=1) - 1, 0)
        v_cmd, w_cmd = tg['speeds'][rows, index], tg['turns'][rows, index]
        if kinds:
            for kind, mask in kinds:
                heading = (pth if kind == 1 else arctan2(ty - py, tx - px) if kind == 2
                           else arctan2(py - ty, px - tx))
                v_cmd = np.where(mask, tg['speed'], v_cmd)
                w_cmd = np.where(mask, tg['gain'] * wrap_angle(heading + tg['offset'] - tth),
                                 w_cmd)
        if sines.size:                  # amplitude sin(2 pi t / T + phase), math.sin's bits
            angle = 2.0 * math.pi * t / tg['period'][sines] + tg['offset'][sines]
            v_cmd[sines] = tg['speed'][sines]
            w_cmd[sines] = tg['gain'][sines] * each(math.sin, angle)
        for i, model in others:            # the other models, as the scalar loop asks them
            v_cmd[i], w_cmd[i] = model.command(
                t, UnicycleState(float(tx[i]), float(ty[i]), float(tth[i]), float(tv[i])),
                UnicycleState(float(px[i]), float(py[i]), float(pth[i]), float(pv[i])))
        if record:
            for name, value in (('d', d), ('z', np.where(refused, math.nan, z)),
                                ('d_hat', d_hat), ('d_dot_hat', rate),
                                ('u', u), ('px', px), ('py', py), ('pth', pth),
                                ('tx', tx), ('ty', ty), ('tth', tth)):
                series[name].append(value)
        if k + 1 == len(times):
            break
        dt = times[k + 1] - t
        if plant is None:
            px, py, pth, pv = step_arrays(px, py, pth, pv, np.full(n, speed), u, dt, p_lim)
        else:
            for sample in plant.advance(t, dt, np.full(n, speed), u):
                # PursuerStep.odometry's refusals leave the path; the rest feed the filter
                off |= ~(np.isfinite(sample.x) & np.isfinite(sample.y)
                         & np.isfinite(sample.theta) & np.isfinite(sample.v)
                         & np.isfinite(sample.w)) | (np.abs(sample.v) > v_absurd) \
                    | (np.abs(sample.w) > w_absurd) \
                    | (np.abs(sample.t - estimator.last) > skew)
                estimator.odometry(sample)
            px, py, pth, pv = plant.x, plant.y, plant.theta, plant.v
        tx, ty, tth, tv = step_arrays(tx, ty, tth, tv, v_cmd, w_cmd, dt, t_lim)
    out = BatchRuns(nearest, first, farthest - first, within, settle,
                    np.where(np.isinf(settle), math.nan, after), tail, off)
    if band is not None:
        # each run's errors contiguous, as compute_metrics reduces them (np.mean's
        # pairwise sums along a row: the same bits as over the run's own array)
        rows_err = np.ascontiguousarray(np.array(steady_err).T)
        at = np.array(times + [math.inf])
        out.steady = Steady(np.where(last_out < 0, times[0], at[last_out + 1]),
                            np.sqrt(np.mean(rows_err ** 2, axis=1)),
                            np.max(np.abs(rows_err), axis=1))
    if record:
        out.series = {name: np.array(v) for name, v in series.items()}
        out.series['t'] = np.array(times)
    return out
