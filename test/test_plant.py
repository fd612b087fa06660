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

"""The pursuer robot (core/world/robot.py): lagging drives, bounded rates, drifting odometry."""

import math

import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.kinematics import step, UnicycleLimits, UnicycleState
from rangeguide_ros.core.world.robot import ActuatorConfig, OdometryConfig, PursuerPlant

LIM = UnicycleLimits(0.5, 1.0)
START = UnicycleState(0.0, 0.0, 0.0, 0.5)


def test_the_ideal_body_is_one_exact_step():
    body = PursuerPlant(START, LIM)
    assert body.advance(0.0, 0.1, 0.5, 1.0) == []
    assert body.state == step(START, 0.5, 1.0, 0.1, LIM) and body.turn_rate == 1.0


def test_the_turn_rate_follows_a_first_order_lag():
    body = PursuerPlant(START, LIM, ActuatorConfig(turn_lag=0.2))
    body.advance(0.0, 0.2, 0.5, 1.0)                 # one time constant
    assert body.turn_rate == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    body.advance(0.2, 2.0, 0.5, 1.0)
    assert body.turn_rate == pytest.approx(1.0, abs=1e-4)


def test_rates_of_change_are_bounded():
    body = PursuerPlant(UnicycleState(0.0, 0.0, 0.0, 0.0), LIM,
                        ActuatorConfig(max_accel=0.5, max_turn_accel=2.0))
    body.advance(0.0, 0.2, 0.5, -1.0)
    assert body.state.v == pytest.approx(0.1) and body.turn_rate == pytest.approx(-0.4)


def test_odometry_drifts_as_configured_in_its_own_frame():
    odom = OdometryConfig(enabled=True, rate_hz=50.0, scale_error=0.03, gyro_bias=0.01)
    start = UnicycleState(5.0, -2.0, 1.0, 0.5)
    body = PursuerPlant(start, LIM, odometry=odom)
    first = body.first_odometry(0.0)
    assert (first.x, first.y, first.theta) == (0.0, 0.0, 0.0)     # REP 105: origin at start
    samples = body.advance(0.0, 10.0, 0.5, 0.0)                    # straight ahead for 10 s
    assert len(samples) == 500 and samples[-1].t == pytest.approx(10.0)
    last = samples[-1]
    assert last.theta == pytest.approx(0.1, rel=1e-6)              # 0.01 rad/s for 10 s
    assert math.hypot(last.x, last.y) == pytest.approx(5.0 * 1.03, rel=1e-3)
    assert last.v == pytest.approx(0.515) and last.w == pytest.approx(0.01)
    # the true body went straight: its heading is the start's
    assert body.state.theta == pytest.approx(1.0) and body.turn_rate == 0.0


def test_bad_settings_are_one_line_errors():
    for bad in ({'turn_lag': -1.0}, {'max_turn_accel': 0.0}, {'substep': 0.0}):
        with pytest.raises(UserError):
            ActuatorConfig(**bad)
    for bad in ({'scale_error': 0.6}, {'rate_hz': 0.0}, {'turn_noise': -1.0}):
        with pytest.raises(UserError):
            OdometryConfig(**bad)
