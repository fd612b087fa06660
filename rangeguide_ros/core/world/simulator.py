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
Closed-loop simulation of the range-only pursuer against a target model.

The loop runs on a merged timeline of sensor samples (``sensor.rate_hz``) and,
optionally, control ticks (``control_rate_hz``; ``None`` issues one command per
accepted sample, like the pursuer node). Between events both robots move
exactly along their arcs with held commands. The pursuer is the node's own
machine (:class:`~rangeguide_ros.core.guidance.machine.PursuerMachine`: stamps,
gate, estimator, law, safety rules), fed the node's events: each reading as
one callback, the odometry, the control ticks, the clock jump of a stalled
simulation, and a watchdog check at every sensor sample time when no reading
arrives. Its ROS and steady clocks are the simulated time (less what a stall
hid from the steady one), as a real-time node whose clocks run with the world
(``sim_time`` false). It sees only the range readings: never a
position. Everything random is seeded from the scenario's seeds, so a
scenario gives the same arrays bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .robot import ActuatorConfig, OdometryConfig, OdometrySample, PursuerPlant
from .sensor import FaultConfig, RangeChannel, RangeSensorConfig
from .targets import make_target_model
from ..errors import ConfigError
from ..estimation import make_estimator, RangeEstimate, RangeRateEstimator
from ..guidance.controller import ControlOutput, OutlierGate
from ..guidance.events import (Action, ClockJump, Command, ControlTick, Odometry, Reading,
                               Readings, Start, WatchdogTick)
from ..guidance.law import GuidanceLaw
from ..guidance.machine import PursuerMachine
from ..guidance.safety import SafetyConfig
from ..guidance.step import StepRules
from ..kinematics import range_and_rate, step, UnicycleLimits, UnicycleState
from ..metrics import compute_metrics, Metrics

__all__ = ['DEFAULT_DURATION', 'Scenario', 'SimResult', 'simulate']

_TIME_TOL = 1e-9  # events closer than this [s] are simultaneous
DEFAULT_DURATION = 150.0   # [s] of a run (the paper's figures; every tool's default)


@dataclass(frozen=True)
class Scenario:
    """
    Everything one closed-loop run needs.

    :param law: the guidance law (d0, speed, umax_2, gamma, delta, boundary layer).
    :param pursuer_start: pursuer's initial pose; its speed is set to ``law.speed``.
    :param target_start: target's initial pose and speed.
    :param target_limits: target's bounds vmax_1, umax_1, amax_1.
    :param target_model: name of a model in
        :data:`~rangeguide_ros.core.world.targets.TARGET_MODELS`.
    :param target_settings: keyword settings of that model.
    :param estimator: name of an estimator in
        :data:`~rangeguide_ros.core.estimation.ESTIMATORS`.
    :param estimator_settings: keyword settings of that estimator.
    :param sensor: range sensor settings.
    :param control_rate_hz: fixed control rate [Hz], or None for one command per sample.
    :param duration: simulated time [s].
    :param pursuer_bounds: the pursuer's own bounds (the plant's); default: those of the law.
    :param faults: transport faults (latency, silence bursts, duplicates, reordering).
    :param gate: the controller's outlier gate, or None.
    :param sensor_seed: seed of the sensor's noise, dropouts and outliers.
    :param target_seed: seed of random target models.
    :param actuator: how the pursuer's drives follow commands (default: ideal).
    :param odometry: the pursuer's odometry; when enabled its samples go to the estimator.
    :param exact_rate: feed the controller the true d' (and the reading as d) at each
        accepted reading instead of an estimate: the exact-d' floor of a sensor
        (``estimator`` unused).
    :param rules: the pursuer's rules around estimator and law (its ``range_timeout``,
        ``timeout_action``, ...), as the node applies them.
    """

    law: GuidanceLaw
    pursuer_start: UnicycleState
    target_start: UnicycleState
    target_limits: UnicycleLimits
    target_model: str = 'stationary'
    target_settings: Mapping[str, Any] = field(default_factory=dict)
    estimator: str = 'kalman_turn'
    estimator_settings: Mapping[str, Any] = field(default_factory=dict)
    sensor: RangeSensorConfig = field(default_factory=RangeSensorConfig)
    control_rate_hz: float | None = None
    duration: float = DEFAULT_DURATION
    sensor_seed: int = 0
    target_seed: int = 0
    pursuer_bounds: UnicycleLimits | None = None
    faults: FaultConfig = field(default_factory=FaultConfig)
    gate: OutlierGate | None = None
    exact_rate: bool = False
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    rules: StepRules = field(default_factory=lambda: StepRules(SafetyConfig()))

    def __post_init__(self) -> None:
        """Refuse a duration or control rate without meaning."""
        if not (math.isfinite(self.duration) and self.duration > 0.0):
            raise ConfigError(f'duration must be > 0, got {self.duration!r}')
        rate = self.control_rate_hz
        if rate is not None and not (math.isfinite(rate) and rate > 0.0):
            raise ConfigError(f'control_rate_hz must be > 0 or None, got {rate!r}')

    @property
    def pursuer_limits(self) -> UnicycleLimits:
        """Pursuer bounds: ``pursuer_bounds`` if set, else vmax_2 and umax_2 of the law."""
        if self.pursuer_bounds is not None:
            return self.pursuer_bounds
        return UnicycleLimits(self.law.speed, self.law.max_turn_rate)

    @property
    def told_noise_std(self) -> float:
        """Return the range noise the estimator is told [m] (the gate's, else 0.05)."""
        return float(self.estimator_settings.get(
            'measurement_std', self.gate.noise_std if self.gate is not None else 0.05))


@dataclass(frozen=True)
class SimResult:
    """
    Time series of one run, one row per event (sample or control tick).

    Arrays: ``t`` [s]; ``pursuer`` and ``target`` as (N, 4) of x, y, theta, v;
    ``d`` true range [m]; ``z`` the reading [m] (NaN when none or invalid);
    ``d_hat`` [m], ``d_dot_hat`` [m/s] the estimate used (NaN before the first);
    ``sigma`` [m/s]; ``u`` the turn-rate command held from t [rad/s];
    ``target_command`` (N, 2) the target model's speed and turn-rate commands held
    from t (before the bounds saturate them): a ``scripted`` target given them
    repeats the run exactly.
    """

    scenario: Scenario
    t: np.ndarray
    pursuer: np.ndarray
    target: np.ndarray
    d: np.ndarray
    z: np.ndarray
    d_hat: np.ndarray
    d_dot_hat: np.ndarray
    sigma: np.ndarray
    u: np.ndarray
    target_command: np.ndarray

    def metrics(self, band: float) -> Metrics:
        """Return the run's metrics: steady state over the last 50 s (or last third)."""
        return compute_metrics(self.t, self.d, self.scenario.law.d0, self.pursuer[:, :2],
                               self.target[:, :2], self.u, band=band)

    def true_rate(self) -> np.ndarray:
        """Return the true d' [m/s] of the run, from both robots' states."""
        return range_and_rate(UnicycleState(*self.pursuer.T), UnicycleState(*self.target.T))[1]

    def arrays(self) -> dict[str, np.ndarray]:
        """Return the series by name."""
        return {name: getattr(self, name) for name in
                ('t', 'pursuer', 'target', 'd', 'z', 'd_hat', 'd_dot_hat', 'sigma', 'u')}


def _range(a: UnicycleState, b: UnicycleState) -> float:
    return math.hypot(a.x - b.x, a.y - b.y)


class _ExactRate(RangeRateEstimator):
    """Not an estimator: the last reading as d and the true d' it is given (the floor)."""

    name = 'exact'

    def __init__(self) -> None:
        super().__init__()
        self.true_rate = math.nan
        self._d = math.nan

    def estimate(self) -> RangeEstimate:
        return RangeEstimate(self._d, self.true_rate)

    def predict(self, t: float) -> RangeEstimate:
        return self.estimate()

    def _initialise(self, d: float) -> None:
        self._d = d

    def _correct(self, dt: float, d: float) -> None:
        self._d = d


@dataclass(frozen=True)
class _Decisions:
    """A scenario's law, estimator, gate and noise: what the machine's step takes."""

    law: GuidanceLaw
    estimator: str
    estimator_settings: Mapping[str, Any]
    gate: OutlierGate | None
    noise_std: float
    factory: Callable[[], RangeRateEstimator]

    def make_estimator(self) -> RangeRateEstimator:
        return self.factory()


@dataclass(frozen=True)
class _Settings:
    """A scenario's settings tree (no run-time change: the noise stays)."""

    decisions: _Decisions
    rules: StepRules

    def with_noise_std(self, std: float) -> _Settings:
        return self


def _command(actions: Sequence[Action]) -> ControlOutput | None:
    """Return the last command among ``actions`` (None if there is none)."""
    for action in reversed(actions):
        if isinstance(action, Command):
            return action.output
    return None


def _reading(stamp: float, value: float, t: float, steady: float) -> Readings:
    """Return one reading as one callback of the node (no REP 117 limits, no variance)."""
    return Readings((Reading(stamp, value, None, None, 0.0, '', t, steady),), False)


def simulate(scenario: Scenario) -> SimResult:
    """Run the closed loop for ``scenario.duration`` seconds and return its series."""
    law = scenario.law
    p_limits = scenario.pursuer_limits
    t_limits = scenario.target_limits
    exact = _ExactRate() if scenario.exact_rate else None
    estimator = (exact if exact is not None
                 else make_estimator(scenario.estimator, **dict(scenario.estimator_settings)))
    model = make_target_model(scenario.target_model, t_limits, seed=scenario.target_seed,
                              **dict(scenario.target_settings))
    channel = RangeChannel(scenario.sensor, scenario.faults, seed=scenario.sensor_seed)
    s = scenario.pursuer_start
    plant = PursuerPlant(UnicycleState(s.x, s.y, s.theta, law.speed), p_limits,
                         scenario.actuator, scenario.odometry, seed=scenario.sensor_seed)
    pursuer = plant.state
    target = scenario.target_start

    rate = scenario.control_rate_hz
    settings = _Settings(
        _Decisions(law, scenario.estimator, scenario.estimator_settings, scenario.gate,
                   scenario.told_noise_std, lambda: estimator),
        replace(scenario.rules, control_rate=0.0 if rate is None else rate))
    machine = PursuerMachine(settings, Start(0.0, 0.0))
    pursuer_step = machine.step
    controller = pursuer_step.controller
    first = plant.first_odometry(0.0)
    if first is not None:
        machine.handle(Odometry(*first, 0.0, 0.0))
    out = controller.last
    sensor_period = 1.0 / scenario.sensor.rate_hz
    control_period = None if scenario.control_rate_hz is None else 1.0 / scenario.control_rate_hz
    k_sensor = k_control = 0
    last_ends = (pursuer.x, pursuer.y, target.x, target.y)   # at the last sample
    rows: list[tuple] = []
    faults = scenario.faults
    stall = faults.clock_stall
    held_odometry: list[OdometrySample] = []       # the robot's odometry while the clock stalls
    lost = 0.0                            # steady time the pursuer did not see pass [s]
    t = 0.0
    while t <= scenario.duration + _TIME_TOL:
        t_control = math.inf if control_period is None else k_control * control_period
        d = _range(pursuer, target)
        if exact is not None:
            exact.true_rate = range_and_rate(pursuer, target)[1]
        z = math.nan
        stalled = stall is not None and stall[0] - _TIME_TOL <= t < stall[1] - _TIME_TOL
        if stall is not None and not stalled and t >= stall[1] - _TIME_TOL:
            # the first step after the stall: the pursuer's clock jumps, then its odometry
            lost, stall = faults.clock_jump_by, None
            machine.handle(ClockJump(t, t - lost, lost))
            for sample in held_odometry:
                machine.handle(Odometry(*sample, t, t - lost))
            held_odometry = []
        if stalled:                       # nothing goes out: no reading, tick or watchdog
            while k_sensor * sensor_period <= t + _TIME_TOL:
                k_sensor += 1
            while control_period is not None and k_control * control_period <= t + _TIME_TOL:
                k_control += 1
        elif k_sensor * sensor_period <= t + _TIME_TOL:
            k_sensor += 1
            ends = (pursuer.x, pursuer.y, target.x, target.y)
            travel = math.hypot(ends[0] - last_ends[0], ends[1] - last_ends[1]) \
                + math.hypot(ends[2] - last_ends[2], ends[3] - last_ends[3])
            last_ends = ends
            readings = channel.step(t, d, travel)
            for stamp, reading in readings:
                before = controller.accepted
                out = _command(machine.handle(_reading(stamp, reading, t, t - lost))) or out
                if controller.accepted > before:
                    z = reading
            if not readings:
                out = _command(machine.handle(WatchdogTick(t, t - lost, False, None))) or out
        if not stalled and control_period is not None and t_control <= t + _TIME_TOL:
            k_control += 1
            tick = _command(machine.handle(ControlTick(t, t - lost)))
            out = tick if tick is not None else pursuer_step.safe_output()
        if pursuer_step.timed_out:
            out = pursuer_step.safe_output()
        u = out.turn_rate
        d_hat, d_dot_hat, sigma = out.d_hat, out.d_dot_hat, out.sigma
        speed_cmd, turn_cmd = model.command(t, target, pursuer)
        rows.append((t, pursuer.x, pursuer.y, pursuer.theta, pursuer.v,
                     target.x, target.y, target.theta, target.v,
                     d, z, d_hat, d_dot_hat, sigma, u, speed_cmd, turn_cmd))
        t_next = min(k_sensor * sensor_period,
                     math.inf if control_period is None else k_control * control_period)
        dt = t_next - t
        for sample in plant.advance(t, dt, out.speed, u):
            if stalled:
                held_odometry.append(sample)
            else:     # it arrives when it was taken (a faulty stamp is no arrival time)
                at = min(sample[0], t + dt)
                machine.handle(Odometry(*sample, at, at - lost))
        pursuer = plant.state
        target = step(target, speed_cmd, turn_cmd, dt, t_limits)
        t = t_next

    data = np.array(rows, dtype=float)
    return SimResult(scenario=scenario, t=data[:, 0], pursuer=data[:, 1:5],
                     target=data[:, 5:9], d=data[:, 9], z=data[:, 10], d_hat=data[:, 11],
                     d_dot_hat=data[:, 12], sigma=data[:, 13], u=data[:, 14],
                     target_command=data[:, 15:17])
