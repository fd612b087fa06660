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

"""Target models: bounds honoured, seeded randomness, the evasive target flees."""

import math

import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.kinematics import step, UnicycleLimits, UnicycleState
from rangeguide_ros.core.world.targets import make_target_model, TARGET_MODELS

LIMITS = UnicycleLimits(0.15, 0.5, 0.05)


def _drive(model, n=2000, dt=0.05, pursuer=UnicycleState(0.0, 0.0, 0.0)):
    s = UnicycleState(-5.0, 1.0, 0.0, 0.0)
    out = [s]
    for k in range(n):
        v, u = model.command(k * dt, s, pursuer)
        s = step(s, v, u, dt, LIMITS)
        out.append(s)
    return out


@pytest.mark.parametrize('name', sorted(TARGET_MODELS))
def test_every_model_stays_within_bounds(name):
    states = _drive(make_target_model(name, LIMITS, seed=5))
    dt = 0.05
    for a, b in zip(states, states[1:]):
        assert 0.0 <= b.v <= LIMITS.max_speed
        assert abs(b.v - a.v) <= LIMITS.max_accel * dt + 1e-12
        assert math.hypot(b.x - a.x, b.y - a.y) <= LIMITS.max_speed * dt + 1e-12
        turn = (b.theta - a.theta + math.pi) % (2 * math.pi) - math.pi
        assert abs(turn) <= LIMITS.max_turn_rate * dt + 1e-12


def test_random_model_is_seeded():
    a = _drive(make_target_model('random', LIMITS, seed=1), n=400)
    b = _drive(make_target_model('random', LIMITS, seed=1), n=400)
    c = _drive(make_target_model('random', LIMITS, seed=2), n=400)
    assert a == b and a != c


def test_evasive_target_moves_away_from_pursuer():
    states = _drive(make_target_model('evasive', LIMITS), n=1200)
    r = [math.hypot(s.x, s.y) for s in states]
    assert r[-1] > r[0] + 0.9 * LIMITS.max_speed * 40.0


def test_stationary_and_straight():
    assert make_target_model('stationary', LIMITS).command(0, None, None) == (0.0, 0.0)
    v, u = make_target_model('straight', LIMITS, speed_fraction=0.5).command(0, None, None)
    assert (v, u) == (pytest.approx(0.075), 0.0)


def test_unknown_model_or_setting_is_refused():
    with pytest.raises(UserError, match='unknown target model'):
        make_target_model('teleport', LIMITS)
    with pytest.raises(UserError, match='bad settings'):
        make_target_model('sinusoidal', LIMITS, speed=3)
    with pytest.raises(UserError, match='amplitude_fraction'):
        make_target_model('sinusoidal', LIMITS, amplitude_fraction=2.0)
