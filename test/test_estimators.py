"""Range-rate estimators: one interface, irregular samples, by-name construction."""

import math

import numpy as np
import pytest

from rangeguide_ros.core.estimators import ESTIMATORS, make_estimator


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
    assert ahead.d == pytest.approx(now.d + 0.5 * now.d_dot)
    est.reset()
    assert not est.initialized


def test_make_estimator_errors_are_clear():
    with pytest.raises(ValueError, match='unknown estimator'):
        make_estimator('magic')
    with pytest.raises(ValueError, match='bad settings'):
        make_estimator('levant', gain=3)
    with pytest.raises(ValueError, match='lipschitz'):
        make_estimator('levant', lipschitz=-1.0)
