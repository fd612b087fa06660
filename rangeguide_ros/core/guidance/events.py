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
What the pursuer's machine consumes and what it returns, and how a run records them.

Every input that can shape a command is one typed **event** with the times at
which the pursuer saw it (``ros_now``: its ROS clock, which is ``/clock`` in
simulated time; ``steady_now``: its steady clock), all in seconds:

* :class:`Start`: the machine was made (the silence is counted from here), with
  the parameter values it was made with;
* :class:`Readings`: one callback's range readings, oldest first (in real time a
  reading and the backlog that queued behind it; in simulated time one reading),
  each a :class:`Reading` with its own arrival times;
* :class:`Odometry`: one sample of the robot's own odometry;
* :class:`ClockJump`: the ROS clock jumped (or changed source) by ``delta``;
* :class:`ControlTick`: the fixed-rate control timer fired (``control_rate`` > 0);
* :class:`WatchdogTick`: the steady-clock safety check, with the publishers
  counted on the range topic when the machine asked for a count;
* :class:`Graph`: what the ROS graph shows of the pursuer's output (publishers on
  its ``cmd_vel``, nodes of its own name), sent when it changes;
* :class:`Reconfigure`: parameters changed at run time (the changed values);
* :class:`Lifecycle`: the managed node was activated or deactivated;
* :class:`Fault`: a callback raised (a bug: the robot stops);
* :class:`IncompatibleQos`: a range publisher offers QoS the subscription refuses;
* :class:`Exit`: the node ends (one stop).

The machine returns **actions**: :class:`Command` (what to send, and why) and
:class:`Log` (a :class:`Level` and a line).

**The recorded form** (topic ``guidance/events``, ``std_msgs/String``): one line
per event (a message holds one or more), a JSON array ``[n, kind, ...fields]``
with ``n`` the event's number from 0 (so a replay knows whether it has them all)
and floats written as
Python's ``repr`` writes them (they read back bit for bit; NaN and +-Infinity as
``NaN``, ``Infinity``, ``-Infinity``). :func:`encode` and :func:`decode` are the
one definition; ``docs/recording.md`` lists the fields.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
import json
from typing import Any, Mapping, Union

from .controller import ControlOutput

__all__ = ['Action', 'ClockJump', 'Command', 'ControlTick', 'Event', 'EventFormatError', 'Exit',
           'FORMAT', 'Fault', 'Graph', 'IncompatibleQos', 'Level', 'Lifecycle', 'Log', 'Odometry',
           'Reading', 'Readings', 'Reconfigure', 'Start', 'WatchdogTick', 'decode', 'encode']

FORMAT = 1       # the recorded form's version (the Start event carries it)


class Level(IntEnum):
    """How much a log line or a health verdict matters (the values of DiagnosticStatus)."""

    INFO = 0     # diagnostics OK
    WARN = 1
    ERROR = 2


@dataclass(frozen=True, slots=True)
class Reading:
    """One range reading as it arrived: stamp [s], value [m], REP 117 limits, variance [m^2]."""

    stamp: float
    value: float
    min_range: float | None     # None: no limits (an offline source)
    max_range: float | None
    variance: float
    frame_id: str
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class Readings:
    """One callback's readings, oldest first: all are judged, the newest answered."""

    readings: tuple[Reading, ...]
    sim_time: bool


@dataclass(frozen=True, slots=True)
class Start:
    """The machine was made at these times, with these parameter values (recorded once)."""

    ros_now: float
    steady_now: float
    params: Mapping[str, Any] = field(default_factory=dict, compare=False)


@dataclass(frozen=True, slots=True)
class Odometry:
    """One sample of the robot's own odometry (odom frame) as it arrived."""

    stamp: float
    x: float
    y: float
    yaw: float
    v: float
    w: float
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class ClockJump:
    """The ROS clock jumped by ``delta`` [s] (or changed source: ``delta`` 0)."""

    ros_now: float
    steady_now: float
    delta: float


@dataclass(frozen=True, slots=True)
class ControlTick:
    """The fixed-rate control timer fired."""

    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class WatchdogTick:
    """The steady-clock safety check; ``publishers`` counted on range (None: not counted)."""

    ros_now: float
    steady_now: float
    sim_time: bool
    publishers: int | None


@dataclass(frozen=True, slots=True)
class Reconfigure:
    """
    Parameters changed at run time: ``changed`` maps each changed name to its value.

    ``settings`` is the settings tree those values mean (built and checked by the
    caller, who refuses a change without one); it is not recorded: a replay builds
    it again from its own parameters and ``changed``.
    """

    changed: Mapping[str, Any]
    ros_now: float
    steady_now: float
    settings: Any = field(default=None, compare=False)


@dataclass(frozen=True, slots=True)
class Fault:
    """A callback raised ``kind`` (an exception class name) with ``text``."""

    callback: str
    kind: str
    text: str
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class IncompatibleQos:
    """A publisher on ``topic`` offers QoS the subscription refuses (``policy``: which)."""

    topic: str
    policy: str
    offered: str
    requested: str
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class Graph:
    """Publishers on the pursuer's ``cmd_vel`` and nodes of its name (itself included)."""

    cmd_vel_publishers: int
    same_name: int
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class Lifecycle:
    """A lifecycle transition of the managed pursuer: ``activate`` or ``deactivate``."""

    transition: str
    ros_now: float
    steady_now: float


@dataclass(frozen=True, slots=True)
class Exit:
    """The node ends."""

    ros_now: float
    steady_now: float


Event = Union[Start, Readings, Odometry, ClockJump, ControlTick, WatchdogTick, Reconfigure,
              Fault, IncompatibleQos, Graph, Lifecycle, Exit]


@dataclass(frozen=True, slots=True)
class Command:
    """
    A command to send: ``output`` (speed, turn rate and the beliefs behind them).

    ``stamp`` [s] is what it answers: the newest reading's stamp, or the ROS time of
    the tick, check, fault or exit that made it; ``why`` is ``reading``, ``tick``,
    ``watchdog``, ``fault`` or ``exit``.
    """

    output: ControlOutput
    stamp: float
    why: str


@dataclass(frozen=True, slots=True)
class Log:
    """A line for the node's log."""

    level: Level
    text: str


Action = Union[Command, Log]


class EventFormatError(ValueError):
    """A recorded event that is not of the documented form."""


_FIELDS: dict[str, tuple[type, tuple[str, ...]]] = {
    'start': (Start, ('ros_now', 'steady_now')),
    'odometry': (Odometry, ('stamp', 'x', 'y', 'yaw', 'v', 'w', 'ros_now', 'steady_now')),
    'clock_jump': (ClockJump, ('ros_now', 'steady_now', 'delta')),
    'control_tick': (ControlTick, ('ros_now', 'steady_now')),
    'watchdog': (WatchdogTick, ('ros_now', 'steady_now', 'sim_time', 'publishers')),
    'reconfigure': (Reconfigure, ('changed', 'ros_now', 'steady_now')),
    'fault': (Fault, ('callback', 'kind', 'text', 'ros_now', 'steady_now')),
    'incompatible_qos': (IncompatibleQos, ('topic', 'policy', 'offered', 'requested',
                                           'ros_now', 'steady_now')),
    'graph': (Graph, ('cmd_vel_publishers', 'same_name', 'ros_now', 'steady_now')),
    'lifecycle': (Lifecycle, ('transition', 'ros_now', 'steady_now')),
    'exit': (Exit, ('ros_now', 'steady_now')),
}
_KIND = {cls: kind for kind, (cls, _) in _FIELDS.items()}
_READING = ('stamp', 'value', 'min_range', 'max_range', 'variance', 'frame_id', 'ros_now',
            'steady_now')


def encode(n: int, event: Event) -> str:
    """Return event number ``n`` in its recorded form (one line of JSON)."""
    if isinstance(event, Readings):
        rows = [[getattr(r, f) for f in _READING] for r in event.readings]
        body: list[Any] = [n, 'readings', event.sim_time, rows]
    elif isinstance(event, Start):
        body = [n, 'start', FORMAT, event.ros_now, event.steady_now, dict(event.params)]
    elif isinstance(event, Reconfigure):
        body = [n, 'reconfigure', dict(event.changed), event.ros_now, event.steady_now]
    else:
        kind = _KIND[type(event)]
        body = [n, kind, *(getattr(event, f) for f in _FIELDS[kind][1])]
    return json.dumps(body, separators=(',', ':'))


def decode(text: str) -> tuple[int, Event]:
    """
    Return (number, event) of one recorded event.

    :raises EventFormatError: one line, for text that is not of the documented form.
    """
    try:
        body = json.loads(text)
        n, kind, *rest = body
        if not isinstance(n, int) or isinstance(n, bool):
            raise TypeError('the event number is not an integer')
        if kind == 'readings':
            sim_time, rows = rest
            readings = tuple(_reading(row) for row in rows)
            return n, Readings(readings, bool(sim_time))
        if kind == 'start':
            version, ros_now, steady_now, params = rest
            if version != FORMAT:
                raise ValueError(f'format {version!r}, this machine reads {FORMAT}')
            if not isinstance(params, dict):
                raise TypeError('start: params is not an object')
            return n, Start(_float(ros_now), _float(steady_now), params)
        cls, names = _FIELDS[kind]
        if len(rest) != len(names):
            raise ValueError(f'{kind} has {len(rest)} fields, not {len(names)}')
        values = dict(zip(names, rest))
        if kind == 'reconfigure' and not isinstance(values['changed'], dict):
            raise TypeError('reconfigure: changed is not an object')
        for name in ('ros_now', 'steady_now', 'delta', 'stamp', 'x', 'y', 'yaw', 'v', 'w'):
            if name in values:
                values[name] = _float(values[name])
        return n, cls(**values)
    except (ValueError, TypeError, KeyError) as err:
        raise EventFormatError(f'not a recorded pursuer event ({err}): {text[:80]!r}') from None


def _reading(row: Any) -> Reading:
    stamp, value, lo, hi, variance, frame_id, ros_now, steady_now = row
    if not isinstance(frame_id, str):
        raise TypeError(f'frame_id {frame_id!r} is not a string')
    return Reading(_float(stamp), _float(value), None if lo is None else _float(lo),
                   None if hi is None else _float(hi), _float(variance), frame_id,
                   _float(ros_now), _float(steady_now))


def _float(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f'{value!r} is not a number')
    return float(value)
