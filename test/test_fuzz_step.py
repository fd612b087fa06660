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
The core pursuer step under fuzzed input (#29): no exception, no command out of bounds.

It never raises and never commands a non-finite or out-of-bound turn; kalman_turn's
covariance stays symmetric positive definite after every input.

Seeded numpy draws (fixed seeds and counts, so CI repeats them): readings with NaN,
+-inf, zero, negative and huge values, REP 117 limits of every kind, stamps that go
back and forth by 1e-9 s to years, NaN stamps, odometry with NaN, inf and absurd rates,
clock jumps and watchdog checks in between.
"""

import math
import os

import numpy as np
import pytest
from rangeguide_ros.core.guidance.step import PursuerStep
from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
from rangeguide_ros.params.pursuer_config import PursuerConfig, step_rules_of

WEIRD = [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, 1e-300, 5e-324]


def _draw(rng, scale):
    """Return a value: mostly plausible, sometimes absurd."""
    u = rng.random()
    if u < 0.05:
        return WEIRD[rng.integers(len(WEIRD))]
    return float(scale * rng.standard_normal())


def _fuzz(seed, n, params):
    rng = np.random.default_rng(seed)
    p = resolve(PURSUER_PARAMS, params)
    step = PursuerStep(PursuerConfig.from_params(p), step_rules_of(p), 0.0)
    law = step.controller.law
    stamp, now = 100.0, 1e4
    outs = 0
    for k in range(n):
        u = rng.random()
        gap = 10.0 ** rng.uniform(-9, 8) * (1 if rng.random() < 0.9 else -1)
        stamp = stamp + (0.05 if u < 0.7 else gap)
        if rng.random() < 0.01:
            stamp = math.nan if rng.random() < 0.5 else 0.0
        now += 0.05 if u < 0.9 else abs(gap)
        r = rng.random()
        if r < 0.80:
            out = step.reading(stamp, 3.0 + _draw(rng, 0.5), variance=abs(_draw(rng, 0.01)),
                               min_range=0.05 if rng.random() < 0.95 else _draw(rng, 1.0),
                               max_range=100.0 if rng.random() < 0.95 else _draw(rng, 50.0),
                               ros_now=now, steady_now=now)
        elif r < 0.92:
            step.odometry(stamp + _draw(rng, 0.1), _draw(rng, 5), _draw(rng, 5),
                          _draw(rng, 3), 0.5 + _draw(rng, 0.2), _draw(rng, 1.0))
            out = None
        elif r < 0.99:
            out = step.watchdog(ros_now=now, steady_now=now)
        else:
            step.clock_jump(ros_now=now, steady_now=now)
            out = None
        step.take_events()
        if out is not None:
            outs += 1
            assert math.isfinite(out.turn_rate) and math.isfinite(out.speed), (k, out)
            assert abs(out.turn_rate) <= law.max_turn_rate and 0.0 <= out.speed <= law.speed
        est = step.controller.estimator
        cov = getattr(est, '_p', None)
        if est.initialized and isinstance(cov, np.ndarray):       # kalman_turn
            cov = cov[:4, :4]
            assert np.allclose(cov, cov.T) and np.all(np.isfinite(cov)), k
            assert np.linalg.eigvalsh(0.5 * (cov + cov.T)).min() > -1e-9, k
    return outs


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(2))
@pytest.mark.parametrize('params', [{}, {'turn.actuator_lag': 0.2},
                                    {'estimator': 'kalman_cv'},
                                    {'range_noise_from_variance': True, 'control_rate': 20.0,
                                     'range_offset': 0.3, 'range_scale': 1.05}],
                         ids=['default', 'lagged', 'kalman_cv', 'variance_calibrated'])
def test_the_step_never_raises_and_never_commands_beyond_its_bounds(seed, params):
    # 100 000 readings in all; RANGEGUIDE_FUZZ_SCALE=10 runs 1 000 000 (docs/testing.md)
    n = 12_500 * int(os.environ.get('RANGEGUIDE_FUZZ_SCALE', '1'))
    assert _fuzz(seed, n, params) > 0.4 * n
