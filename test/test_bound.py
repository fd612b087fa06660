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

"""The posterior Cramer-Rao bound on d': exact where it must be, never beaten by an estimator."""

import dataclasses
import math

import numpy as np
import pytest
from rangeguide_ros.core.analysis.pcrb import (matched_turn_densities, rate_bound, rate_bound_of,
                                               reading_information, turn_rate_bound)
from rangeguide_ros.core.errors import ConfigError
from rangeguide_ros.core.estimation import ESTIMATORS
from rangeguide_ros.core.kinematics import range_and_rate, UnicycleState
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file
from rangeguide_ros.tools.simulate import main as simulate_main


def _expm(a: np.ndarray, terms: int = 40) -> np.ndarray:
    """Matrix exponential by its Taylor series (the step is short: it converges fast)."""
    out, term = np.eye(len(a)), np.eye(len(a))
    for k in range(1, terms):
        term = term @ a / k
        out = out + term
    return out


def _singer_by_van_loan(dt, tau, accel_std):
    """One axis's (F, Q) from the continuous model, by Van Loan's block exponential."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0 / tau]])
    g = np.array([[0.0], [0.0], [1.0]]) * math.sqrt(2.0 * accel_std ** 2 / tau)
    block = np.zeros((6, 6))
    block[:3, :3], block[:3, 3:], block[3:, 3:] = -a, g @ g.T, a.T
    e = _expm(block * dt)
    f = e[3:, 3:].T
    return f, f @ e[:3, 3:]


def _radial_path(n=600, rate=20.0, speed=0.1):
    """Return a still pursuer at the origin and a target going straight away along +x."""
    t = np.arange(n) / rate
    pursuer = np.zeros((n, 4))
    target = np.c_[5.0 + speed * t, np.zeros(n), np.zeros(n), np.full(n, speed)]
    return t, pursuer, target


def test_on_a_radial_path_the_bound_is_the_kalman_covariance_of_d_dot():
    # the range then measures the target's x alone, d' = its x speed: a linear problem
    # whose best estimate is the Kalman filter, so the bound must equal its covariance
    t, pursuer, target = _radial_path()
    sigma, accel, tau = 0.05, 0.03, 4.0
    bound = rate_bound(t, pursuer, target, information=1.0 / sigma ** 2, accel_std=accel,
                       accel_time=tau, prior_position_std=5.0, prior_speed_std=0.5)
    f, q = _singer_by_van_loan(t[1] - t[0], tau, accel)
    p = np.diag([25.0, 0.25, accel ** 2])
    h = np.array([1.0, 0.0, 0.0])
    for k in range(len(t)):
        if k:
            p = f @ p @ f.T + q
        gain = p @ h / (h @ p @ h + sigma ** 2)
        p = p - np.outer(gain, h @ p)
        assert bound[k] == pytest.approx(math.sqrt(p[1, 1]), rel=1e-6)
    assert bound[-1] < 0.5 * bound[10]          # and the readings do teach something


def _rate(pursuer_row, x, y, vx, vy):
    target = UnicycleState(x, y, math.atan2(vy, vx), math.hypot(vx, vy))
    return range_and_rate(UnicycleState(*pursuer_row), target)


def test_on_a_circling_path_the_bound_is_the_linearised_covariance():
    # covariance form with every gradient by finite differences of range_and_rate: the
    # information form must agree (the two are the same recursion, written apart)
    n, rate, tau, accel, sigma = 300, 20.0, 5.0, 0.04, 0.05
    t = np.arange(n) / rate
    pursuer = np.c_[2.0 * np.sin(0.25 * t), 2.0 - 2.0 * np.cos(0.25 * t), 0.25 * t,
                    np.full(n, 0.5)]
    target = np.c_[0.1 * t, 0.3 + 0.02 * t, np.full(n, math.atan2(0.02, 0.1)),
                   np.full(n, math.hypot(0.1, 0.02))]
    bound = rate_bound(t, pursuer, target, information=1.0 / sigma ** 2, accel_std=accel,
                       accel_time=tau, prior_position_std=3.0, prior_speed_std=0.3)
    f1, q1 = _singer_by_van_loan(1.0 / rate, tau, accel)
    f, q = np.zeros((6, 6)), np.zeros((6, 6))
    for axis in (0, 1):
        idx = [axis, axis + 2, axis + 4]
        f[np.ix_(idx, idx)], q[np.ix_(idx, idx)] = f1, q1
    p = np.diag([9.0, 9.0, 0.09, 0.09, accel ** 2, accel ** 2])
    eps = 1e-6
    for k in range(n):
        if k:
            p = f @ p @ f.T + q
        state = [target[k, 0], target[k, 1], target[k, 3] * math.cos(target[k, 2]),
                 target[k, 3] * math.sin(target[k, 2])]
        d0, r0 = _rate(pursuer[k], *state)
        h, g = np.zeros(6), np.zeros(6)
        for i in range(4):
            moved = list(state)
            moved[i] += eps
            d1, r1 = _rate(pursuer[k], *moved)
            h[i], g[i] = (d1 - d0) / eps, (r1 - r0) / eps
        gain = p @ h / (h @ p @ h + sigma ** 2)
        p = p - np.outer(gain, h @ p)
        assert bound[k] == pytest.approx(math.sqrt(g @ p @ g), rel=1e-4)


def test_the_turn_rate_prior_is_the_linearised_covariance_along_the_path():
    # the second prior (#25 item 6): a unicycle target with random-walk speed and turn
    # rate. Covariance form with F and Q by Van Loan's block exponential of the model
    # linearised at each step's start, gradients by finite differences of range_and_rate
    n, rate, sigma, q_v, q_w = 300, 20.0, 0.05, 1e-4, 2e-3
    dt = 1.0 / rate
    t = np.arange(n) * dt
    pursuer = np.c_[2.0 * np.sin(0.25 * t), 2.0 - 2.0 * np.cos(0.25 * t), 0.25 * t,
                    np.full(n, 0.5)]
    heading = 0.3 + 0.1 * t
    target = np.c_[-6.0 + np.cumsum(0.15 * np.cos(heading)) * dt,
                   1.0 + np.cumsum(0.15 * np.sin(heading)) * dt, heading, np.full(n, 0.15)]
    bound = turn_rate_bound(t, pursuer, target, information=1.0 / sigma ** 2,
                            speed_density=q_v, turn_density=q_w, prior_position_std=3.0,
                            prior_speed_std=0.3, prior_turn_std=0.5)
    p = np.diag([9.0, 9.0, 0.09, math.pi ** 2, 0.25])
    eps = 1e-6
    for k in range(n):
        if k:
            v, th = target[k - 1, 3], target[k - 1, 2]
            a = np.zeros((5, 5))
            a[0, 2], a[0, 3], a[1, 2], a[1, 3], a[3, 4] = (math.cos(th), -v * math.sin(th),
                                                           math.sin(th), v * math.cos(th), 1.0)
            block = np.zeros((10, 10))
            block[:5, :5], block[5:, 5:] = -a, a.T
            block[:5, 5:] = np.diag([0.0, 0.0, q_v, 0.0, q_w])
            e = _expm(block * dt)
            f = e[5:, 5:].T
            p = f @ p @ f.T + f @ e[:5, 5:]
        state = [target[k, 0], target[k, 1], target[k, 3], target[k, 2]]

        def rate_of(x, y, v, th):
            return range_and_rate(UnicycleState(*pursuer[k]), UnicycleState(x, y, th, v))
        d0, r0 = rate_of(*state)
        h, g = np.zeros(5), np.zeros(5)
        for i in range(4):
            moved = list(state)
            moved[i] += eps
            d1, r1 = rate_of(*moved)
            h[i], g[i] = (d1 - d0) / eps, (r1 - r0) / eps
        gain = p @ h / (h @ p @ h + sigma ** 2)
        p = p - np.outer(gain, h @ p)
        assert bound[k] == pytest.approx(math.sqrt(g @ p @ g), rel=1e-4)
    assert bound[-1] < 0.5 * bound[10]


def test_the_turn_densities_are_matched_to_the_run():
    t = np.arange(0.0, 100.0, 0.02)
    w = 0.5 * np.sin(2 * math.pi * t / 30.0)            # the paper's manoeuvring target
    heading = np.cumsum(w) * 0.02
    target = np.c_[np.zeros_like(t), np.zeros_like(t), heading, np.full(t.size, 0.15)]
    q_v, q_w = matched_turn_densities(t, target, horizon=5.0)
    later = t + 5.0 <= t[-1]
    want = np.mean((0.5 * np.sin(2 * math.pi * (t[later] + 5.0) / 30.0) - w[later]) ** 2) / 5.0
    assert q_w == pytest.approx(want, rel=0.02) and q_v == 1e-8      # constant speed: floor


def test_more_noise_or_a_harder_target_raise_the_bound():
    t, pursuer, target = _radial_path()

    def last(info, accel):
        return rate_bound(t, pursuer, target, information=info, accel_std=accel)[-1]
    assert last(400.0, 0.03) < last(100.0, 0.03)
    assert last(400.0, 0.01) < last(400.0, 0.03)


def test_a_correlated_reading_error_raises_the_bound_and_is_white_when_it_forgets_fast():
    t, pursuer, target = _radial_path()

    def last(**error):
        return rate_bound(t, pursuer, target, information=1 / 0.03 ** 2, accel_std=0.03,
                          **error)[-1]
    white = last()
    assert last(error_std=0.0, error_time=2.0) == white            # no error: the same
    corr = [last(error_std=s, error_time=1.5) for s in (0.01, 0.03, 0.06)]
    assert white < corr[0] < corr[1] < corr[2]
    # an error forgotten between readings (time constant 1e-4 s, readings 0.05 s apart)
    # is white: the bound of white noise with both variances
    both = rate_bound(t, pursuer, target, information=1 / (0.03 ** 2 + 0.04 ** 2),
                      accel_std=0.03)[-1]
    assert last(error_std=0.04, error_time=1e-4) == pytest.approx(both, rel=1e-6)
    with pytest.raises(ConfigError):
        last(error_std=-0.01)
    with pytest.raises(ConfigError):
        last(error_std=0.01, error_time=0.0)


def test_reading_information_of_gaussian_and_student_t_noise():
    assert reading_information(0.05) == pytest.approx(400.0)
    # Student-t, 3 degrees of freedom, the same standard deviation: (4 * 3) / (6 * 1) = 2x
    assert reading_information(0.05, 3.0) == pytest.approx(800.0)
    with pytest.raises(ConfigError):
        reading_information(0.05, 2.0)
    with pytest.raises(ConfigError):
        reading_information(0.0)


def test_no_estimator_beats_the_bound_on_the_noisy_table_i_case(config_dir):
    for estimator in ESTIMATORS:             # every estimator the package ships
        r = simulate(scenario_from_file(config_dir / 'noisy_uwb.yaml',
                                        {'pursuer': {'estimator': estimator}}))
        b = rate_bound_of(r)
        assert b.bound_rms > 0.0 and b.accel_std == pytest.approx(0.15 * 0.5 / 2, rel=0.05)
        assert b.estimate_rms >= b.bound_rms, (estimator, b)
        # under the turn-rate prior too, which knows more of such a target: lower
        turn = rate_bound_of(r, prior='turn')
        assert turn.prior == 'turn' and 0.0 < turn.bound_rms < b.bound_rms
        assert turn.estimate_rms == b.estimate_rms >= turn.bound_rms, (estimator, turn)


def test_the_bound_needs_a_noisy_sensor_and_an_estimate(config_dir):
    ideal = simulate(scenario_from_file(config_dir / 'paper_maneuver.yaml'))
    with pytest.raises(ConfigError, match='noisy sensor'):
        rate_bound_of(ideal)
    sc = scenario_from_file(config_dir / 'noisy_uwb.yaml')
    with pytest.raises(ConfigError, match="true d'"):
        rate_bound_of(simulate(dataclasses.replace(sc, exact_rate=True, duration=10.0)))


def test_simulate_prints_the_bound(config_dir, capsys):
    assert simulate_main([str(config_dir / 'noisy_uwb.yaml'), '--rate-bound']) == 0
    out = capsys.readouterr().out
    assert 'PCRB' in out and 'noisy_uwb' in out
    assert simulate_main([str(config_dir / 'paper_maneuver.yaml'), '--rate-bound']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'noisy sensor' in err
