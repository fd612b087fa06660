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
The scenario matrix: its coverage, and the default estimator's bars on a subset of it.

The whole matrix (66 cases) is a ``make bench`` table (bench/RESULTS.md), where
the cases that miss a bar are listed; here a subset of 16 runs in simulated time
with the bars of rangeguide_ros.evaluation.matrix.verdicts as assertions.
"""

import pytest
from rangeguide_ros.evaluation.matrix import (CASES, params_of, PLANTS, run_case, SENSORS, STARTS,
                                              TARGETS, verdicts)

SUBSET = [
    'ideal50/sinusoidal/d0=2/table1/ideal',
    's0.05@20/sinusoidal/d0=2/table1/ideal',
    's0.02@50/sinusoidal/d0=2/table1/ideal',
    's0.1@50/sinusoidal/d0=2/table1/ideal',
    'heavy/sinusoidal/d0=2/table1/ideal',
    'nlos/sinusoidal/d0=2/table1/ideal',
    'ideal50/evasive/d0=2/table1/ideal',
    's0.05@20/steady/d0=2/table1/ideal',
    's0.05@20/evasive/d0=3/inside/ideal',
    's0.05@20/random/d0=5/table1/ideal',
    'ideal50/sinusoidal/d0=2/away/ideal',
    'ideal50/sinusoidal/d0=2/table1/lag0.1',
    's0.05@20/steady/d0=2/table1/lag0.1',
    's0.05@20/random/d0=2/table1/lag0.1',
    'nlos/steady/d0=2/table1/lag0.1',
    'ideal50/evasive/d0=2/table1/lag0.2',
]
BY_NAME = {c.name: c for c in CASES}
# the Table I target on the ideal plant with noise: the default's d' error within 2x the
# PCRB there, kalman_cv's 3x or more. Over 10 seeds per case (bench/seed_spread.py) the
# default's means are 1.34-1.46x, the worst 1.79x (heavy tails); the widest case's
# mean + 3 sd is 1.95x. kalman_cv is at least 4.98x.
NEAR_THE_BOUND = ('s0.05@20/sinusoidal/d0=2/table1/ideal', 's0.02@50/sinusoidal/d0=2/table1/ideal',
                  's0.1@50/sinusoidal/d0=2/table1/ideal', 'heavy/sinusoidal/d0=2/table1/ideal')


def test_the_matrix_covers_every_axis():
    assert len(CASES) >= 60 and len({c.name for c in CASES}) == len(CASES)
    assert {c.sensor for c in CASES} == set(SENSORS)
    assert {c.target for c in CASES} == set(TARGETS)
    assert {c.d0 for c in CASES} == {2.0, 3.0, 5.0}
    assert {c.start for c in CASES} == set(STARTS)
    assert {c.plant for c in CASES} == set(PLANTS)
    noise = {SENSORS[c.sensor]['sensor.noise_std'] for c in CASES}
    rates = {SENSORS[c.sensor]['sensor.rate'] for c in CASES}
    assert {0.0, 0.02, 0.05, 0.1} <= noise and {10.0, 20.0, 50.0} <= rates


def test_the_subset_mixes_ideal_and_noisy_sensors_and_plants():
    cases = [BY_NAME[n] for n in SUBSET]
    assert len(cases) >= 12
    assert {c.noisy for c in cases} == {True, False}
    assert {c.plant != 'ideal' for c in cases} == {True, False}


def test_a_lagged_case_runs_the_default_on_odometry_told_the_lag():
    p = params_of(BY_NAME['s0.05@20/steady/d0=2/table1/lag0.1'], 'default')['pursuer']
    assert p['estimator'] == 'kalman_turn' and p['ego_motion'] == 'odometry'
    assert p['turn.actuator_lag'] == 0.1
    assert params_of(BY_NAME['s0.05@20/steady/d0=2/table1/lag0.1'],
                     'kalman_cv')['pursuer']['estimator'] == 'kalman_cv'


@pytest.mark.parametrize('name', SUBSET)
def test_the_default_estimator_clears_its_bars(name):
    # each case runs once, in its own test: the cases spread over the xdist workers
    result = run_case(BY_NAME[name])
    bars = verdicts(result)
    assert bars, name
    failed = {bar: figures for bar, (ok, figures) in bars.items() if not ok}
    assert not failed, f'{name}: {failed}'
    # the PCRB is a floor for every estimator on every noisy case, under either prior
    for estimate, rate in [*result.rates.items(), *result.turn_rates.items()]:
        assert rate.estimate_rms >= rate.bound_rms, (name, estimate, rate)
    if name in NEAR_THE_BOUND:
        assert result.rates['default'].ratio <= 2.0, name
        assert result.rates['kalman_cv'].ratio >= 3.0, name
    if name == 's0.05@20/sinusoidal/d0=2/table1/ideal':
        # the bar: sigma 0.05 m at 20 Hz, the manoeuvring target, steady RMS <= 0.05 m
        assert result.rms('default') <= 0.05


def test_the_subset_covers_the_bound_cases():
    assert set(NEAR_THE_BOUND) <= set(SUBSET)
    assert 's0.05@20/sinusoidal/d0=2/table1/ideal' in SUBSET


def _with_layer(name, phi, ki):
    layer = {'boundary_layer': phi, 'layer_integral': ki}
    return run_case(BY_NAME[name], ('default',), layer).metrics['default']


@pytest.mark.parametrize('name,phi,ki', [
    ('ideal50/sinusoidal/d0=2/table1/lag0.2', 0.03, 2.0),    # a precise sensor
    ('s0.05@20/sinusoidal/d0=2/table1/lag0.1', 0.3, 3.0),    # UWB-like (config/lagged_uwb.yaml)
])
def test_the_documented_boundary_layer_calms_a_lagged_actuator(name, phi, ki):
    sign = _with_layer(name, 0.0, 0.0)
    layer = _with_layer(name, phi, ki)
    assert layer.steady_rms <= 1.5 * sign.steady_rms
    assert layer.switches_per_second <= 2.0 < sign.switches_per_second
