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
The pursuer as one machine over recorded events (#40), without ROS.

The recorded form reads back bit for bit; one event list gives the same commands,
stops and health through the machine's driver (what simulate runs) and through
``regress`` (a bag with the list); a change of gains makes the replay differ.
The node's side of the same list is test_pursuer_node.py's.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from rangeguide_ros.bag.run import RecordedRun
from rangeguide_ros.bag.storage import BagError
from rangeguide_ros.core.guidance.events import (ClockJump, ControlTick, decode,
                                                 encode, EventFormatError, Exit, Fault, Graph,
                                                 IncompatibleQos, Lifecycle, Odometry, Reading,
                                                 Readings, Reconfigure, Start, WatchdogTick)
from rangeguide_ros.core.guidance.machine import commands_of, PursuerMachine, replay_events
from rangeguide_ros.evaluation.regression import compare, replay, Replayable
from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
from rangeguide_ros.params.pursuer_config import convergence, PursuerSettings


def _all_kinds():
    nan, inf = math.nan, math.inf
    return [
        Start(1.5e9 + 0.1, 12.25, {'gamma': 0.3, 'estimator': 'kalman_turn', 'topics': ['a']}),
        Readings((Reading(1.0 / 3.0, 2.0000000000000004, 0.05, 100.0, 1e-4, 'uwb', 0.1, 0.2),
                  Reading(nan, -inf, None, None, nan, '', 1e300, 5e-324)), True),
        Odometry(1.0, 2.0, -3.0, math.pi, 0.5, -1e-17, 4.0, 5.0),
        ClockJump(10.0, 11.0, -0.85),
        ControlTick(0.1 + 0.2, 7.0),
        WatchdogTick(3.0, 4.0, False, None),
        WatchdogTick(3.0, 4.0, True, 2),
        Reconfigure({'gamma': 0.4, 'timeout_action': 'circle'}, 1.0, 2.0),
        Fault('range', 'ZeroDivisionError', 'division by zero', 1.0, 2.0),
        IncompatibleQos('/range', 'RELIABILITY', 'best effort', 'reliable', 1.0, 2.0),
        Graph(2, 1, 3.0, 4.0),
        Lifecycle('deactivate', 5.0, 6.0),
        Exit(9.0, 9.5),
    ]


def _same(a, b):
    """Compare events field by field, NaN equal to NaN, floats bit for bit."""
    assert type(a) is type(b)
    for name in a.__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, tuple):
            assert len(x) == len(y)
            for p, q in zip(x, y):
                _same(p, q)
        elif isinstance(x, float):
            assert np.float64(x).tobytes() == np.float64(y).tobytes(), (name, x, y)
        else:
            assert x == y, (name, x, y)


def test_every_event_reads_back_bit_for_bit():
    for n, event in enumerate(_all_kinds()):
        k, back = decode(encode(n, event))
        assert k == n
        _same(event, back)
        if isinstance(event, Start):
            assert back.params == event.params
    rng = np.random.default_rng(3)
    for n, x in enumerate(rng.standard_normal(200) * 10.0 ** rng.integers(-300, 300, 200)):
        _, back = decode(encode(n, ClockJump(float(x), -float(x), float(x) / 7.0)))
        assert (back.ros_now, back.delta) == (float(x), float(x) / 7.0)


@pytest.mark.parametrize('text', [
    '', 'null', '[]', '{"a": 1}', '[0]', '["0", "exit", 1.0, 2.0]', '[true, "exit", 1.0, 2.0]',
    '[0, "teleport", 1.0]', '[0, "exit", 1.0]', '[0, "exit", "now", 2.0]',
    '[0, "start", 2, 0.0, 0.0, {}]', '[0, "start", 1, 0.0, 0.0, []]',
    '[0, "readings", false, [[1.0, 2.0, 0.0, 1.0, 0.0, 7, 0.0, 0.0]]]',
    '[0, "readings", false, [[1.0, 2.0]]]', '[0, "reconfigure", [1], 0.0, 0.0]',
    '[0, "watchdog", 1.0, 2.0, false, null, 3]'])
def test_a_malformed_recorded_event_is_one_line(text):
    with pytest.raises(EventFormatError) as err:
        decode(text)
    assert '\n' not in str(err.value) and 'not a recorded pursuer event' in str(err.value)


def test_a_malformed_event_in_a_bag_is_a_bag_error():
    run = RecordedRun(Path('bad'), '/range', '/guidance/command',
                      events=[(0, encode(0, Start(0.0, 0.0))), (1, '[1, "exit"]')],
                      commands=[(0, 0.0, 0.0, 0.0)])
    with pytest.raises(BagError, match='bad: not a recorded pursuer event'):
        replay(run, Replayable.of_pursuer(resolve(PURSUER_PARAMS, {})))


PARAMS = resolve(PURSUER_PARAMS, {'range_timeout': 0.5})


def event_list(start):
    """
    Return a scripted run of every kind of event after ``start`` (times from its clocks).

    20 Hz ranges of a target on a slow sine, every fourth callback a backlog of three,
    odometry, a 1.5 s silence (the watchdog stops the robot), a run-time gamma change,
    a forward ROS clock jump, a control tick of a rate not set, a callback fault, the exit.
    """
    rng = np.random.default_rng(7)
    ros0, steady0 = start.ros_now, start.steady_now
    events, jump, k = [], 0.0, 0
    t = 0.0
    while t < 20.0:
        t = round(t + 0.05, 10)
        if 6.0 <= t < 7.5:                       # silence: only the watchdog runs
            events.append(WatchdogTick(ros0 + t + jump, steady0 + t, False, None))
            continue
        if abs(t - 10.0) < 1e-9:
            events.append(Reconfigure({'gamma': 0.45}, ros0 + t + jump, steady0 + t))
        if abs(t - 13.0) < 1e-9:
            jump = 3.0
            events.append(ClockJump(ros0 + t + jump, steady0 + t, jump))
        if abs(t - 15.0) < 1e-9:
            events.append(ControlTick(ros0 + t + jump, steady0 + t))
            events.append(Fault('range', 'ValueError', 'boom', ros0 + t + jump, steady0 + t))
        k += 1
        n = 3 if k % 4 == 0 else 1
        readings = tuple(
            Reading(ros0 + s + jump, 4.0 + 0.8 * math.sin(0.4 * s) + 0.01 * rng.standard_normal(),
                    0.05, 100.0, 0.0, '', ros0 + t + jump + 0.002, steady0 + t + 0.002)
            for s in (t - 0.05 * (n - 1 - i) / n for i in range(n)))
        events.append(Readings(readings, False))
        events.append(WatchdogTick(ros0 + t + jump + 0.01, steady0 + t + 0.01, False,
                                   1 if k % 5 == 0 else None))
        if k % 2 == 0:
            events.append(Odometry(ros0 + t + jump, 0.1 * t, 0.0, 0.02 * t, 0.5, 0.3,
                                   ros0 + t + jump, steady0 + t))
    events.append(Exit(ros0 + 20.5 + jump, steady0 + 20.5))
    return events


def drive(params, start, events):
    """Drive one machine as simulate does, each event in turn (a change over ``params``)."""
    machine = PursuerMachine(PursuerSettings.from_params(params), start, check=convergence)
    current = dict(params)
    fed = []
    for event in events:
        if isinstance(event, Reconfigure):
            current.update(event.changed)
            event = Reconfigure(event.changed, event.ros_now, event.steady_now,
                                PursuerSettings.from_params(current))
        fed.append(event)
    return machine, commands_of(replay_events(machine, fed))


def as_bag(start, events, commands):
    """Return a recorded run holding ``events`` and ``commands`` as guidance/command would."""
    return RecordedRun(Path('scripted'), '/range', '/guidance/command',
                       events=[(n, encode(n, e)) for n, e in enumerate([start, *events])],
                       commands=[(n, c.stamp, c.output.speed, c.output.turn_rate)
                                 for n, c in enumerate(commands)])


def test_one_event_list_gives_the_same_commands_stops_and_health_offline_and_in_regress():
    start = Start(1.79e9, 100.0, PARAMS)
    events = event_list(start)
    machine, commands = drive(PARAMS, start, events)
    why = [c.why for c in commands]
    assert why.count('watchdog') >= 2 and why.count('fault') == 1 and why[-1] == 'exit'
    assert 'tick' not in why                              # no control rate: a tick is silent
    assert machine.stale_dropped > 0 and machine.safety.clock_jumps == 1
    assert machine.step.timeouts >= 2                     # the silence and the fault
    assert machine.settings.decisions.law.gamma == 0.45
    run = as_bag(start, events, commands)
    replayed = replay(run, Replayable.of_pursuer(PARAMS))
    assert replayed.events and replayed.source == 'recorded events'
    assert [(s, o) for _, s, o in replayed.decisions] == [(c.stamp, c.output) for c in commands]
    result = compare(run, replayed)
    assert result.ok and result.compared == len(commands) and result.new == 0, result.as_dict()
    later = start.steady_now + 30.0
    assert replayed.machine.health(later) == machine.health(later)
    # another gain, the same events: the replay says so
    other = compare(run, replay(run, Replayable.of_pursuer({**PARAMS, 'gamma': 0.33})))
    assert not other.ok and other.first is not None
    assert 'the pursuer started with other values of gamma (0.3, here 0.33)' in other.notes[0]


def test_a_recording_missing_its_first_events_falls_back_and_says_so():
    start = Start(1.79e9, 100.0, PARAMS)
    events = event_list(start)
    _, commands = drive(PARAMS, start, events)
    run = as_bag(start, events, commands)
    run.events = run.events[5:]                 # the recorder heard them from #5 on
    run.ranges = [(round(r.steady_now * 1e9), r.stamp, r.value, r.min_range, r.max_range)
                  for e in events if isinstance(e, Readings) for r in e.readings]
    replayed = replay(run, Replayable.of_pursuer(PARAMS))
    assert not replayed.events and 'log times' in replayed.source
    assert replayed.notes == ["the recorded events begin at #5, not at the pursuer's start"]


def test_a_namespaced_pursuers_events_are_found_beside_its_range():
    from rangeguide_ros.bag.run import _events_topic
    string = 'std_msgs/msg/String'
    two = {'/r1/guidance/events': string, '/r2/guidance/events': string}
    assert _events_topic({'/guidance/events': string}, '/range') == {'/guidance/events'}
    assert _events_topic(two, '/r2/range') == {'/r2/guidance/events'}
    assert _events_topic(two, '/uwb') == set()              # two, none beside: none taken
    assert _events_topic({'/r1/guidance/events': string}, '/uwb') == {'/r1/guidance/events'}
    assert _events_topic({'/guidance/events': 'std_msgs/msg/Int32'}, '/range') == set()


def test_pairing_by_stamp_of_a_run_that_never_stepped_is_empty():
    # trio signalled before its first step: its exit report raised "cannot reshape
    # array of size 0" in pair_by_stamp (#43)
    from rangeguide_ros.core.stamps import pair_by_stamp
    keys, a, b = pair_by_stamp({}, {})
    assert keys == [] and a.shape == b.shape == (0, 0)
    keys, a, b = pair_by_stamp({1.0: (1.0, 2.0)}, {})
    assert keys == [] and a.shape == b.shape == (0, 2)
    keys, a, b = pair_by_stamp({1.0: (1.0, 2.0), 2.0: (3.0, 4.0)}, {2.0: (5.0, 6.0)})
    assert keys == [2.0] and a.tolist() == [[3.0, 4.0]] and b.tolist() == [[5.0, 6.0]]


def test_a_managed_run_replays_its_lifecycle_from_its_events():
    # autostart false: nothing until activated, one stop at deactivation, afresh after
    params = resolve(PURSUER_PARAMS, {'autostart': False, 'range_timeout': 5.0})
    events = [Start(0.0, 0.0, params)]
    for k in range(1, 301):
        t = k * 0.05
        if k == 100:
            events.append(Lifecycle('activate', t, t))
        if k == 200:
            events.append(Lifecycle('deactivate', t, t))
        events.append(Readings((Reading(t, 5.0 + 0.001 * k, 0.05, 100.0, 0.0, '', t, t),),
                               False))
        events.append(WatchdogTick(t, t, False, None))
    recorded = [decode(encode(n, e))[1] for n, e in enumerate(events)]
    runs = []
    for stream in (events, recorded):
        settings = PursuerSettings.from_params(stream[0].params)
        machine = PursuerMachine(settings, stream[0], check=convergence)
        runs.append(commands_of(replay_events(machine, stream[1:])))
    assert runs[0] == runs[1]
    why = [c.why for c in runs[0]]
    assert why.count('reading') == 100 and why[-1] == 'deactivate'      # k = 100-199 only
    assert all(c.stamp >= 5.0 for c in runs[0]) and runs[0][-1].output.speed == 0.0
