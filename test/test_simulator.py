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

"""Closed-loop simulator: bounds over many seeds and models, determinism, control rate."""

import dataclasses
import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.estimation import make_estimator
from rangeguide_ros.core.guidance.law import GuidanceLaw
from rangeguide_ros.core.kinematics import UnicycleLimits, UnicycleState
from rangeguide_ros.core.metrics import compute_metrics, settle_time
from rangeguide_ros.core.world.batch import simulate_batch
from rangeguide_ros.core.world.sensor import RangeSensorConfig
from rangeguide_ros.core.world.simulator import Scenario, simulate
from rangeguide_ros.core.world.targets import TARGET_MODELS

LAW = GuidanceLaw(d0=2.0, speed=0.5, max_turn_rate=1.0, gamma=0.3, delta=0.83)
TARGET = UnicycleLimits(0.15, 0.5, 0.05)


def scenario(**kw):
    base = {'law': LAW, 'pursuer_start': UnicycleState(0, 0, 0),
            'target_start': UnicycleState(-6, 0, math.pi, 0.1), 'target_limits': TARGET,
            'target_model': 'random', 'duration': 30.0,
            'sensor': RangeSensorConfig(rate_hz=20.0, noise_std=0.05, dropout_probability=0.1,
                                        outlier_probability=0.02, outlier_size=3.0)}
    base.update(kw)
    return Scenario(**base)


def _check_bounds(xytv, dt, limits):
    step = np.hypot(np.diff(xytv[:, 0]), np.diff(xytv[:, 1]))
    turn = np.abs((np.diff(xytv[:, 2]) + math.pi) % (2 * math.pi) - math.pi)
    assert np.all(step <= limits.max_speed * dt + 1e-12)
    assert np.all(turn <= limits.max_turn_rate * dt + 1e-12)
    assert np.all((xytv[:, 3] >= 0) & (xytv[:, 3] <= limits.max_speed))
    assert np.all(np.abs(np.diff(xytv[:, 3])) <= limits.max_accel * dt + 1e-12)


@pytest.mark.parametrize('model', sorted(TARGET_MODELS))
@pytest.mark.parametrize('seed', range(4))
def test_neither_robot_exceeds_its_bounds(model, seed):
    r = simulate(scenario(target_model=model, sensor_seed=seed, target_seed=seed + 100,
                          estimator=['kalman_cv', 'levant', 'finite_difference'][seed % 3]))
    dt = np.diff(r.t)
    assert np.all(dt > 0)
    _check_bounds(r.target, dt, TARGET)
    _check_bounds(r.pursuer, dt, UnicycleLimits(0.5, 1.0, 0.0))
    assert np.all(np.abs(r.u) <= 1.0) and np.all(np.isfinite(r.u))


def test_same_seed_same_arrays_bit_for_bit():
    a, b = simulate(scenario(sensor_seed=9)), simulate(scenario(sensor_seed=9))
    for name, arr in a.arrays().items():
        assert np.array_equal(arr, b.arrays()[name], equal_nan=True), name
    c = simulate(scenario(sensor_seed=10))
    assert not np.array_equal(a.u, c.u)


def test_commands_are_a_function_of_the_readings_alone():
    # Feeding only the recorded readings through a fresh estimator and law gives back
    # every command: the controller used nothing else (no position, no truth).
    # (kalman_turn also takes the controller's own commands: its outputs, not information)
    r = simulate(scenario())
    est = make_estimator(r.scenario.estimator, **r.scenario.estimator_settings)
    u = 0.0
    replayed = []
    for t, z in zip(r.t, r.z):
        if np.isfinite(z):
            e = est.update(t, z)
            u = LAW.command(e.d, e.d_dot)[1]
            est.set_ego(t, LAW.speed, u)
        replayed.append(u)
    assert np.array_equal(np.array(replayed), r.u)
    assert np.isfinite(r.z).mean() > 0.8


def test_fixed_control_rate_above_sensor_rate():
    r = simulate(scenario(control_rate_hz=100.0, sensor=RangeSensorConfig(rate_hz=20.0)))
    assert np.allclose(np.diff(r.t), 0.01)
    samples = np.isfinite(r.z)
    assert samples.sum() == pytest.approx(r.t.size / 5, abs=2)
    # between samples the estimator predicts: d_hat moves although no reading arrived
    gaps = ~samples[1:]
    assert np.any(np.diff(r.d_hat)[gaps] != 0)


def test_rates_that_are_not_multiples_merge_cleanly():
    r = simulate(scenario(control_rate_hz=50.0, sensor=RangeSensorConfig(rate_hz=20.0),
                          duration=1.0))
    assert r.t.size == 51 + 21 - 11   # 0.1 s grid shared by both
    assert np.all(np.diff(r.t) > 1e-6)


def test_a_clock_jump_is_a_stall_the_robot_drives_through_a_silence_is_a_stop():
    # faults.clock_jump_*: the world runs 3 s with no /clock, reading or odometry (the
    # pursuer's watchdog runs on steady time, which does not see it pass): the robot
    # keeps its last command; silences of the same length stop it (the watchdog)
    from rangeguide_ros.core.world.sensor import FaultConfig
    sensor = RangeSensorConfig(rate_hz=20.0, noise_std=0.02)
    jump = simulate(scenario(sensor=sensor, duration=60.0,
                             faults=FaultConfig(clock_jump_at=30.0, clock_jump_by=3.0)))
    silent = simulate(scenario(sensor=sensor, duration=60.0,
                               faults=FaultConfig(burst_probability=0.02, burst_duration=3.0)))
    during = (jump.t >= 30.0 - 1e-9) & (jump.t < 33.0 - 1e-9)
    assert during.sum() == 60 and np.isnan(jump.z[during]).all()
    assert np.isfinite(jump.z[~during]).sum() == np.isfinite(jump.z).sum() > 1000
    assert (jump.pursuer[during, 3] > 0.4).all()            # driving on, at speed
    assert np.unique(jump.u[during]).size == 1               # on its last command
    after = jump.t >= 33.0 - 1e-9
    assert np.isfinite(jump.d_hat[after]).all()              # the estimator started afresh
    assert abs(jump.d[-1] - LAW.d0) < 0.2                    # and tracks on
    assert (silent.pursuer[:, 3] == 0.0).any()               # silences: stopped
    with pytest.raises(UserError, match='clock_jump_by'):
        FaultConfig(clock_jump_by=-1.0)


def test_metrics():
    t = np.linspace(0, 10, 101)
    err = np.where(t < 4.0, 1.0, 0.01)
    assert settle_time(t, err, 0.05) == pytest.approx(4.0)
    assert settle_time(t, err + 1, 0.05) == math.inf
    d = 2.0 + err
    xy = np.c_[2 * np.cos(0.25 * t), 2 * np.sin(0.25 * t)]
    u = np.array([1.0, -1.0] * 50 + [1.0])
    m = compute_metrics(t, d, 2.0, xy, np.zeros_like(xy), u, window=5.0)
    assert m.settle_time == pytest.approx(4.0)
    assert m.psi_dot_final == pytest.approx(0.25)
    assert m.switches == 100 and m.total_variation == pytest.approx(200.0)
    assert m.steady_rms == pytest.approx(0.01) and m.steady_max == pytest.approx(0.01)
    assert set(m.as_dict()) >= {'settle_time', 'steady_rms', 'switches'}


def test_scenario_refuses_bad_values():
    with pytest.raises(UserError):
        scenario(duration=0.0)
    with pytest.raises(UserError):
        scenario(control_rate_hz=-5.0)
    with pytest.raises(UserError, match='unknown estimator'):
        simulate(dataclasses.replace(scenario(), estimator='nope'))


@pytest.mark.parametrize('policy', ['random', 'mimic', 'evasive', 'cut_inside'])
def test_batch_simulator_runs_the_same_loop_as_the_scalar_one(policy):
    # an ideal 50 Hz sensor and the two-point difference: both simulators then integrate
    # the same law along the same arcs and must agree to rounding, against a steady target
    # ('random' at vmax_1 = 0) and against each closed-loop adversary, which reacts to
    # the pursuer
    from rangeguide_ros.core.world.batch import POLICIES
    steady = policy == 'random'
    limits = UnicycleLimits(0.0, 0.0, 0.0) if steady else UnicycleLimits(0.15, 0.5, 0.0)
    start = (-9.0, 3.0, 0.0, 0.0) if steady else (-9.0, 3.0, 1.0, 0.15)
    sc = scenario(target_model='stationary' if steady else policy, target_limits=limits,
                  target_start=UnicycleState(*start), estimator='finite_difference',
                  sensor=RangeSensorConfig(rate_hz=50.0), duration=60.0)
    r = simulate(sc)
    b = simulate_batch(gamma=0.3, delta=0.83, d0=2.0, vmax2=0.5, umax2=1.0,
                       vmax1=limits.max_speed, umax1=limits.max_turn_rate, amax1=0.0,
                       pursuer0=np.array([[0.0, 0.0, 0.0]]), target0=np.array([start]),
                       duration=60.0, rate=50.0, band=0.05, window=20.0,
                       policy=POLICIES.index(policy))
    late = r.t >= 40.0
    assert b.final_error[0] == pytest.approx(np.abs(r.d[late] - 2.0).max(), abs=1e-9)
    assert b.d_final[0] == pytest.approx(np.hypot(*(r.pursuer[-1, :2] - r.target[-1, :2])),
                                         abs=1e-9)


def test_the_exact_rate_floor_is_fed_the_true_range_rate_and_the_reading():
    import dataclasses
    from rangeguide_ros.tools.simulate import true_range_rate
    sc = dataclasses.replace(scenario(sensor=RangeSensorConfig(rate_hz=20.0, noise_std=0.05)),
                             exact_rate=True)
    r = simulate(sc)
    seen = np.isfinite(r.z)
    assert np.allclose(r.d_dot_hat[seen], true_range_rate(r)[seen])
    assert np.array_equal(r.d_hat[seen], r.z[seen])
