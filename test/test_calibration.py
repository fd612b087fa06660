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
Range calibration (#26): a sensor that reports scale * d + bias, and the pursuer that undoes it.

The shared UWB run shows +0.09 to +0.32 m of offset per tag-anchor pair and
about 1.5 % of scale; the bias passed one for one into d - d0.
"""

import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import ConfigError
from rangeguide_ros.core.pursuer_step import CONTACT, StepRules
from rangeguide_ros.core.safety import SafetyConfig
from rangeguide_ros.core.sensor import RangeSensor, RangeSensorConfig
from rangeguide_ros.core.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file

BIAS, SCALE, D0 = 0.14, 1.015, 2.0     # about the shared run's, at 2 m


def test_the_sensor_reports_scale_times_the_range_plus_its_bias():
    sensor = RangeSensor(RangeSensorConfig(bias=BIAS, scale=SCALE))
    for d in (0.5, 2.0, 7.25):
        assert sensor.measure(d) == pytest.approx(SCALE * d + BIAS, abs=1e-12)
    with pytest.raises(ConfigError, match='scale'):
        RangeSensorConfig(scale=0.0)
    with pytest.raises(ConfigError, match='bias'):
        RangeSensorConfig(bias=math.nan)


def test_the_step_calibrates_valid_readings_only():
    rules = StepRules(SafetyConfig(timeout=0.5), range_offset=BIAS, range_scale=SCALE)
    value, low, high = rules.calibrate(SCALE * 3.0 + BIAS, 0.05, 100.0)
    assert value == pytest.approx(3.0, abs=1e-12) and low is None and high is None
    assert rules.calibrate(0.1, 0.05, 100.0)[0] == CONTACT       # below the offset: contact
    for raw in (math.nan, math.inf, -1.0, 0.01):                 # refused as they came
        assert rules.calibrate(raw, 0.05, 100.0) == (raw, 0.05, 100.0) or math.isnan(raw)
    assert rules.calibrate(200.0, 0.05, 100.0) == (200.0, 0.05, 100.0)
    plain = StepRules(SafetyConfig(timeout=0.5))
    assert plain.calibrate(2.5, 0.05, 100.0) == (2.5, 0.05, 100.0)
    with pytest.raises(ConfigError, match='range_scale'):
        StepRules(SafetyConfig(timeout=0.5), range_scale=-1.0)


def _late(r):
    late = r.t >= r.t[-1] - 50.0
    return r.d[late] - D0


def _run(config_dir, seed, sensor=None, pursuer=None):
    over = {'plant': {'seed': seed, **(sensor or {})}, 'pursuer': pursuer or {}}
    return simulate(scenario_from_file(config_dir / 'noisy_uwb.yaml', over))


@pytest.mark.parametrize('seed', range(3))
def test_a_calibrated_pursuer_holds_d0_where_an_uncalibrated_one_keeps_the_bias(config_dir,
                                                                                seed):
    biased = {'sensor.bias': BIAS, 'sensor.scale': SCALE}
    plain = _late(_run(config_dir, seed))
    raw = _late(_run(config_dir, seed, biased))
    told = _late(_run(config_dir, seed, biased, {'range_offset': BIAS, 'range_scale': SCALE}))
    # uncalibrated: the reading is held where the unbiased one was, so the error gains
    # (d0 - bias) / scale - d0 (-0.167 m; seen -0.141 to -0.155 against +0.008 to +0.023)
    kept = (D0 - BIAS) / SCALE - D0
    assert abs(raw.mean() - (plain.mean() + kept)) <= 0.02
    # calibrated: the readings are the unbiased ones with the noise / scale, same draws
    assert abs(told.mean() - plain.mean()) <= 0.01
    rms_plain, rms_told = (float(np.sqrt(np.mean(e ** 2))) for e in (plain, told))
    assert rms_told <= 1.1 * rms_plain
