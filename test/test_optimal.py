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

"""The time-optimal lower bound: straight-line, turn-around and mirror cases."""

import math

import pytest
from rangeguide_ros.core.analysis.optimal import shortest_time_to_circle


def test_already_inside_the_circle_takes_no_time():
    assert shortest_time_to_circle(0.0, 0.0, 0.0, 1.0, 0.0, 2.0, 0.5, 1.0) == 0.0


def test_heading_straight_at_the_target_is_the_straight_distance():
    # 12 m away, d0 = 2 m, 0.5 m/s: 10 m of straight line
    t = shortest_time_to_circle(0.0, 0.0, 0.0, 12.0, 0.0, 2.0, 0.5, 1.0)
    assert t == pytest.approx(20.0, abs=1e-6)


def test_target_behind_costs_a_turn_and_is_bounded_both_ways():
    # turning radius 0.5 m: at least the straight distance, at most a half turn plus it
    t = shortest_time_to_circle(0.0, 0.0, 0.0, -12.0, 0.0, 2.0, 0.5, 1.0)
    assert 10.0 / 0.5 < t < (math.pi * 0.5 + 10.0 + 1.0) / 0.5
    # a tighter turn is never slower
    assert shortest_time_to_circle(0.0, 0.0, 0.0, -12.0, 0.0, 2.0, 0.5, 2.0) <= t


def test_mirror_image_takes_the_same_time():
    left = shortest_time_to_circle(0.0, 0.0, 0.3, 3.0, 7.0, 2.0, 0.5, 1.0)
    right = shortest_time_to_circle(0.0, 0.0, -0.3, 3.0, -7.0, 2.0, 0.5, 1.0)
    assert left == pytest.approx(right, abs=1e-3)
