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

"""N runs' channels sampled together against each run's own RangeChannel, bit for bit."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.world.sensor import (BLOCK, ErrorTrace, FaultConfig, RangeChannel,
                                              RangeSensorConfig, Stream, STREAMS)
from rangeguide_ros.core.world.sensor_batch import BatchChannel

TRACE = ErrorTrace((0.0, 0.7, 1.9, 3.0), (0.05, -0.02, math.nan, 0.12))
SENSORS = {
    'gaussian': RangeSensorConfig(rate_hz=20.0, noise_std=0.05),
    'dropouts': RangeSensorConfig(noise_std=0.02, dropout_probability=0.05,
                                  invalid_probability=0.03, outlier_probability=0.04,
                                  outlier_size=1.5, min_range=0.3, max_range=9.0),
    'heavy_nlos': RangeSensorConfig(noise_std=0.04, noise_dof=3.5, nlos_rate=0.8,
                                    nlos_bias=0.4, nlos_duration=0.5, bias=0.03, scale=1.01),
    'multipath': RangeSensorConfig(rate_hz=20.0, noise_std=0.035, correlated_std=0.05,
                                   correlation_length=0.7, spike_probability=0.02),
    'trace_time': RangeSensorConfig(noise_std=0.05, trace=TRACE),
    'trace_travel': RangeSensorConfig(trace=TRACE, trace_index='travel'),
}


@pytest.mark.parametrize('name', sorted(SENSORS))
def test_the_batch_channel_delivers_what_each_run_s_channel_delivers(name):
    sensor, faults = SENSORS[name], FaultConfig(burst_probability=0.01, burst_duration=0.3)
    rng = np.random.default_rng(len(name))
    n, steps = 12, 2 * BLOCK + 100            # across block boundaries
    seeds = [int(v) for v in rng.integers(0, 2 ** 31 - 1, n)]
    scalar = [RangeChannel(sensor, faults, seed=s) for s in seeds]
    batch = BatchChannel(sensor, faults, seeds)
    delivered_any = refused_any = False
    for k in range(steps):
        t = k / sensor.rate_hz
        d = rng.uniform(0.2, 10.0, n)
        travel = rng.uniform(-0.01, 0.1, n)
        z, delivered = batch.step(t, d, travel)
        for i, ch in enumerate(scalar):
            out = ch.step(t, float(d[i]), float(travel[i]))
            one = (len(out) == 1 and out[0][0] == t and math.isfinite(out[0][1])
                   and out[0][1] > 0.0)
            assert bool(delivered[i]) == one, (k, i, out)
            if one:
                assert z[i] == out[0][1], (k, i)
        delivered_any |= delivered.any()
        refused_any |= not delivered.all()
    assert delivered_any and refused_any        # both paths taken (silences at least)


def test_a_stream_in_blocks_is_the_stream_one_sample_at_a_time():
    for kind in STREAMS.values():
        one, many = Stream(7, kind, 3.5), Stream(7, kind, 3.5)
        rows = [one.draw() for _ in range(BLOCK + 5)]
        assert np.array_equal(np.array(rows), np.concatenate([many.take(3),
                                                              many.take(BLOCK + 2)]))


def test_the_batch_channel_refuses_faults_it_cannot_follow():
    with pytest.raises(ValueError, match='latency'):
        BatchChannel(RangeSensorConfig(), FaultConfig(latency=0.1), [0])
