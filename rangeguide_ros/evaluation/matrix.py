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
The scenario matrix: the cases a user meets, each run three ways, and the bars they must clear.

A case is a table row (:class:`Case`): the Table I law and target bounds with a
sensor (ideal or UWB-like: sigma 0.02 / 0.05 / 0.1 m at 10 / 20 / 50 Hz,
non-line-of-sight bias bursts, heavy-tailed errors), a target model (steady,
straight, constant turn, sinusoidal, random, evasive, all at their declared
bounds), d0 (2, 3, 5 m), a start (Table I, target behind, to the side, inside
d0, 30 m away, pursuer heading away) and a plant (ideal, or lagged actuators
with drifting odometry). :data:`CASES` lists them; :func:`run_case` runs one
case with

- ``floor``: the closed loop fed the true d' (and the measured d) at the sensor's
  rate, the exact-d' floor of that sensor;
- ``kalman_cv``: the range-only Kalman filter;
- ``default``: the package's default estimator (``kalman_turn``; on a lagged
  plant with ``ego_motion: odometry`` and told the base's turn lag).

Every run is built from node parameters (:func:`params_of`), the same way the
node trio builds it, and measured in simulated time. With a noisy sensor the d'
error of each estimating run is set beside the posterior Cramer-Rao bound of
its path (:mod:`~rangeguide_ros.core.analysis.pcrb`). :func:`verdicts` applies
the bars of the default estimator (:func:`margins`: each figure over its
limit). ``make bench`` runs the whole table on every seed set of
:data:`SEED_SETS` (:func:`seeded`: other sensor, fault and target draws) and
writes it, a bar holding only where it holds on the worst set; the tests run a
subset.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Any, Mapping

from ..core.analysis.pcrb import rate_bound_of, RateBound
from ..core.metrics import compute_metrics, Metrics
from ..core.world.simulator import DEFAULT_DURATION, simulate
from ..params.param_spec import PLANT_PARAMS, PURSUER_PARAMS, resolve, TARGET_SIM_PARAMS
from ..params.scenario import scenario_from_params

__all__ = ['CASES', 'Case', 'CaseResult', 'NEAR_THE_BOUND', 'SEED_SETS', 'SENSORS', 'margins',
           'params_of', 'run_case', 'seeded', 'verdicts']

# sensor name -> plant parameters (sensor.*)
SENSORS: dict[str, dict[str, Any]] = {
    'ideal50': {'sensor.rate': 50.0, 'sensor.noise_std': 0.0},
    'ideal20': {'sensor.rate': 20.0, 'sensor.noise_std': 0.0},
    'ideal10': {'sensor.rate': 10.0, 'sensor.noise_std': 0.0},
    **{f's{sigma:g}@{rate:g}': {'sensor.rate': float(rate), 'sensor.noise_std': sigma}
       for sigma in (0.02, 0.05, 0.1) for rate in (10, 20, 50)},
    'nlos': {'sensor.rate': 20.0, 'sensor.noise_std': 0.05, 'sensor.nlos_rate': 0.05,
             'sensor.nlos_bias': 0.3, 'sensor.nlos_duration': 1.0},
    'heavy': {'sensor.rate': 20.0, 'sensor.noise_std': 0.05, 'sensor.noise_dof': 3.0},
}

# start name -> (pursuer x, y, theta; target x, y, theta): pursuer at the origin unless said
STARTS: dict[str, tuple[float, ...]] = {
    'table1': (0.0, 0.0, 0.0, -12.0, 0.0, math.pi),   # behind, both heading apart
    'behind': (0.0, 0.0, 0.0, -6.0, 0.0, 0.0),        # target behind, following
    'side': (0.0, 0.0, 0.0, 0.0, 8.0, 0.0),           # target 8 m to the left
    'inside': (0.0, 0.0, 0.0, 1.0, 0.0, math.pi / 2),  # 1 m ahead: inside every d0
    'far': (0.0, 0.0, 0.0, 30.0, 0.0, 0.0),           # 30 m ahead, moving away
    'away': (0.0, 0.0, math.pi, 8.0, 0.0, math.pi / 2),  # pursuer heading away
}

# target model -> target_sim parameters beyond the Table I bounds
TARGETS: dict[str, dict[str, Any]] = {
    'steady': {'model': 'stationary', 'max_speed': 0.0, 'max_turn_rate': 0.0,
               'initial_speed': 0.0},
    'straight': {'model': 'straight'},
    'turn': {'model': 'constant_turn', 'constant_turn.turn_fraction': 1.0},
    'sinusoidal': {'model': 'sinusoidal', 'sinusoidal.period': 30.0},
    'random': {'model': 'random', 'max_accel': 0.05, 'random.min_speed_fraction': 0.3},
    'evasive': {'model': 'evasive'},
}

# plant name -> plant parameters (actuator.*, odometry.*); lagged plants use odometry
PLANTS: dict[str, dict[str, Any]] = {
    'ideal': {},
    'lag0.1': {'actuator.speed_lag': 0.1, 'actuator.turn_lag': 0.1,
               'actuator.max_turn_accel': 10.0, 'actuator.max_accel': 1.0,
               'odometry.rate': 50.0, 'odometry.scale_error': 0.03,
               'odometry.gyro_bias': 0.01, 'odometry.speed_noise': 0.005,
               'odometry.turn_noise': 0.01},
    'lag0.2': {'actuator.speed_lag': 0.2, 'actuator.turn_lag': 0.2,
               'actuator.max_turn_accel': 5.0, 'actuator.max_accel': 0.5,
               'odometry.rate': 50.0, 'odometry.scale_error': -0.05,
               'odometry.gyro_bias': -0.02, 'odometry.speed_noise': 0.01,
               'odometry.turn_noise': 0.02},
}


@dataclass(frozen=True)
class Case:
    """One row of the matrix: sensor, target, d0 [m], start, plant, duration [s], seed."""

    sensor: str
    target: str = 'sinusoidal'
    d0: float = 2.0
    start: str = 'table1'
    plant: str = 'ideal'
    duration: float = DEFAULT_DURATION
    seed: int = 0

    @property
    def name(self) -> str:
        """Return a short unique name."""
        return f'{self.sensor}/{self.target}/d0={self.d0:g}/{self.start}/{self.plant}'

    @property
    def noisy(self) -> bool:
        """Tell whether the sensor has noise."""
        return SENSORS[self.sensor]['sensor.noise_std'] > 0.0

    @property
    def sigma(self) -> float:
        """Return the sensor's noise standard deviation [m]."""
        return SENSORS[self.sensor]['sensor.noise_std']


def _cases() -> list[Case]:
    cases: list[Case] = []
    # A: every sensor on the Table I manoeuvring case
    cases += [Case(sensor) for sensor in SENSORS]
    # B: every other target model, ideal and UWB-like
    cases += [Case(s, target) for target in TARGETS if target != 'sinusoidal'
              for s in ('ideal50', 's0.05@20')]
    # C: larger d0 with the hardest targets
    cases += [Case(s, target, d0) for d0 in (3.0, 5.0)
              for target in ('sinusoidal', 'evasive', 'random')
              for s in ('ideal50', 's0.05@20')]
    # D: other starts
    cases += [Case(s, 'sinusoidal', 2.0, start,
                   duration=250.0 if start == 'far' else DEFAULT_DURATION)
              for start in ('behind', 'side', 'inside', 'far', 'away')
              for s in ('ideal50', 's0.05@20')]
    cases += [Case(s, 'evasive', 3.0, start) for start in ('inside', 'away')
              for s in ('ideal50', 's0.05@20')]
    # E: lagged actuators, drifting odometry
    cases += [Case(s, target, plant='lag0.1') for target in ('sinusoidal', 'steady', 'random')
              for s in ('ideal50', 's0.05@20', 's0.1@10', 'nlos')]
    cases += [Case(s, target, plant='lag0.2') for target in ('sinusoidal', 'evasive')
              for s in ('ideal50', 's0.05@20')]
    return [replace(c, seed=i) for i, c in enumerate(cases)]


CASES: tuple[Case, ...] = tuple(_cases())

ESTIMATES = ('floor', 'kalman_cv', 'default')

# the Table I target on the ideal plant with noise, where the tests hold the default's d'
# error within 2x the PCRB (Singer prior) and kalman_cv's at 3x or more. Over 10 seeds per
# case (bench/seed_spread.py) the default's means are 1.34-1.46x, the worst 1.79x (heavy
# tails); the widest case's mean + 3 sd is 1.95x. kalman_cv is at least 4.98x.
NEAR_THE_BOUND = ('s0.05@20/sinusoidal/d0=2/table1/ideal', 's0.02@50/sinusoidal/d0=2/table1/ideal',
                  's0.1@50/sinusoidal/d0=2/table1/ideal', 'heavy/sinusoidal/d0=2/table1/ideal')


def params_of(case: Case, estimate: str,
              pursuer: Mapping[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """
    Return the resolved node parameters of one run of a case (pursuer, target_sim, plant).

    :param pursuer: pursuer parameters to set beyond the case's (a boundary layer, say).
    """
    px, py, pth, tx, ty, tth = STARTS[case.start]
    target = {'initial_x': tx, 'initial_y': ty, 'initial_theta': tth, 'initial_speed': 0.15,
              'max_speed': 0.15, 'max_turn_rate': 0.5, 'max_accel': 0.0, 'seed': case.seed + 1,
              **TARGETS[case.target]}
    plant = {'initial_x': px, 'initial_y': py, 'initial_theta': pth, 'duration': case.duration,
             'seed': case.seed, **SENSORS[case.sensor], **PLANTS[case.plant]}
    own: dict[str, Any] = {
        'd0': case.d0, 'range_noise_std': max(case.sigma, 0.01),
        'target.max_speed': target['max_speed'], 'target.max_turn_rate': target['max_turn_rate'],
        'target.max_accel': target['max_accel'],
        'estimator': 'kalman_cv' if estimate == 'kalman_cv' else 'kalman_turn',
        'ego_motion': 'odometry' if case.plant != 'ideal' and estimate == 'default'
        else 'commands',
        'turn.actuator_lag': plant.get('actuator.turn_lag', 0.0) if estimate == 'default'
        else 0.0, **(pursuer or {})}
    return {'pursuer': resolve(PURSUER_PARAMS, own),
            'target_sim': resolve(TARGET_SIM_PARAMS, target),
            'plant': resolve(PLANT_PARAMS, plant)}


@dataclass(frozen=True)
class CaseResult:
    """
    The metrics of one case's three runs (steady state over the last 50 s).

    ``rates``: with a noisy sensor, each estimating run's d' error and its bound under
    Singer's prior; ``turn_rates`` the same under the turn-rate prior.
    """

    case: Case
    metrics: Mapping[str, Metrics] = field(default_factory=dict)
    rates: Mapping[str, RateBound] = field(default_factory=dict)
    turn_rates: Mapping[str, RateBound] = field(default_factory=dict)

    def rms(self, estimate: str) -> float:
        """Return the steady RMS of |d - d0| [m] of one run."""
        return self.metrics[estimate].steady_rms

    def worst(self, estimate: str) -> float:
        """Return the largest |d - d0| over the last 50 s [m] of one run."""
        return self.metrics[estimate].steady_max


def run_case(case: Case, estimates: tuple[str, ...] = ESTIMATES,
             pursuer: Mapping[str, Any] | None = None) -> CaseResult:
    """Run a case (each of ``estimates``, ``pursuer`` parameters set); return its metrics."""
    out, rates, turn_rates = {}, {}, {}
    for estimate in estimates:
        scenario = scenario_from_params(params_of(case, estimate, pursuer))
        if estimate == 'floor':
            scenario = replace(scenario, exact_rate=True)
        r = simulate(scenario)
        out[estimate] = compute_metrics(r.t, r.d, case.d0, r.pursuer[:, :2], r.target[:, :2],
                                        r.u, band=0.05, window=50.0)
        if case.noisy and estimate != 'floor':
            rates[estimate] = rate_bound_of(r, window=50.0)
            turn_rates[estimate] = rate_bound_of(r, window=50.0, prior='turn')
    return CaseResult(case, out, rates, turn_rates)


def margins(result: CaseResult) -> dict[str, tuple[float, str]]:
    """
    Apply the default estimator's bars to one case; return {bar: (margin, figures)}.

    The margin is the figure over its bar's limit: a bar holds while it is at most 1.

    - ideal sensor: steady RMS within 10 % (or 5 mm) of kalman_cv's, settle time within 10 %;
    - noisy sensor: steady RMS at least 3x below kalman_cv's, and for sigma <= 0.05 m
      within 2.5x of the exact-d' floor;
    - never diverging: where the floor holds max |d - d0| <= 0.05 m over the last 50 s,
      the default holds 0.15 m.
    """
    c, m = result.case, result.metrics
    if 'default' not in m:
        return {}
    d, out = m['default'], {}
    if 'kalman_cv' in m:
        k = m['kalman_cv']
        if c.noisy:
            out['3x kalman_cv'] = (_ratio(3.0 * d.steady_rms, k.steady_rms),
                                   f'{d.steady_rms:.4f} vs {k.steady_rms:.4f}')
        else:
            out['rms vs kalman_cv'] = (_ratio(d.steady_rms, max(1.1 * k.steady_rms,
                                                                k.steady_rms + 0.005)),
                                       f'{d.steady_rms:.4f} vs {k.steady_rms:.4f}')
            out['settle vs kalman_cv'] = (_ratio(d.settle_time, 1.1 * k.settle_time),
                                          f'{d.settle_time:.2f} vs {k.settle_time:.2f} s')
    if 'floor' in m:
        f = m['floor']
        if c.noisy and c.sigma <= 0.05:
            out['2.5x floor'] = (_ratio(d.steady_rms, 2.5 * f.steady_rms),
                                 f'{d.steady_rms:.4f} vs {f.steady_rms:.4f}')
        if f.steady_max <= 0.05:
            out['no divergence'] = (_ratio(d.steady_max, 0.15),
                                    f'max {d.steady_max:.4f} (floor {f.steady_max:.4f})')
    return out


def _ratio(value: float, limit: float) -> float:
    """Return value / limit, 1 where both are infinite (never settled, as allowed), 0 / 0 = 0."""
    if math.isinf(limit):
        return 1.0 if math.isinf(value) else 0.0
    if limit <= 0.0:
        return 0.0 if value <= 0.0 else math.inf
    return value / limit


def verdicts(result: CaseResult) -> dict[str, tuple[bool, str]]:
    """Apply the bars of :func:`margins`; return {bar: (passed, figures)}."""
    return {bar: (margin <= 1.0, figures) for bar, (margin, figures) in margins(result).items()}


SEED_SETS: tuple[int, ...] = (0, 100, 200, 300, 400)
"""Seed offsets of the matrix's seed sets: a bar holds only if it holds on every set."""


def seeded(case: Case, offset: int) -> Case:
    """Return the case on the seed set ``offset`` (its sensor, faults and target draws)."""
    return replace(case, seed=case.seed + offset)
