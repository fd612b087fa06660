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

"""The pursuer's step in core: the rules the node, the simulator and regress share."""

import math

import pytest
from rangeguide_ros.core.guidance.events import Level
from rangeguide_ros.core.guidance.safety import SafetyConfig
from rangeguide_ros.core.guidance.step import PursuerStep, StepRules
from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
from rangeguide_ros.params.pursuer_config import PursuerConfig, step_rules_of


def _step(**params):
    p = resolve(PURSUER_PARAMS, params)
    return PursuerStep(PursuerConfig.from_params(p), step_rules_of(p), 0.0)


def _follow(step, t0, n, *, d=3.0, rate=20.0, clock=None):
    """Feed n readings from stamp t0; the node's clock is the stamp (or clock + offset)."""
    outs = []
    for k in range(n):
        t = t0 + k / rate
        now = t if clock is None else clock + k / rate
        outs.append(step.reading(t, d + 0.01 * math.sin(k), ros_now=now, steady_now=now))
    return outs


@pytest.mark.parametrize('step_by', [1.7e9, -1.9e9, 3600.0, -3600.0, 86400.0 * 365 * 56])
def test_a_sender_clock_step_restarts_the_estimator_and_it_follows_on(step_by):
    # a board stamping since boot (100 s + t) that resynchronises to wall time, or back
    step = _step(estimator='kalman_turn')
    before = _follow(step, 2e9 if step_by < 0 else 100.0, 40, clock=3e9)
    assert all(o.accepted for o in before)
    start = (2e9 if step_by < 0 else 100.0) + 2.0 + step_by
    after = _follow(step, start, 40, clock=3e9 + 2.0)
    assert step.clock_steps == 1
    assert all(o.accepted and math.isfinite(o.turn_rate) for o in after)
    assert step.controller.estimator.last_time == pytest.approx(start + 39 / 20.0)
    assert not step.timed_out                  # one step is no spoofer
    assert step.take_events()[0][0] == Level.WARN


def test_a_stale_estimate_restarts_at_the_reading_after_a_silence():
    # decided at the reading: the same recording gives the same commands whether or not
    # a watchdog ran during the silence
    step = _step(estimator='kalman_turn', range_timeout=0.5)
    _follow(step, 10.0, 40, d=3.0)
    gap = step.reading(10.0 + 39 / 20 + 0.8, 3.5, ros_now=100.0, steady_now=100.0)
    est = step.controller.estimator
    assert gap.accepted and est.estimate().d == 3.5 and est.estimate().d_dot == 0.0
    assert step.clock_steps == 0


@pytest.mark.parametrize('jump', [0.6, 0.95, -3.0, -40.0])
def test_a_clock_jump_heard_before_or_after_the_first_reading_on_it_commands_the_same(jump):
    # the ROS clock (/clock) and the range are two topics: the first reading on the new
    # clock may come before the jump callback. Both orders must give the same commands
    # (forward jumps up to max_future: a reading further ahead is refused as future)
    runs = []
    for heard_first in (True, False):
        step = _step(estimator='kalman_turn', range_timeout=0.5)
        _follow(step, 10.0, 60)
        new = 10.0 + 59 / 20.0 + 1 / 20.0 + jump          # the next step, on the new clock
        before = 10.0 + 59 / 20.0                           # the node's clock before it
        if heard_first:
            step.clock_jump(ros_now=new, steady_now=20.0)
            first = step.reading(new, 3.2, ros_now=new, steady_now=20.0)
        else:
            first = step.reading(new, 3.2, ros_now=before, steady_now=20.0)
            step.clock_jump(ros_now=new, steady_now=20.0)
        rest = [step.reading(new + k / 20.0, 3.2 - 0.01 * k, ros_now=new + k / 20.0,
                             steady_now=20.0 + k / 20.0) for k in range(1, 40)]
        runs.append([(o.speed, o.turn_rate, o.d_hat, o.d_dot_hat) for o in [first] + rest])
        assert step.safety.clock_jumps == 1 and not step.timed_out
    assert runs[0] == runs[1]


def test_a_clock_jump_long_after_the_last_restart_forgets_the_estimate():
    step = _step(estimator='kalman_turn', range_timeout=0.5)
    _follow(step, 10.0, 60)
    step.clock_jump(ros_now=10.0 + 3.0 + 0.3, steady_now=20.0)   # within timeout, but
    assert not step.controller.estimator.initialized             # no restart to match


def test_an_exact_duplicate_is_refused_but_not_suspect():
    step = _step(range_timeout=5.0)
    for k in range(40):
        t = 1.0 + k / 20
        step.reading(t, 3.0, ros_now=t, steady_now=t)
        step.reading(t, 3.0, ros_now=t, steady_now=t)      # delivered twice
    assert step.controller.rejected['duplicate'] == 40
    assert not step.timed_out


def test_a_refused_reading_never_changes_the_noise():
    # one NaN reading carrying variance 1e12 used to freeze the estimate (#29)
    step = _step(range_noise_from_variance=True, range_noise_std=0.05)
    _follow(step, 1.0, 20)
    step.reading(2.0, math.nan, variance=1e12, ros_now=2.0, steady_now=2.0)
    assert step.noise_std == 0.05 and step.controller.gate.noise_std == 0.05
    step.reading(2.05, 3.0, variance=0.01, ros_now=2.05, steady_now=2.05)   # accepted: taken
    assert step.noise_std == pytest.approx(0.1) and step.variance_std == pytest.approx(0.1)
    assert step.controller.gate.noise_std == pytest.approx(0.1)
    step.reading(2.1, 30.0, variance=1.0, ros_now=2.1, steady_now=2.1)      # an outlier
    assert step.controller.last.reason == 'outlier' and step.noise_std == pytest.approx(0.1)


def test_configure_keeps_the_estimate_for_the_noise_and_restarts_for_a_setting():
    p = resolve(PURSUER_PARAMS, {})
    step = PursuerStep(PursuerConfig.from_params(p), step_rules_of(p), 0.0)
    _follow(step, 1.0, 20)
    est = step.controller.estimator
    assert not step.configure(PursuerConfig.from_params({**p, 'range_noise_std': 0.2}),
                              step_rules_of(p))
    assert step.controller.estimator is est and est.initialized and step.noise_std == 0.2
    assert step.configure(PursuerConfig.from_params({**p, 'turn.accel_noise': 0.5}),
                          step_rules_of(p))
    assert not step.controller.estimator.initialized


def test_the_watchdog_stops_on_silence_and_the_next_reading_resumes():
    step = _step(range_timeout=0.3)
    _follow(step, 1.0, 10)
    t = 1.45
    assert step.watchdog(ros_now=t + 0.1, steady_now=t + 0.1) is None
    stop = step.watchdog(ros_now=t + 0.4, steady_now=t + 0.4)
    assert stop is not None and (stop.speed, stop.turn_rate) == (0.0, 0.0)
    assert step.timed_out and step.timeouts == 1
    out = step.reading(t + 0.5, 3.0, ros_now=t + 0.5, steady_now=t + 0.5)
    assert out.accepted and out.speed == 0.5 and not step.timed_out


def test_rules_refuse_an_unknown_timeout_action():
    from rangeguide_ros.core.errors import ConfigError
    with pytest.raises(ConfigError, match='timeout_action'):
        StepRules(SafetyConfig(timeout=0.5), timeout_action='drive')
