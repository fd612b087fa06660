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

"""N pursuer plants advanced together are N scalar plants, bit for bit (#41)."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.kinematics import UnicycleLimits, UnicycleState
from rangeguide_ros.core.world.robot import ActuatorConfig, OdometryConfig, PursuerPlant
from rangeguide_ros.core.world.robot_batch import BatchPlant

LAG_01 = ActuatorConfig(speed_lag=0.1, turn_lag=0.1, max_accel=1.0, max_turn_accel=10.0)
LAG_02 = ActuatorConfig(speed_lag=0.2, turn_lag=0.2, max_accel=0.5, max_turn_accel=5.0)
NOISY = OdometryConfig(enabled=True, rate_hz=50.0, scale_error=0.03, gyro_bias=0.01,
                       speed_noise=0.005, turn_noise=0.01)
PLANTS = {
    'lag0.1 noisy odometry': (LAG_01, NOISY),
    'lag0.2 biased odometry': (LAG_02, OdometryConfig(
        enabled=True, rate_hz=50.0, scale_error=-0.05, gyro_bias=-0.02, speed_noise=0.01,
        turn_noise=0.02)),
    'lag0.1 no odometry': (LAG_01, OdometryConfig()),
    'rate bounds only': (ActuatorConfig(max_accel=0.3, max_turn_accel=2.0), NOISY),
    'ideal with odometry': (ActuatorConfig(), OdometryConfig(enabled=True, rate_hz=100.0)),
    'nan_pose after 3 s': (LAG_01, OdometryConfig(enabled=True, rate_hz=50.0, speed_noise=0.01,
                                                  fault='nan_pose', fault_at=3.0)),
    'stops after 2 s': (LAG_01, OdometryConfig(enabled=True, fault='stop', fault_at=2.0)),
    'an hour old after 1 s': (LAG_02, OdometryConfig(enabled=True, fault='hour_old',
                                                     fault_at=1.0)),
}


def _same(a, b):
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                          equal_nan=True)


@pytest.mark.parametrize('name', sorted(PLANTS))
@pytest.mark.parametrize('dt', [0.05, 0.02])
def test_n_plants_together_are_n_scalar_plants(name, dt):
    actuator, odometry = PLANTS[name]
    limits = UnicycleLimits(0.5, 1.0)
    rng = np.random.default_rng(int(dt * 1000) + len(name))
    n, steps = 7, 160 if dt == 0.05 else 400          # 8 s: past every fault's time
    starts = [UnicycleState(*rng.uniform(-5.0, 5.0, 2), rng.uniform(-math.pi, math.pi),
                            rng.uniform(0.0, 0.5)) for _ in range(n)]
    seeds = rng.integers(0, 1000, n).tolist()
    scalar = [PursuerPlant(s, limits, actuator, odometry, seed=k)
              for s, k in zip(starts, seeds)]
    batch = BatchPlant(starts, limits, actuator, odometry, seeds)
    first = [p.first_odometry(0.0) for p in scalar]
    got = batch.first_odometry(0.0)
    assert (got is None) == (first[0] is None)
    if got is not None:
        assert all(_same(getattr(got, f), [getattr(s, f) for s in first])
                   for f in ('x', 'y', 'theta', 'v', 'w'))
    samples = 0
    t = 0.0
    for _ in range(steps):
        # commands beyond the bounds too (saturated), some held, some jumping
        speed = rng.uniform(-0.2, 0.8, n)
        turn = rng.choice([-1.5, -1.0, 0.0, 0.3, 1.0, 1.5], n)
        want = [p.advance(t, dt, float(v), float(w)) for p, v, w in zip(scalar, speed, turn)]
        out = batch.advance(t, dt, speed, turn)
        assert len(out) == len(want[0]) and all(len(w) == len(out) for w in want)
        for j, sample in enumerate(out):
            assert all(sample.t == w[j].t for w in want)
            for f in ('x', 'y', 'theta', 'v', 'w'):
                assert _same(getattr(sample, f), [getattr(w[j], f) for w in want]), (t, f)
        samples += len(out)
        for f, arr in (('x', batch.x), ('y', batch.y), ('theta', batch.theta), ('v', batch.v)):
            assert _same(arr, [getattr(p.state, f) for p in scalar]), (t, f)
        assert _same(batch.turn_rate, [p.turn_rate for p in scalar]), t
        t += dt
    if odometry.enabled and odometry.fault != 'stop':
        assert samples >= steps * dt * odometry.rate_hz - 1       # every sample compared
    if not actuator.ideal:      # the drives lag: the speed is not the command's
        assert not np.allclose(batch.v, np.clip(speed, 0.0, 0.5))
