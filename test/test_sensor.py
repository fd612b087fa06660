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

"""Range sensor model: noise, dropouts, outliers, REP 117 out-of-range values."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.world.sensor import RangeSensor, RangeSensorConfig


def test_ideal_sensor_returns_truth():
    s = RangeSensor(RangeSensorConfig())
    assert s.measure(3.25) == 3.25


def test_rep117_out_of_range_values():
    s = RangeSensor(RangeSensorConfig(min_range=0.5, max_range=10.0))
    assert s.measure(0.2) == -math.inf
    assert s.measure(12.0) == math.inf
    bad = RangeSensor(RangeSensorConfig(invalid_probability=1.0))
    assert math.isnan(bad.measure(3.0))


def test_noise_dropout_and_outlier_statistics():
    cfg = RangeSensorConfig(noise_std=0.05, dropout_probability=0.3,
                            outlier_probability=0.05, outlier_size=5.0)
    s = RangeSensor(cfg, seed=7)
    readings = [s.measure(20.0) for _ in range(20000)]
    kept = np.array([r for r in readings if r is not None])
    assert abs(1 - kept.size / 20000 - 0.3) < 0.015
    outliers = np.abs(kept - 20.0) > 1.0
    assert abs(outliers.mean() - 0.05) < 0.01
    assert np.all(np.abs(np.abs(kept[outliers] - 20.0) - 5.0) < 0.5)
    assert np.std(kept[~outliers]) == pytest.approx(0.05, rel=0.05)
    assert cfg.variance == pytest.approx(0.0025)


def test_same_seed_same_readings():
    cfg = RangeSensorConfig(noise_std=0.1, dropout_probability=0.2)
    a, b, c = RangeSensor(cfg, seed=3), RangeSensor(cfg, seed=3), RangeSensor(cfg, seed=4)
    ra = [a.measure(5.0) for _ in range(200)]
    assert ra == [b.measure(5.0) for _ in range(200)]
    assert ra != [c.measure(5.0) for _ in range(200)]


@pytest.mark.parametrize('kwargs', [{'rate_hz': 0.0}, {'noise_std': -0.1},
                                    {'dropout_probability': 1.5},
                                    {'min_range': 5.0, 'max_range': 1.0}])
def test_config_refuses_bad_settings(kwargs):
    with pytest.raises(UserError):
        RangeSensorConfig(**kwargs)


def test_heavy_tails_keep_sigma_and_leave_the_gaussian_stream_alone():
    base = RangeSensor(RangeSensorConfig(noise_std=0.05), seed=3)
    heavy = RangeSensor(RangeSensorConfig(noise_std=0.05, noise_dof=3.0), seed=3)
    g = np.array([base.measure(10.0) for _ in range(40000)]) - 10.0
    t = np.array([heavy.measure(10.0) for _ in range(40000)]) - 10.0
    assert np.std(g) == pytest.approx(0.05, rel=0.03)
    assert np.std(t) == pytest.approx(0.05, rel=0.15)          # Student-t, 3 dof, same sigma
    assert np.mean(np.abs(t) > 0.2) > 10 * np.mean(np.abs(g) > 0.2)   # beyond 4 sigma
    assert np.all(np.sign(t) == np.sign(g))     # the same Gaussian draws, rescaled


def test_nlos_bursts_add_a_positive_bias_for_their_length():
    cfg = RangeSensorConfig(rate_hz=20.0, noise_std=0.0, nlos_rate=0.05, nlos_bias=0.3,
                            nlos_duration=1.0)
    s = RangeSensor(cfg, seed=1)
    bias = np.array([s.measure(5.0) for _ in range(20 * 2000)]) - 5.0   # 2000 s
    on = bias > 0.0
    assert np.all(bias >= 0.0) and np.all(bias[on] >= 0.15 - 1e-12)
    assert np.all(bias[on] <= 0.45 + 1e-12)
    starts = np.count_nonzero(np.diff(on.astype(int)) == 1)
    assert 0.7 * 100 < starts < 1.3 * 100                       # 0.05 bursts/s over 2000 s
    assert on.mean() == pytest.approx(0.05 * 1.0, rel=0.3)      # mean length 1 s
    with pytest.raises(UserError):
        RangeSensorConfig(noise_dof=2.0)


# -- real-sensor parts: Gauss-Markov over travel, spikes, a recorded trace -------------------

@pytest.mark.parametrize('seed', range(3))
def test_the_correlated_error_is_gauss_markov_over_the_distance_travelled(seed):
    from rangeguide_ros.core.world.calibration import gauss_markov_fit
    s = RangeSensor(RangeSensorConfig(correlated_std=0.05, correlation_length=0.7), seed)
    step = 0.01                                    # [m] travelled between samples
    e = np.array([s.measure(5.0, travel=step) - 5.0 for _ in range(100_000)])
    white, correlated, rho = gauss_markov_fit(e - e.mean(), max_lag=2000)
    assert correlated == pytest.approx(0.05, rel=0.10) and white < 0.005
    assert -step / math.log(rho) == pytest.approx(0.7, rel=0.10)


def test_standing_still_the_correlated_error_stays_and_spikes_go_up():
    still = RangeSensor(RangeSensorConfig(correlated_std=0.05))
    first = still.measure(2.0)
    assert all(still.measure(2.0) == first for _ in range(100))      # multipath stays
    s = RangeSensor(RangeSensorConfig(spike_probability=0.01, spike_max=3.0), 1)
    up = np.array([s.measure(2.0) for _ in range(50_000)]) - 2.0
    spikes = up[up > 0.0]
    assert np.all(up >= 0.0) and spikes.min() >= 0.2 and spikes.max() <= 3.0
    assert spikes.size / up.size == pytest.approx(0.01, rel=0.15)
    with pytest.raises(UserError, match='spike_max'):
        RangeSensorConfig(spike_max=0.1)


def test_a_trace_replays_its_errors_by_time_or_travel_and_wraps(tmp_path):
    from rangeguide_ros.core.world.sensor import ErrorTrace, read_trace
    path = tmp_path / 'trace.csv'
    path.write_text('t,travel,error\n0,0,0.1\n1,0.5,\n2,1.0,0.3\n')
    trace = read_trace(str(path))
    assert trace.index == (0.0, 1.0, 2.0) and math.isnan(trace.error[1])
    s = RangeSensor(RangeSensorConfig(noise_std=1.0, trace=ErrorTrace((0.0, 2.0), (0.1, 0.3))))
    assert s.measure(4.0, 0.0) == pytest.approx(4.1)              # in place of the noise
    assert s.measure(4.0, 1.0) == pytest.approx(4.2)              # interpolated
    assert s.measure(4.0, 2.5) == pytest.approx(4.15)             # wrapped
    assert math.isnan(RangeSensor(RangeSensorConfig(trace=trace)).measure(4.0, 1.0))
    by_travel = RangeSensor(RangeSensorConfig(trace=read_trace(str(path), 'travel'),
                                              trace_index='travel'))
    assert by_travel.measure(4.0, 5.0, travel=0.0) == pytest.approx(4.1)
    for bad in ('t,err\n0,1\n', 't,error\n0,1\n', 't,error\n0,1\n1,x\n', 't,error\n1,0\n0,1\n'):
        path.write_text(bad)
        with pytest.raises(UserError, match='sensor.trace'):
            read_trace(str(path))
    with pytest.raises(UserError, match='cannot read'):
        read_trace(str(tmp_path / 'missing.csv'))


def test_a_params_file_names_its_trace_relative_to_itself(tmp_path, config_dir):
    from rangeguide_ros.core.world.simulator import simulate
    from rangeguide_ros.params.scenario import scenario_from_file
    folder = tmp_path / 'case'
    folder.mkdir()
    (folder / 'errors.csv').write_text('t,error\n0,0.2\n1000,0.2\n')
    text = (config_dir / 'paper_steady.yaml').read_text()
    params = folder / 'case.yaml'
    params.write_text(text.replace('/**/plant:\n  ros__parameters:\n',
                                   '/**/plant:\n  ros__parameters:\n'
                                   '    sensor.trace: errors.csv\n', 1))
    r = simulate(scenario_from_file(params))         # run from another folder
    late = r.t > r.t[-1] - 50.0
    # a constant +0.2 m error: the pursuer holds the reading at d0, 0.2 m short
    assert np.mean(r.d[late]) == pytest.approx(2.0 - 0.2, abs=0.01)
