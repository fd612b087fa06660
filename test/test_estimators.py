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

"""Range-rate estimators: one interface, irregular samples, by-name construction."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.estimation import ESTIMATORS, make_estimator


def _signal(t):
    return 6.0 + 0.3 * t + 0.4 * np.sin(0.5 * t), 0.3 + 0.2 * np.cos(0.5 * t)


@pytest.mark.parametrize('name,settings,tolerance', [
    ('finite_difference', {}, 0.01),
    ('kalman_cv', {}, 0.03),
    # |d''| <= 0.1 m/s^2 here; Levant's error scales with L * dt (dt <= 0.03 s).
    ('levant', {'lipschitz': 0.2}, 0.05),
])
def test_tracks_range_rate_with_irregular_samples(name, settings, tolerance):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.03, 2000))   # irregular 33-100 Hz
    d, d_dot = _signal(t)
    est = make_estimator(name, **settings)
    errors = []
    for ti, di, vi in zip(t, d, d_dot):
        e = est.update(float(ti), float(di))
        errors.append(e.d_dot - vi)
    late = np.abs(errors[len(errors) // 4:])
    assert late.max() < tolerance


def test_kalman_filters_noise_better_than_finite_difference():
    rng = np.random.default_rng(4)
    t = np.arange(1, 1200) * 0.05
    d, d_dot = _signal(t)
    z = d + rng.normal(0, 0.05, t.size)
    rms = {}
    for name, settings in (('finite_difference', {}),
                           ('kalman_cv', {'measurement_std': 0.05, 'process_noise': 0.05})):
        est = make_estimator(name, **settings)
        err = [est.update(float(a), float(b)).d_dot - v for a, b, v in zip(t, z, d_dot)]
        rms[name] = float(np.sqrt(np.mean(np.square(err[100:]))))
    assert rms['kalman_cv'] < rms['finite_difference'] / 5


@pytest.mark.parametrize('name', sorted(ESTIMATORS))
def test_interface_contract(name):
    est = make_estimator(name)
    assert not est.initialized
    with pytest.raises(RuntimeError):
        est.predict(0.0)
    first = est.update(1.0, 5.0)
    assert first.d == 5.0 and first.d_dot == 0.0 and est.last_time == 1.0
    est.update(1.1, 5.05)
    with pytest.raises(ValueError, match='not after'):
        est.update(1.1, 5.0)
    with pytest.raises(ValueError, match='finite'):
        est.update(1.2, math.nan)
    now = est.estimate()
    ahead = est.predict(1.6)
    if not est.uses_ego_motion:
        assert ahead.d == pytest.approx(now.d + 0.5 * now.d_dot)
    assert math.isfinite(ahead.d) and math.isfinite(ahead.d_dot)
    est.reset()
    assert not est.initialized


def test_make_estimator_errors_are_clear():
    with pytest.raises(UserError, match='unknown estimator'):
        make_estimator('magic')
    with pytest.raises(UserError, match='bad settings'):
        make_estimator('levant', gain=3)
    with pytest.raises(UserError, match='lipschitz'):
        make_estimator('levant', lipschitz=-1.0)


def _noisy_steady(estimator, control_rate=None, seed=0):
    """Return the steady-state RMS on Table I's steady scenario with the noisy_uwb sensor."""
    import dataclasses
    from rangeguide_ros.core.world.simulator import simulate
    from rangeguide_ros.params.scenario import load_params_file, scenario_from_params
    from conftest import CONFIG
    p = load_params_file(CONFIG / 'noisy_uwb.yaml')
    p['pursuer'] = dict(p['pursuer'], estimator=estimator,
                        **{'target.max_speed': 0.0, 'target.max_turn_rate': 0.0})
    p['target_sim'] = dict(p['target_sim'], model='stationary', max_speed=0.0,
                           max_turn_rate=0.0, initial_speed=0.0)
    p['plant'] = dict(p['plant'], seed=seed)
    sc = scenario_from_params(p)
    if control_rate:
        sc = dataclasses.replace(sc, control_rate_hz=control_rate)
    r = simulate(sc)
    late = r.t > 100.0
    return float(np.sqrt(np.mean((r.d[late] - 2.0) ** 2)))


def test_kalman_turn_uses_own_turning_to_hold_range_under_noise():
    kalman = _noisy_steady('kalman_cv')
    turn = _noisy_steady('kalman_turn')
    assert turn <= 0.05 and turn * 3 <= kalman


def _circling(seed=0, lag=None, noise=0.05):
    """Return rows of a pursuer bang-banging around a steady target at ~2 m (t, z, d', u, w)."""
    from rangeguide_ros.core.kinematics import range_and_rate, step, UnicycleLimits, UnicycleState
    lim = UnicycleLimits(0.5, 1.0)
    rng = np.random.default_rng(seed)
    p, target = UnicycleState(0.0, -2.0, 0.0, 0.5), UnicycleState(0.0, 0.0, 0.0, 0.0)
    rows, w = [], 0.0
    for k in range(1200):                      # 60 s at 20 Hz
        t = 0.05 * k
        d, rate = range_and_rate(p, target)
        u = 1.0 if d - 2.0 + rate > 0 else -1.0 if (k // 3) % 2 else 0.6
        rows.append((t, d + rng.normal(0.0, noise), rate, u, w))
        for _ in range(10):                    # 5 ms sub-steps: the applied turn rate lags
            w = u if lag is None else w + (u - w) * (1.0 - math.exp(-0.005 / lag))
            p = step(p, 0.5, w, 0.005, lim)
    return rows


def _rate_error(name, rows, odometry=False, noise=0.05, **settings):
    est = make_estimator(name, measurement_std=noise, **settings)
    err = []
    for t, z, rate, u, w in rows:
        if odometry:
            est.set_odometry(t, 0.0, 0.0, 0.0, 0.5, w)
        e = est.update(t, z)
        est.set_ego(t, 0.5, u)
        err.append(e.d_dot - rate)
    return float(np.sqrt(np.mean(np.square(err[400:]))))


def test_kalman_turn_explains_the_pursuers_own_switching():
    rows = _circling()
    cv, turn = _rate_error('kalman_cv', rows), _rate_error('kalman_turn', rows)
    assert turn < cv / 3


def test_kalman_turn_takes_the_turn_rate_from_odometry_over_commands():
    rows = _circling(lag=0.2, noise=0.01)      # commands say one thing, the base does another
    by_commands = _rate_error('kalman_turn', rows, noise=0.01)
    by_odometry = _rate_error('kalman_turn', rows, odometry=True, noise=0.01)
    told_the_lag = _rate_error('kalman_turn', rows, odometry=True, noise=0.01, turn_lag=0.2)
    assert by_odometry < 0.8 * by_commands and told_the_lag <= by_odometry


@pytest.mark.parametrize('tau,g,decay,lag', [
    (0.05, 0.3, -0.4, 0.1), (0.1, -0.5, 1.0, 0.2), (0.02, 0.1, 0.5, 0.01), (0.05, 0.2, 0.3, 10.0)])
def test_a_lagging_turn_moves_the_filter_as_many_short_constant_pieces(tau, g, decay, lag):
    # the exact transition and noise of an input g + decay exp(-s / lag) against the
    # composition of 2000 constant pieces (midpoint values): equal to the pieces' own
    # error, O(h^2); with no decay the constant piece's own matrices
    from rangeguide_ros.core.estimation.turning import _lag_motion, _noise, _transition
    q = (0.0, 1e-3, 0.01, 0.03, 0.0)
    f_exact, q_exact = _lag_motion(tau, g, decay, lag, q)
    f_sum, q_sum, n = np.eye(5), np.zeros((5, 5)), 2000
    for k in range(n):
        gk = g + decay * math.exp(-(k + 0.5) * tau / n / lag)
        f = _transition(gk, tau / n)
        f_sum, q_sum = f @ f_sum, f @ q_sum @ f.T + _noise(gk, tau / n, q)
    assert np.abs(f_exact - f_sum).max() <= 1e-8 * np.abs(f_sum).max()
    assert np.abs(q_exact - q_sum).max() <= 1e-8 * np.abs(q_sum).max()
    f0, q0 = _lag_motion(tau, g, 0.0, lag, q)
    assert np.abs(f0 - _transition(g, tau)).max() <= 1e-15
    assert np.abs(q0 - _noise(g, tau, q)).max() <= 1e-12 * np.abs(q0).max()


def test_kalman_turn_rides_out_a_non_line_of_sight_burst():
    rng = np.random.default_rng(5)
    outs = {}
    for detect in (True, False):
        est = make_estimator('kalman_turn', measurement_std=0.05, burst_detection=detect)
        worst = 0.0
        for k in range(600):
            t = 0.05 * k
            bias = 0.3 if 400 <= k < 420 else 0.0     # +0.3 m for 1 s
            e = est.update(t, 5.0 + bias + rng.normal(0.0, 0.05))
            est.set_ego(t, 0.5, 0.0)
            if k >= 400:
                worst = max(worst, abs(e.d - 5.0))
        outs[detect] = (worst, est.bursts)
    assert outs[True][1] == 1 and outs[True][0] < 0.08
    assert outs[False][1] == 0 and outs[False][0] > outs[True][0]


def test_kalman_turn_sketches_the_target_on_the_side_it_circles():
    est = make_estimator('kalman_turn', measurement_std=0.05)
    assert est.relative_position() is None
    for t, z, rate, u, w in _circling():
        est.update(t, z)
        est.set_ego(t, 0.5, u)
    x, y = est.relative_position()
    # the pursuer circles counter-clockwise around the target: the target is to its left
    assert math.hypot(x, y) == pytest.approx(est.estimate().d) and y > 1.5
    with pytest.raises(UserError, match='jump_k'):
        make_estimator('kalman_turn', huber_k=3.0, jump_k=2.0)


@pytest.mark.parametrize('name', sorted(ESTIMATORS))
def test_each_estimator_declares_the_settings_a_params_file_gives_it(name):
    # the registry is the one place: the parameter table, the pursuer's configuration and
    # the docs read what the estimator declares (issue 28 item 5)
    import inspect
    from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
    from rangeguide_ros.params.pursuer_config import PursuerConfig
    cls = ESTIMATORS[name]
    keywords = inspect.signature(cls).parameters
    for s in cls.settings:
        assert keywords[s.keyword].default == s.default, s      # one default, not two
        assert type(s.default) is type(keywords[s.keyword].default)
    assert set(cls.given) <= set(keywords)
    specs = {p.name: p for p in PURSUER_PARAMS}
    for s in cls.settings:
        spec = specs[s.parameter]
        assert (spec.default, spec.unit, spec.low, spec.high) == \
            (s.default, s.unit, s.low, s.high) and spec.description.startswith(name + ': ')
    values = resolve(PURSUER_PARAMS, {'estimator': name, 'range_noise_std': 0.07, 'speed': 0.6,
                                      **{s.parameter: s.default for s in cls.settings}})
    config = PursuerConfig.from_params(values)
    assert set(config.estimator_settings) == set(cls.given) | {s.keyword for s in cls.settings}
    assert config.estimator_settings.get('measurement_std', 0.07) == 0.07
    assert config.estimator_settings.get('max_range_rate', 0.75) == pytest.approx(0.75)
    assert isinstance(config.make_estimator(), cls)


def test_every_estimator_parameter_belongs_to_one_estimator():
    from rangeguide_ros.params.param_spec import ESTIMATOR_PARAMS
    owners = [s.parameter for cls in ESTIMATORS.values() for s in cls.settings]
    assert len(owners) == len(set(owners)) == len(ESTIMATOR_PARAMS)
    assert {'turn.accel_noise', 'kalman.process_noise', 'levant.lipschitz'} <= set(owners)
