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
with the bars of rangeguide_ros.evaluation.matrix.verdicts as assertions (on seed set
0; the bars the bench records missed on that set are asserted missed).
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from rangeguide_ros.evaluation.matrix import (CaseResult, CASES, margins, NEAR_THE_BOUND,
                                              params_of, PLANTS, run_case, SEED_SETS, seeded,
                                              SENSORS, STARTS, TARGETS, verdicts)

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
# the subset's bars `make bench` records missed on seed set 0 (bench/RESULTS.md, "bars
# missed"): asserted missed here too, so a change that clears or breaks one is seen
MISSED_ON_SET_0 = {
    's0.05@20/sinusoidal/d0=2/table1/ideal': {'no divergence'},      # max 0.1598 m
    's0.05@20/random/d0=5/table1/ideal': {'3x kalman_cv', '2.5x floor'},
    'nlos/steady/d0=2/table1/lag0.1': {'3x kalman_cv', 'no divergence'},
}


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
    assert set(failed) == MISSED_ON_SET_0.get(name, set()), f'{name}: {failed}'
    # the PCRB is a floor for every estimator on every noisy case, under either prior
    for estimate, rate in [*result.rates.items(), *result.turn_rates.items()]:
        assert rate.estimate_rms >= rate.bound_rms, (name, estimate, rate)
    if name in NEAR_THE_BOUND:
        assert result.rates['default'].ratio <= 2.0, name
        assert result.rates['kalman_cv'].ratio >= 3.0, name
    if name == 's0.05@20/sinusoidal/d0=2/table1/ideal':
        # the bar: sigma 0.05 m at 20 Hz, the manoeuvring target, steady RMS <= 0.05 m
        # over the seed sets (0.0503 m on set 0, the worst of the five)
        rms = [result.rms('default')] + [run_case(seeded(BY_NAME[name], offset),
                                                  ('default',)).rms('default')
                                         for offset in SEED_SETS[1:]]
        assert np.mean(rms) <= 0.05 and max(rms) <= 0.055, rms


def test_the_subset_covers_the_bound_cases():
    assert set(NEAR_THE_BOUND) <= set(SUBSET)
    assert 's0.05@20/sinusoidal/d0=2/table1/ideal' in SUBSET


def _metrics(rms, settle=10.0, peak=0.1):
    return SimpleNamespace(steady_rms=rms, settle_time=settle, steady_max=peak)


def test_a_bar_holds_while_its_margin_is_at_most_one():
    noisy = BY_NAME['s0.05@20/sinusoidal/d0=2/table1/ideal']
    at_the_bar = CaseResult(noisy, {'default': _metrics(0.05), 'kalman_cv': _metrics(0.1501),
                                    'floor': _metrics(0.0201, peak=0.04)})
    m = margins(at_the_bar)
    assert m['3x kalman_cv'][0] == pytest.approx(0.15 / 0.1501)
    assert m['2.5x floor'][0] == pytest.approx(0.05 / 0.05025)
    assert m['no divergence'][0] == pytest.approx(0.1 / 0.15)
    assert all(ok for ok, _ in verdicts(at_the_bar).values())
    beyond = CaseResult(noisy, {'default': _metrics(0.05), 'kalman_cv': _metrics(0.149),
                                'floor': _metrics(0.019, peak=0.06)})
    assert not verdicts(beyond)['3x kalman_cv'][0] and not verdicts(beyond)['2.5x floor'][0]
    assert 'no divergence' not in margins(beyond)          # the floor itself beyond 0.05 m
    ideal = BY_NAME['ideal50/sinusoidal/d0=2/table1/ideal']
    never = CaseResult(ideal, {'default': _metrics(0.01, math.inf),
                               'kalman_cv': _metrics(0.01, math.inf)})
    assert verdicts(never)['settle vs kalman_cv'][0]         # neither settles: as allowed
    late = CaseResult(ideal, {'default': _metrics(0.01, math.inf),
                              'kalman_cv': _metrics(0.01, 30.0)})
    assert margins(late)['settle vs kalman_cv'][0] == math.inf


def test_every_seed_set_draws_its_own_seeds():
    assert len(SEED_SETS) >= 5 and SEED_SETS[0] == 0
    assert all(seeded(c, 0) == c for c in CASES)
    seeds = [seeded(c, offset).seed for offset in SEED_SETS for c in CASES]
    assert len(set(seeds)) == len(seeds)                     # no run shares another's draws
    case = BY_NAME['s0.05@20/sinusoidal/d0=2/table1/ideal']
    a, b = (params_of(seeded(case, k), 'default') for k in SEED_SETS[:2])
    assert a['plant']['seed'] != b['plant']['seed']
    assert a['target_sim']['seed'] != b['target_sim']['seed']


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
