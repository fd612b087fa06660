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

"""Unicycle kinematics (1): exact arcs, saturation, acceleration limit."""

import math

import numpy as np
import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.kinematics import (step, step_arrays, UnicycleLimits, UnicycleState,
                                            wrap_angle)


def _euler(state, v_cmd, u_cmd, dt, limits, n=200000):
    """Independent reference: fine Euler integration of the saturated dynamics."""
    x, y, th, v = state.x, state.y, state.theta, state.v
    v_t = min(max(v_cmd, 0.0), limits.max_speed)
    u = min(max(u_cmd, -limits.max_turn_rate), limits.max_turn_rate)
    h = dt / n
    for _ in range(n):
        dv = v_t - v
        if math.isinf(limits.max_accel):
            v = v_t
        else:
            v += max(-limits.max_accel * h, min(limits.max_accel * h, dv))
        x += h * v * math.cos(th)
        y += h * v * math.sin(th)
        th += h * u
    return x, y, th, v


def test_full_circle_returns_to_start_exactly():
    limits = UnicycleLimits(0.5, 1.0)
    s = UnicycleState(1.0, 2.0, 0.3, 0.5)
    end = step(s, 0.5, 1.0, 2 * math.pi, limits)
    assert (end.x, end.y) == (pytest.approx(1.0, abs=1e-12), pytest.approx(2.0, abs=1e-12))
    assert end.theta == pytest.approx(0.3, abs=1e-12)


def test_quarter_circle_geometry():
    # radius v/u = 0.5 m, turning left from the origin heading +x: centre at (0, 0.5)
    end = step(UnicycleState(0, 0, 0, 0.5), 0.5, 1.0, math.pi / 2, UnicycleLimits(0.5, 1.0))
    assert (end.x, end.y, end.theta) == (pytest.approx(0.5), pytest.approx(0.5),
                                         pytest.approx(math.pi / 2))


def test_many_small_steps_equal_one_big_step():
    limits = UnicycleLimits(0.5, 1.0)
    s = UnicycleState(0, 0, 0, 0.5)
    big = step(s, 0.5, -0.7, 3.0, limits)
    small = s
    for _ in range(300):
        small = step(small, 0.5, -0.7, 0.01, limits)
    assert small.x == pytest.approx(big.x, abs=1e-10)
    assert small.y == pytest.approx(big.y, abs=1e-10)


@pytest.mark.parametrize('v0,v_cmd,u', [(0.0, 1.0, 0.8), (1.0, 0.2, -0.5), (0.3, 0.9, 0.0)])
def test_acceleration_ramp_matches_fine_euler(v0, v_cmd, u):
    limits = UnicycleLimits(1.0, 1.0, 0.4)
    s = UnicycleState(0.0, 0.0, 0.2, v0)
    exact = step(s, v_cmd, u, 2.5, limits)
    ref = _euler(s, v_cmd, u, 2.5, limits)
    assert exact.x == pytest.approx(ref[0], abs=2e-5)
    assert exact.y == pytest.approx(ref[1], abs=2e-5)
    assert exact.v == pytest.approx(ref[3], abs=1e-9)


def test_commands_are_saturated_to_bounds():
    limits = UnicycleLimits(0.15, 0.5, 0.1)
    s = UnicycleState(0, 0, 0, 0.0)
    end = step(s, 5.0, 10.0, 1.0, limits)
    assert end.v == pytest.approx(0.1)           # accel-limited
    assert end.theta == pytest.approx(0.5)       # turn-limited
    end = step(UnicycleState(0, 0, 0, 0.15), -3.0, -10.0, 10.0, limits)
    assert end.v == 0.0                          # never negative
    assert end.theta == pytest.approx(wrap_angle(-5.0))


def test_zero_accel_holds_speed_and_rejects_negative_dt():
    limits = UnicycleLimits(0.15, 0.5, 0.0)
    end = step(UnicycleState(0, 0, 0, 0.15), 0.0, 0.0, 2.0, limits)
    assert end.v == 0.15 and end.x == pytest.approx(0.3)
    with pytest.raises(ValueError):
        step(UnicycleState(0, 0, 0), 0.1, 0.0, -1.0, limits)


@pytest.mark.parametrize('kwargs', [{'max_speed': -1, 'max_turn_rate': 1},
                                    {'max_speed': 1, 'max_turn_rate': math.nan},
                                    {'max_speed': 1, 'max_turn_rate': 1, 'max_accel': -0.1}])
def test_limits_refuse_bad_bounds(kwargs):
    with pytest.raises(UserError):
        UnicycleLimits(**kwargs)


@pytest.mark.parametrize('limits', [UnicycleLimits(0.5, 1.0), UnicycleLimits(0.5, 1.0, 0.0),
                                    UnicycleLimits(0.15, 0.5, 0.01),
                                    UnicycleLimits(0.5, 1.0, 2.0)])   # ramps ending inside
@pytest.mark.parametrize('n', [300, 5])      # ramps as arrays, and one by one
def test_step_arrays_follows_the_same_arcs_as_step(limits, n):
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=n), rng.normal(size=n)
    th, v = rng.uniform(-3.0, 3.0, n), rng.uniform(0.0, 0.6, n)
    speed, turn = rng.uniform(-0.1, 0.7, n), rng.uniform(-2.0, 2.0, n)
    turn[:20:4] = 0.0                                # straight lines and tiny turns too
    turn[1:40:4] = 1e-7
    xs, ys, ths, vs = step_arrays(x, y, th, v, speed, turn, 0.37, limits)
    for i in range(n):     # bit for bit, ramps too (the batch's runs take its decisions)
        one = step(UnicycleState(x[i], y[i], th[i], v[i]), speed[i], turn[i], 0.37, limits)
        assert (one.x, one.y, one.theta, one.v) == (xs[i], ys[i], ths[i], vs[i]), i


@pytest.mark.parametrize('n', [20000, 5])      # as arrays, and one by one
def test_ramps_as_arrays_are_the_scalar_arcs_bit_for_bit(n):
    # a ramp's second integral by its series and by its closed form (22 % here), every
    # complex product and quotient as CPython forms it: a quotient by a reciprocal
    # instead, in the series alone, moves 1.2 % of these ends in the last bit
    from rangeguide_ros.core.kinematics import _arc, _ramps
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=n), rng.normal(size=n)
    th, v = rng.uniform(-3.0, 3.0, n), rng.uniform(0.0, 0.6, n)
    a = rng.choice([-2.0, -0.05, 0.01, 1.0], n) * rng.uniform(0.5, 1.5, n)
    u, t = rng.uniform(-2.0, 2.0, n), rng.uniform(0.0, 1.5, n)
    u[:n // 10] = 0.0
    xs, ys, ths = _ramps(x, y, th, v, a, u, t, np.ones(n, dtype=bool))
    for i in range(n):
        one = _arc(*(float(q[i]) for q in (x, y, th, v, a, u, t)))
        assert one == (xs[i], ys[i], ths[i]), i


@pytest.mark.parametrize('numpy_is_libm', [True, False])
def test_the_arrays_sines_are_maths_on_this_cpu_whichever_way(monkeypatch, numpy_is_libm):
    # the batch's arcs and adversaries take sin, cos and atan2 from core.elementwise:
    # numpy's where it rounds as the C library does (probed at import), else math's;
    # either way every value is math's, and so are the arcs (forced both ways here)
    from rangeguide_ros.core import elementwise
    if not elementwise.NUMPY_IS_LIBM and numpy_is_libm:
        pytest.skip('numpy rounds otherwise on this CPU: the probe chose math')
    monkeypatch.setattr(elementwise, 'NUMPY_IS_LIBM', numpy_is_libm)
    rng = np.random.default_rng(41)
    x, y = rng.uniform(-60.0, 60.0, 100_000), rng.uniform(-60.0, 60.0, 100_000)
    assert np.array_equal(elementwise.sin(x), [math.sin(v) for v in x.tolist()])
    assert np.array_equal(elementwise.cos(x), [math.cos(v) for v in x.tolist()])
    assert np.array_equal(elementwise.arctan2(y, x),
                          [math.atan2(a, b) for a, b in zip(y.tolist(), x.tolist())])
    limits = UnicycleLimits(0.5, 1.0)
    n = 200
    pose = [rng.uniform(-9, 9, n), rng.uniform(-9, 9, n), rng.uniform(-3, 3, n),
            rng.uniform(0, 0.5, n)]
    cmd_v, cmd_u = rng.uniform(0, 0.5, n), rng.uniform(-1, 1, n)
    out = step_arrays(*pose, cmd_v, cmd_u, 0.05, limits)
    for i in range(n):
        s = step(UnicycleState(*(float(p[i]) for p in pose)), float(cmd_v[i]),
                 float(cmd_u[i]), 0.05, limits)
        assert (s.x, s.y, s.theta, s.v) == tuple(float(o[i]) for o in out), i
