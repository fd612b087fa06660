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
Hostile round two (#43) on the machine, without ROS: what a robot can do to it.

A storm of parameter sets or of refused odometry after the range died cannot hold
the stop back (the watchdog's timer starved: no watchdog event at all); every
per-event warning is one line per cause and window, then a count; the paper's
conditions are warned once per distinct failure, however often two settings
alternate; and odometry that stops or is refused hands the pursuer back to its
own commands (the simulator's odometry faults).
"""

from dataclasses import replace

import numpy as np
import pytest
from rangeguide_ros.core.guidance.events import (ClockJump, Command, Graph, Level, Log,
                                                 Odometry, Reading, Readings, Reconfigure,
                                                 Start, WatchdogTick)
from rangeguide_ros.core.guidance.log_limit import cause_of, LogLimiter, WINDOW
from rangeguide_ros.core.guidance.machine import GRAPH_CONFIRM, OVERDUE, PursuerMachine
from rangeguide_ros.core.world.robot import ODOMETRY_FAULTS
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
from rangeguide_ros.params.pursuer_config import convergence, PursuerSettings
from rangeguide_ros.params.scenario import scenario_from_file

TIMEOUT = 0.5


def _params(**changes):
    return resolve(PURSUER_PARAMS, {'range_timeout': TIMEOUT, 'gamma': 0.3, **changes})


def _machine(**changes):
    settings = PursuerSettings.from_params(_params(**changes))
    return PursuerMachine(settings, Start(0.0, 0.0), check=convergence)


def _tracked(machine, seconds=3.0, rate=50.0):
    """Feed readings (and the watchdog) for ``seconds``; return the last reading's time."""
    t = 0.0
    for k in range(1, int(seconds * rate) + 1):
        t = k / rate
        machine.handle(Readings((Reading(t, 5.0, 0.05, 100.0, 0.0, '', t, t),), False))
        machine.handle(WatchdogTick(t, t, False, None))
    return t


def _first_stop(actions):
    return next((a for a in actions if isinstance(a, Command) and a.output.speed == 0.0), None)


@pytest.mark.parametrize('storm', ['parameters', 'refused odometry'])
def test_a_storm_after_the_range_died_cannot_hold_the_stop_back(storm):
    machine = _machine(timeout_action='stop')
    last = _tracked(machine)
    period = 1.0 / 300.0 if storm == 'parameters' else 1e-3
    stop_at, t, k, logs = None, last, 0, []
    while t < last + 5.0:
        k += 1
        t = last + k * period
        if storm == 'parameters':     # valid values, alternating: no watchdog tick gets in
            gamma = 0.3 + 0.001 * (k % 2)
            event = Reconfigure({'gamma': gamma}, t, t, settings=PursuerSettings.from_params(
                _params(gamma=gamma, timeout_action='stop')))
        else:                          # stamped an hour ahead: every sample refused
            event = Odometry(t + 3600.0, 0.0, 0.0, 0.0, 0.3, 0.0, t, t)
        actions = machine.handle(event)
        logs += [a for a in actions if isinstance(a, Log)]
        if stop_at is None and _first_stop(actions) is not None:
            stop_at = t
    assert stop_at is not None, 'no stop while the storm went on'
    assert stop_at - last <= TIMEOUT + OVERDUE + 2 * period
    assert machine.overdue_checks >= 1
    # 5 s of storm: one line per cause and window (the stop's own, the parameters', ...)
    assert len(logs) <= 8, [a.text for a in logs]


def test_two_alternating_settings_warn_of_their_conditions_once_each():
    machine = _machine(gamma=0.3)
    warned = []
    for k in range(400):
        gamma = 0.3 + 0.001 * (k % 2)
        actions = machine.handle(Reconfigure({'gamma': gamma}, 1.0 + k * WINDOW, 1.0 + k * WINDOW,
                                             settings=PursuerSettings.from_params(
                                                 _params(gamma=gamma))))
        warned += [a for a in actions if isinstance(a, Log) and 'convergence' in a.text]
    assert len(warned) == 2        # each failure set once, though every window lets one out


def test_a_clock_jump_flood_is_one_line_then_a_count():
    machine = _machine()
    logs = []
    for k in range(103):               # two /clock sources 5 s apart: a jump every 40 ms
        t = k * 0.04
        logs += machine.handle(ClockJump(t, t, 5.0 if k % 2 else -5.0))
    logs += machine.handle(WatchdogTick(WINDOW + 1.0, WINDOW + 1.0, False, None))
    jumps = [a for a in logs if isinstance(a, Log) and 'clock jumped' in a.text]
    assert len(jumps) == 2
    assert jumps[0].level == Level.WARN and '(x102 more in the last' in jumps[1].text
    assert machine.safety.clock_jumps == 103      # every one still counts


def test_the_limiter_keys_a_line_by_its_words_not_its_numbers():
    assert cause_of('jumped by +5.000 s (3 so far)') == cause_of('jumped by -4.25 s (4 so far)')
    assert cause_of('odometry invalid') != cause_of('odometry absurd')
    limiter = LogLimiter(window=10.0)
    said, counts = [], []
    for k in range(40):                 # a line every 0.5 s; the machine asks due() first
        counts += limiter.due(k * 0.5)
        said.append(limiter.admit(1, f'late by {k} s', k * 0.5))
    assert said == [True] + [False] * 39
    assert counts == [(1, 'late by 19 s (x19 more in the last 10 s)')]
    assert limiter.suppressed == 39
    assert limiter.admit(1, 'another cause', 10.5)


@pytest.fixture(scope='module')
def odometry_runs(config_dir):
    """|d - d0| RMS after 30 s of noisy_uwb with odometry: healthy, never, each fault at 20 s."""
    base = scenario_from_file(config_dir / 'noisy_uwb.yaml')
    base = replace(base, duration=90.0, odometry=replace(base.odometry, enabled=True))

    def rms(scenario):
        r = simulate(scenario)
        late = r.t > 30.0
        return float(np.sqrt(np.mean((r.d[late] - scenario.law.d0) ** 2)))

    runs = {'never': rms(replace(base, odometry=replace(base.odometry, enabled=False)))}
    for fault in ODOMETRY_FAULTS[1:]:
        runs[fault] = rms(replace(base, odometry=replace(base.odometry, fault=fault,
                                                         fault_at=20.0)))
    return runs


@pytest.mark.parametrize('fault', ODOMETRY_FAULTS[1:])
def test_odometry_that_stops_or_is_refused_falls_back_to_the_commands(odometry_runs, fault):
    # held, the last measured turn rate steered the estimate 1.42x off on this run (#43)
    assert odometry_runs[fault] <= 1.1 * odometry_runs['never'], odometry_runs


def test_the_papers_verdict_is_shown_in_health_but_holds_no_warn_level():
    # robot.yaml fails (5) for ever: /diagnostics stayed WARN, "fine" and "degraded" alike (#42)
    machine = _machine()
    assert not machine.theory.holds
    _tracked(machine, seconds=1.0)
    health = machine.health(1.0)
    assert health.level == Level.INFO and "the paper's conditions fail" in health.message
    assert health.values['conditions'].endswith(' fail')


def test_a_second_pursuer_is_reported_once_it_has_lasted_not_a_ghost_of_one():
    machine = _machine(range_timeout=60.0)
    last = _tracked(machine, seconds=1.0)
    logs = machine.handle(Graph(2, 2, last, last))        # a node that just ended, or not
    ghost = machine.handle(Graph(1, 1, last + 0.5, last + 0.5))   # gone: a ghost
    assert not [a for a in logs + ghost if isinstance(a, Log)]
    assert machine.health(last + 1.0).level == Level.INFO
    logs = machine.handle(Graph(2, 2, last + 1.0, last + 1.0))
    t, said = last + 1.0, []
    while t < last + 1.0 + GRAPH_CONFIRM + 1.0:
        t += 0.05
        said += [a for a in machine.handle(WatchdogTick(t, t, False, None)) if isinstance(a, Log)]
    assert [a.level for a in said if 'nodes named' in a.text] == [Level.ERROR]   # once
    health = machine.health(t)
    assert health.level == Level.ERROR and '2 publishers on its cmd_vel' in health.message
    machine.handle(Graph(1, 1, t, t))
    assert machine.health(t).level == Level.INFO


def test_the_conditions_are_checked_once_per_distinct_setting(monkeypatch):
    # #43: every set re-ran the check; now once per distinct bounds
    from rangeguide_ros.params import pursuer_config
    calls = []
    real = pursuer_config.check
    monkeypatch.setattr(pursuer_config, 'check', lambda b: calls.append(b) or real(b))
    pursuer_config._checked.cache_clear()
    machine = _machine(gamma=0.3)
    for k in range(200):
        gamma = 0.3 + 0.001 * (k % 2)
        machine.handle(Reconfigure({'gamma': gamma}, 1.0 + k, 1.0 + k,
                                   settings=PursuerSettings.from_params(_params(gamma=gamma))))
    assert len(calls) == 2 and machine.theory.bounds.gamma == pytest.approx(0.301)
    pursuer_config._checked.cache_clear()
