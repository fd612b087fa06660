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
Robustness of the core: bad readings, outlier gating, and closed loops under faults.

The fault runs use the paper's manoeuvring scenario (config/paper_maneuver.yaml,
the default kalman_turn, gate on) with the rows of rangeguide_ros.evaluation.faults,
each with its band.
"""

import dataclasses
import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.estimation import make_estimator
from rangeguide_ros.core.guidance.controller import GuidanceController, OutlierGate
from rangeguide_ros.core.guidance.law import GuidanceLaw
from rangeguide_ros.core.world.sensor import FaultConfig, RangeChannel, RangeSensorConfig
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.evaluation.faults import FAULT_ROWS, SETTLED_AFTER, with_fault
from rangeguide_ros.params.scenario import scenario_from_file

LAW = GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83)


def _controller(gate=True):
    return GuidanceController(LAW, make_estimator('kalman_cv'),
                              OutlierGate(max_range_rate=0.65) if gate else None)


@pytest.mark.parametrize('value,reason', [
    (math.nan, 'invalid'), (math.inf, 'above_max_range'), (-math.inf, 'below_min_range'),
    (0.0, 'non_positive'), (-3.0, 'non_positive'), (150.0, 'above_max_range'),
    (0.01, 'below_min_range'),
])
def test_bad_readings_are_refused_counted_and_the_command_held(value, reason):
    c = _controller()
    good = c.on_range(1.0, 5.0, min_range=0.05, max_range=100.0)
    out = c.on_range(1.1, value, min_range=0.05, max_range=100.0)
    assert not out.accepted and out.reason == reason and c.rejected[reason] == 1
    assert (out.speed, out.turn_rate) == (good.speed, good.turn_rate)
    assert math.isfinite(out.turn_rate) and math.isfinite(out.speed)


def test_stale_and_duplicate_stamps_are_refused():
    c = _controller()
    c.on_range(2.0, 5.0)
    assert c.on_range(2.0, 5.0).reason == 'stale_stamp'
    assert c.on_range(1.5, 5.0).reason == 'stale_stamp'
    assert c.on_range(2.05, 5.0).accepted


def test_gate_refuses_a_jump_and_recovers_when_the_jump_was_real():
    c = _controller()
    t = 0.0
    for _ in range(20):
        t += 0.05
        c.on_range(t, 5.0)
    t += 0.05
    assert c.on_range(t, 10.0).reason == 'outlier'           # a +5 m spike
    t += 0.05
    assert c.on_range(t, 5.0).accepted                       # back to normal
    for k in range(2):                                       # the target really is at 9 m
        t += 0.05
        assert c.on_range(t, 9.0 + 0.001 * k).reason == 'outlier'
    t += 0.05
    out = c.on_range(t, 9.002)
    assert out.accepted and c.recoveries == 1
    assert out.d_hat == pytest.approx(9.0, abs=0.05)


def test_gate_hands_a_non_line_of_sight_burst_to_the_estimator_that_explains_it():
    # a +0.4 m bias for 1 s is wider than the gate (0.33 m): the gate must not restart
    # kalman_turn on the biased readings, which its bias state explains
    c = GuidanceController(LAW, make_estimator('kalman_turn', measurement_std=0.05),
                           OutlierGate(max_range_rate=0.65, noise_std=0.05))
    during, after = [], []
    for k in range(1, 201):
        t = 0.05 * k
        out = c.on_range(t, 5.4 if 100 < k <= 120 else 5.0)
        if 110 <= k <= 120:
            during.append((out.d_hat, c.estimator.bias))
        elif k > 140:
            after.append((out.d_hat, c.estimator.bias))
    assert c.recoveries == 2                            # the burst's start and its end
    assert all(abs(d - 5.0) < 0.05 and abs(b - 0.4) < 0.05 for d, b in during)
    assert all(abs(d - 5.0) < 0.05 and b == 0.0 for d, b in after)


def test_gate_and_kalman_turn_take_a_jump_beyond_any_burst_as_real_at_once():
    # the sensor re-locks 4 m farther: no non-line-of-sight bias is that large
    c = GuidanceController(LAW, make_estimator('kalman_turn', measurement_std=0.05),
                           OutlierGate(max_range_rate=0.65, noise_std=0.05))
    for k in range(1, 101):
        c.on_range(0.05 * k, 5.0)
    for k in range(101, 106):
        out = c.on_range(0.05 * k, 9.0)
    assert c.recoveries == 1 and c.estimator.bias == 0.0
    assert out.d_hat == pytest.approx(9.0, abs=0.1)


def test_gate_recovery_keeps_reordered_suspects_in_time_order():
    c = _controller()
    c.on_range(0.05, 5.0)
    assert c.on_range(0.20, 9.0).reason == 'outlier'
    assert c.on_range(0.10, 9.0).reason == 'outlier'    # older than the first suspect
    out = c.on_range(0.25, 9.0)
    assert out.accepted and c.recoveries == 1 and c.estimator.last_time == 0.25


def test_gate_off_lets_outliers_through():
    c = _controller(gate=False)
    c.on_range(0.0, 5.0)
    assert c.on_range(0.05, 10.0).accepted


def test_channel_faults_do_what_they_say():
    cfg = RangeSensorConfig(rate_hz=20.0)
    lat = RangeChannel(cfg, FaultConfig(latency=0.1))
    out = [lat.step(k * 0.05, 3.0 + k) for k in range(5)]
    assert out[0] == [] and out[1] == [] and out[2] == [(0.0, 3.0)]
    dup = RangeChannel(cfg, FaultConfig(duplicate_probability=1.0))
    assert dup.step(0.0, 3.0) == [(0.0, 3.0), (0.0, 3.0)]
    reo = RangeChannel(cfg, FaultConfig(reorder_probability=1.0))
    assert reo.step(0.0, 3.0) == [] and reo.step(0.05, 4.0) == [(0.05, 4.0), (0.0, 3.0)]
    burst = RangeChannel(cfg, FaultConfig(burst_probability=1.0, burst_duration=0.2))
    assert all(burst.step(k * 0.05, 3.0) == [] for k in range(4))
    with pytest.raises(UserError):
        FaultConfig(latency=-1.0)


@pytest.fixture(scope='module')
def maneuver(config_dir):
    """Return run(**changes): paper_maneuver.yaml simulated with scenario changes."""
    base = scenario_from_file(config_dir / 'paper_maneuver.yaml')

    def run(**kw):
        if 'sensor' in kw:
            kw['sensor'] = dataclasses.replace(base.sensor, **kw['sensor'])
        return simulate(dataclasses.replace(base, **kw))
    return run


@pytest.mark.parametrize('name,seed', [(name, None) for name in FAULT_ROWS
                                       if name != 'every fault at once']
                         + [('every fault at once', seed) for seed in range(3)])
def test_closed_loop_converges_under_faults(config_dir, name, seed):
    # the table and its bands: rangeguide_ros.evaluation.faults (bands from a seed spread)
    row = FAULT_ROWS[name]
    r = simulate(with_fault(scenario_from_file(config_dir / 'paper_maneuver.yaml'), row, seed))
    assert np.all(np.isfinite(r.u)) and np.all(np.abs(r.u) <= 1.0)
    late = r.t >= SETTLED_AFTER
    assert np.abs(r.d[late] - 2.0).max() <= row.band, name


def test_without_the_gate_outliers_break_a_range_only_filter(maneuver, config_dir):
    # on every one of 4 sensor seeds: 5 m outliers ungated move the range-only filter's
    # loop 0.25 m or more off d0, five times what the same readings do through the gate
    gate = scenario_from_file(config_dir / 'paper_maneuver.yaml').gate
    for seed in range(4):
        late = [np.abs(r.d[r.t >= 90.0] - 2.0).max() for r in (
            maneuver(sensor={'outlier_probability': 0.05, 'outlier_size': 5.0}, gate=g,
                     estimator='kalman_cv', estimator_settings={'measurement_std': 0.01},
                     sensor_seed=seed) for g in (None, gate))]
        assert late[0] > 0.25 and late[0] > 5.0 * late[1], (seed, late)


def test_kalman_turn_rejects_outliers_itself_without_the_gate(maneuver):
    # its model predicts the range well enough to refuse a 5 m spike on its own
    r = maneuver(sensor={'outlier_probability': 0.05, 'outlier_size': 5.0}, gate=None)
    assert r.scenario.estimator == 'kalman_turn'
    assert np.abs(r.d[r.t >= 90.0] - 2.0).max() <= 0.10
