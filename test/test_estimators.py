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
    from rangeguide_ros.core.simulator import simulate
    from rangeguide_ros.scenario import load_params_file, scenario_from_params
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


def test_ekf_uses_own_motion_to_hold_range_under_noise():
    kalman = _noisy_steady('kalman_cv')
    ekf = _noisy_steady('ekf')
    assert ekf <= 0.05 and ekf * 3 <= kalman
    assert _noisy_steady('ekf', control_rate=100.0) < ekf     # predicting between samples


def test_ekf_dead_reckons_commands_that_change_between_samples():
    from rangeguide_ros.core.estimation import RangeOnlyEKF
    a, b = RangeOnlyEKF(), RangeOnlyEKF()
    for est in (a, b):
        est.set_ego(0.0, 0.5, 0.0)
        est.update(0.0, 5.0)
    a.set_ego(0.05, 0.5, 1.0)        # the command changed halfway to the next sample
    b.set_ego(0.0, 0.5, 1.0)
    a.update(0.1, 5.0)
    b.update(0.1, 5.0)
    assert a.ego.theta == pytest.approx(0.05) and b.ego.theta == pytest.approx(0.1)
    with pytest.raises(UserError, match='hypotheses|bearings'):
        make_estimator('ekf', bearings=0)
