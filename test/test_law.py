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

"""The guidance law (2)-(3): chi, sigma, the sign law and its boundary layer."""

import math

import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.guidance.law import chi, GuidanceLaw, sliding_variable, turn_rate_command


def test_chi_is_linear_inside_band_and_saturates_at_v_star():
    gamma, delta = 0.3, 0.83
    assert chi(0.5, gamma, delta) == pytest.approx(0.15)
    assert chi(-0.5, gamma, delta) == pytest.approx(-0.15)
    assert chi(10.0, gamma, delta) == pytest.approx(gamma * delta)
    assert chi(-10.0, gamma, delta) == pytest.approx(-gamma * delta)
    # continuous at the band edges
    for edge in (delta, -delta):
        assert chi(edge * (1 + 1e-12), gamma, delta) == pytest.approx(chi(edge, gamma, delta))


def test_sigma_and_sign_law():
    law = GuidanceLaw(d0=2.0, speed=0.5, max_turn_rate=1.0, gamma=0.3, delta=0.83)
    assert law.v_star == pytest.approx(0.249)
    assert law.turning_radius == pytest.approx(0.5)
    # far away and closing at v_star: on the sliding surface
    assert law.sigma(12.0, -0.249) == pytest.approx(0.0)
    assert law.command(12.0, 0.0) == (pytest.approx(0.249), 1.0)
    assert law.command(2.0, -0.1) == (pytest.approx(-0.1), -1.0)
    assert sliding_variable(2.3, 0.01, 2.0, 0.3, 0.83) == pytest.approx(0.01 + 0.09)
    assert turn_rate_command(0.0, 1.0) == 0.0


def test_boundary_layer_saturates_sigma_over_phi():
    assert turn_rate_command(0.05, 2.0, boundary_layer=0.1) == pytest.approx(1.0)
    assert turn_rate_command(-0.5, 2.0, boundary_layer=0.1) == pytest.approx(-2.0)
    law = GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83, boundary_layer=0.2)
    assert law.command(2.0, 0.1)[1] == pytest.approx(0.5)


@pytest.mark.parametrize('field', ['d0', 'speed', 'max_turn_rate', 'gamma', 'delta'])
@pytest.mark.parametrize('bad', [0.0, -1.0, math.nan, math.inf])
def test_law_refuses_meaningless_values(field, bad):
    kwargs = {'d0': 2.0, 'speed': 0.5, 'max_turn_rate': 1.0, 'gamma': 0.3, 'delta': 0.83}
    kwargs[field] = bad
    with pytest.raises(UserError, match=field):
        GuidanceLaw(**kwargs)


def test_law_refuses_negative_boundary_layer():
    with pytest.raises(UserError, match='boundary_layer'):
        GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83, boundary_layer=-0.1)
