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

"""The safety rules (core/guidance/safety.py) on a scripted timeline, and REP 117 limits."""

import math

import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.core.estimation import make_estimator
from rangeguide_ros.core.guidance.controller import GuidanceController
from rangeguide_ros.core.guidance.law import GuidanceLaw
from rangeguide_ros.core.guidance.safety import SafetyConfig, SafetyMonitor

T = 0.5


def monitor(**kw):
    return SafetyMonitor(SafetyConfig(timeout=T, **kw), steady_now=0.0)


def test_nothing_is_unsafe_before_the_first_reading():
    m = monitor()
    assert m.verdict(steady_now=100.0, ros_now=100.0).reason == ''


def test_silence_on_the_steady_clock_is_unsafe_and_stale():
    m = monitor()
    m.reading(accepted=True, steady_now=1.0, ros_now=1.0)
    assert m.verdict(steady_now=1.0 + T, ros_now=1.0 + T).reason == ''
    v = m.verdict(steady_now=1.0 + T + 0.01, ros_now=1.0)
    assert 'no reading accepted' in v.reason and v.stale
    m.reading(accepted=True, steady_now=2.0, ros_now=2.0)
    assert m.verdict(steady_now=2.0, ros_now=2.0).reason == ''


def test_refused_readings_count_as_silence_and_say_why():
    m = monitor()
    m.reading(accepted=True, steady_now=1.0, ros_now=1.0)
    for k in range(20):
        m.reading(accepted=False, steady_now=1.0 + 0.05 * k, ros_now=1.0)
    v = m.verdict(steady_now=2.0, ros_now=2.0, refused='invalid 20')
    assert 'every reading refused: invalid 20' in v.reason


def test_sim_time_without_clock():
    m = monitor()
    m.set_clock(sim_time=True, ros_now=0.0, steady_now=0.0)
    m.reading(accepted=False, steady_now=0.1, ros_now=0.0, suspect=True)
    assert m.verdict(steady_now=0.4, ros_now=0.0).reason == ''
    assert 'no /clock' in m.verdict(steady_now=0.6, ros_now=0.0).reason


def test_a_paused_simulation_is_not_unsafe_but_a_frozen_clock_with_readings_is():
    m = monitor()
    m.set_clock(sim_time=True, ros_now=10.0, steady_now=1.0)
    m.reading(accepted=True, steady_now=1.0, ros_now=10.0)
    m.set_clock(sim_time=True, ros_now=10.02, steady_now=1.01)   # one lockstep step
    m.reading(accepted=False, steady_now=1.02, ros_now=10.02)     # one refused reading
    m.set_clock(sim_time=True, ros_now=10.02, steady_now=5.0)     # the run stalls 4 s
    assert m.verdict(steady_now=5.0, ros_now=10.02).reason == ''
    for k in range(3):                                            # readings keep coming
        m.reading(accepted=False, steady_now=5.0 + k * 0.05, ros_now=10.02)
    assert '/clock stands still' in m.verdict(steady_now=5.2, ros_now=10.02).reason


def test_sim_time_silence_is_measured_in_simulated_time_and_jumps_reanchor_it():
    m = monitor()
    m.set_clock(sim_time=True, ros_now=10.0, steady_now=0.0)
    m.reading(accepted=True, steady_now=0.0, ros_now=10.0)
    m.set_clock(sim_time=True, ros_now=10.6, steady_now=0.1)      # faster than real time
    assert 'simulated time' in m.verdict(steady_now=0.1, ros_now=10.6).reason
    m.jump(ros_now=-90.0 + 10.6, steady_now=0.1)
    assert m.clock_jumps == 1
    assert m.verdict(steady_now=0.1, ros_now=-90.0 + 10.6).reason == ''


def test_more_publishers_than_expected_is_untrusted_but_not_stale():
    m = monitor()
    m.reading(accepted=True, steady_now=0.0, ros_now=0.0)
    m.publishers = 2
    v = m.verdict(steady_now=0.1, ros_now=0.1)
    assert '2 publishers' in v.reason and not v.stale
    m2 = monitor(max_publishers=2)
    m2.publishers = 2
    m2.reading(accepted=True, steady_now=0.0, ros_now=0.0)
    assert m2.verdict(steady_now=0.1, ros_now=0.1).reason == ''


def test_a_suspect_stream_trips_and_stays_untrusted_until_a_clean_window():
    m = monitor()
    t = 0.0
    for k in range(40):                    # interleaved: every other reading refused
        m.reading(accepted=k % 2 == 0, steady_now=t, ros_now=t, suspect=k % 2 == 1)
        t += 0.025
    assert 'inconsistent' in m.verdict(steady_now=t, ros_now=t).reason
    for k in range(20):                    # clean again, but within the same window
        m.reading(accepted=True, steady_now=t, ros_now=t)
        t += 0.025
    assert 'inconsistent' in m.verdict(steady_now=t, ros_now=t).reason
    for k in range(30):
        m.reading(accepted=True, steady_now=t, ros_now=t)
        t += 0.025
    assert m.verdict(steady_now=t, ros_now=t).reason == ''


def test_occasional_outliers_do_not_trip_the_stream_rule():
    m = monitor()
    for k in range(200):                   # 5 % outliers
        m.reading(accepted=k % 20 != 0, steady_now=0.02 * k, ros_now=0.02 * k,
                  suspect=k % 20 == 0)
        assert m.verdict(steady_now=0.02 * k, ros_now=0.02 * k).reason == ''


@pytest.mark.parametrize('kw', [{'timeout': 0.0}, {'timeout': 1.0, 'max_publishers': 0},
                                {'timeout': 1.0, 'refuse_fraction': 1.5}])
def test_config_refuses_meaningless_limits(kw):
    with pytest.raises(UserError):
        SafetyConfig(**kw)


@pytest.mark.parametrize('low,high', [(math.nan, 100.0), (0.05, math.nan), (0.05, math.inf),
                                      (-1.0, 100.0), (5.0, 1.0)])
def test_rep_117_limits_that_are_not_finite_or_consistent_make_the_reading_invalid(low, high):
    c = GuidanceController(GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83), make_estimator('kalman_cv'))
    out = c.on_range(1.0, 3.4e38, min_range=low, max_range=high)
    assert not out.accepted and out.reason == 'invalid_limits'
    assert not c.estimator.initialized
