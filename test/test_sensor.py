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
from rangeguide_ros.core.sensor import RangeSensor, RangeSensorConfig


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
