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
A recorded run: the one reader of bags that ``plot``, ``metrics``, ``refbags`` and ``regress`` use.

:func:`read_run` reads any rosbag2 directory, MCAP (through the hardened reader of
:mod:`~rangeguide_ros.bag.storage`, also a lone ``.mcap`` file or a bag without
``metadata.yaml``) or sqlite3 (rosbags' reader), written by any tool, into one
:class:`RecordedRun`: the range stream with log times and CDR bytes (a live replay
sends them again), the recorded commands (``guidance/command`` as ``TwistStamped``
or ``cmd_vel`` as ``Twist``), the pursuer's own odometry, both robots' poses paired
by stamp (the ground-truth range), the pursuer's beliefs and the plant's true range
rate. The topics it looks for are :data:`TOPICS`; a topic chosen by the caller must
exist and have the right type, one left to the reader is found by type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterator, Sequence

import numpy as np

from .storage import (BagError, check_msgtype, deserialize, followed, read_bag, read_metadata,
                      read_topics)
from ..core.kinematics import yaw_of
from ..core.metrics import compute_metrics, Metrics
from ..core.stamps import pair_by_stamp, to_seconds

__all__ = ['RecordedRun', 'TOPICS', 'read_run']

RANGE = 'sensor_msgs/msg/Range'
TWIST = 'geometry_msgs/msg/Twist'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
ODOMETRY = 'nav_msgs/msg/Odometry'
CLOCK = 'rosgraph_msgs/msg/Clock'
VECTOR = 'geometry_msgs/msg/Vector3Stamped'
STRING = 'std_msgs/msg/String'

# The one default topic list: what the trio, sim.launch.py and the recorder write.
TOPICS = {
    'range': '/range',                      # preferred; else the bag's only Range topic
    'command': '/guidance/command',         # preferred; else the only Twist(Stamped) topic
    'own_odometry': '/pursuer/wheel_odom',  # what the pursuer read (ego_motion: odometry)
    'pursuer_pose': '/pursuer/odom',        # ground truth of both robots
    'target_pose': '/target/odom',
    'state': '/guidance/state',             # d_hat, d'_hat, sigma
    'truth': '/truth',                      # the plant's true d' (y)
    'clock': '/clock',                      # simulated time: regress replays its jumps
    'events': '/guidance/events',           # what the pursuer's machine consumed
}


def _stamp(msg: Any) -> float:
    return to_seconds(msg.header.stamp.sec, msg.header.stamp.nanosec)


@dataclass
class RecordedRun:
    """
    What a bag holds, in log-time order (SI units; log times in ns).

    ``ranges``: (log time, stamp [s], range, min_range, max_range); ``raw_ranges``:
    their CDR bytes as recorded; ``commands``: (log time, stamp [s] or None for a
    plain ``Twist``, speed, turn rate); ``odometry``: the pursuer's own odometry on
    ``odom_topic`` as (log time, stamp, x, y, yaw, v, w); ``poses``: both robots'
    positions by stamp (``pursuer``, ``target``); ``states``: (stamp, d_hat, d'_hat,
    sigma); ``rates``: (stamp, true d'); ``clock``: ``/clock`` as (log time, time [s]),
    in the order recorded; ``events``: the pursuer's recorded events as (log time, text).
    The series (:attr:`t`, :attr:`d`, ...) are views of these.
    """

    bag: Path
    range_topic: str | None
    command_topic: str | None
    odom_topic: str | None = None
    ranges: list[tuple[int, float, float, float, float]] = field(default_factory=list)
    raw_ranges: list[bytes] = field(default_factory=list)
    commands: list[tuple[int, float | None, float, float]] = field(default_factory=list)
    odometry: list[tuple[int, float, float, float, float, float, float]] = field(
        default_factory=list)
    poses: dict[str, dict[float, tuple[float, float]]] = field(
        default_factory=lambda: {'pursuer': {}, 'target': {}})
    states: list[tuple[float, float, float, float]] = field(default_factory=list)
    rates: list[tuple[float, float]] = field(default_factory=list)
    clock: list[tuple[int, float]] = field(default_factory=list)
    events: list[tuple[int, str]] = field(default_factory=list)

    def require_ranges(self) -> None:
        """
        Refuse a run without readings: there is nothing to replay.

        :raises BagError: one line.
        """
        if self.range_topic is None:
            raise BagError(f'{self.bag}: no {RANGE} topic')
        if not self.ranges:
            raise BagError(f'{self.bag}: no messages on {self.range_topic}')

    # -- ground truth: both odometries paired by stamp ---------------------------------
    @cached_property
    def _paired(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not (self.poses['pursuer'] and self.poses['target']):
            return np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
        keys, p, q = pair_by_stamp(self.poses['pursuer'], self.poses['target'])
        return np.array(keys, dtype=float), np.asarray(p, dtype=float).reshape(-1, 2), \
            np.asarray(q, dtype=float).reshape(-1, 2)

    @property
    def t(self) -> np.ndarray:
        """Return the stamps [s] at which both odometries have a sample."""
        return self._paired[0]

    @property
    def pursuer_xy(self) -> np.ndarray:
        """Return the pursuer's positions [m] at :attr:`t`."""
        return self._paired[1]

    @property
    def target_xy(self) -> np.ndarray:
        """Return the target's positions [m] at :attr:`t`."""
        return self._paired[2]

    @property
    def d(self) -> np.ndarray:
        """Return the true range [m] at :attr:`t`."""
        return np.hypot(*(self.pursuer_xy - self.target_xy).T)

    @property
    def truth(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Return (t [s], true range [m]), or None without both odometries."""
        return (self.t, self.d) if self.t.size else None

    # -- the streams as arrays ---------------------------------------------------------
    @property
    def range_t(self) -> np.ndarray:
        """Return the readings' stamps [s]."""
        return np.array([r[1] for r in self.ranges], dtype=float)

    @property
    def range_m(self) -> np.ndarray:
        """Return the readings [m]."""
        return np.array([r[2] for r in self.ranges], dtype=float)

    @cached_property
    def _commands(self) -> np.ndarray:
        rows = [((c[1] if c[1] is not None else c[0] * 1e-9), c[2], c[3]) for c in self.commands]
        return np.array(rows, dtype=float).reshape(-1, 3)

    @property
    def cmd_t(self) -> np.ndarray:
        """Return the commands' stamps [s] (log times for plain ``Twist``)."""
        return self._commands[:, 0]

    @property
    def cmd_speed(self) -> np.ndarray:
        """Return the commanded speeds [m/s]."""
        return self._commands[:, 1]

    @property
    def cmd_u(self) -> np.ndarray:
        """Return the commanded turn rates [rad/s]."""
        return self._commands[:, 2]

    @cached_property
    def _states(self) -> np.ndarray:
        return np.array(self.states, dtype=float).reshape(-1, 4)

    @property
    def est_t(self) -> np.ndarray:
        """Return the stamps [s] of the pursuer's beliefs."""
        return self._states[:, 0]

    @property
    def d_hat(self) -> np.ndarray:
        """Return the pursuer's range estimates [m]."""
        return self._states[:, 1]

    @property
    def d_dot_hat(self) -> np.ndarray:
        """Return the pursuer's range-rate estimates [m/s]."""
        return self._states[:, 2]

    @property
    def sigma(self) -> np.ndarray:
        """Return the pursuer's sliding variable."""
        return self._states[:, 3]

    @property
    def truth_t(self) -> np.ndarray:
        """Return the stamps [s] of the plant's true range rate (empty in older bags)."""
        return np.array([r[0] for r in self.rates], dtype=float)

    @property
    def truth_d_dot(self) -> np.ndarray:
        """Return the plant's true range rate [m/s]."""
        return np.array([r[1] for r in self.rates], dtype=float)

    def metrics(self, d0: float, band: float) -> Metrics:
        """Return the closed-loop metrics; u sampled at the odometry stamps."""
        if self.t.size < 2:
            raise BagError(f'{self.bag}: fewer than two paired odometry samples '
                           f'({TOPICS["pursuer_pose"]} and {TOPICS["target_pose"]})')
        idx = np.searchsorted(self.cmd_t, self.t, side='right') - 1
        u = np.where(idx >= 0, self.cmd_u[np.clip(idx, 0, None)], np.nan) \
            if self.cmd_t.size else np.full(self.t.size, np.nan)
        return compute_metrics(self.t, self.d, d0, self.pursuer_xy, self.target_xy, u,
                               band=band)


def _is_sqlite(bag: Path) -> bool:
    if not bag.is_dir():
        return False
    info = read_metadata(bag)
    if info is not None:
        return info.get('storage_identifier') == 'sqlite3'
    return any(bag.glob('*.db3')) and not any(bag.glob('*.mcap'))


def _sqlite(bag: Path) -> tuple[dict[str, str], Iterator[tuple[str, str, int, bytes]]]:
    """Return ({topic: msgtype}, messages) of a sqlite3 bag, through rosbags' reader."""
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.errors import ReaderError
    try:
        reader = Reader(bag)
        reader.open()
    except (ReaderError, OSError, KeyError, ValueError) as err:
        why = str(err).splitlines()[0][:200] if str(err) else type(err).__name__
        raise BagError(f'{bag}: unreadable ({why})') from None
    topics = {c.topic: check_msgtype(c.topic, c.msgtype) for c in reader.connections}

    def messages(wanted: set[str]) -> Iterator[tuple[str, str, int, bytes]]:
        try:
            for conn, log_time, raw in reader.messages(
                    connections=[c for c in reader.connections if c.topic in wanted]):
                yield conn.topic, conn.msgtype, log_time, bytes(raw)
        except (ReaderError, OSError, KeyError, ValueError) as err:
            raise BagError(f'{bag}: unreadable ({type(err).__name__})') from None
        finally:
            reader.close()
    return topics, messages


def _pick(kind: str, chosen: str | None, topics: dict[str, str], types: Sequence[str],
          prefer: str | None = None) -> str | None:
    """Return the topic of ``kind``: the chosen one (checked), the preferred or the only one."""
    if chosen is not None:
        name = chosen if chosen.startswith('/') else '/' + chosen
        if name not in topics:
            raise BagError(f'no topic {name} in the bag (it has {", ".join(sorted(topics))})')
        if topics[name] not in types:
            raise BagError(f'{name} is {topics[name]}, not a {kind} ({" or ".join(types)})')
        return name
    found = sorted(t for t, ty in topics.items() if ty in types)
    if prefer in found:
        return prefer
    if len(found) <= 1:
        return found[0] if found else None
    raise BagError(f'several {kind} topics ({", ".join(found)}): choose one with '
                   f'--{kind.replace(" ", "-")}-topic')


def _events_topic(topics: dict[str, str], range_topic: str | None) -> set[str]:
    """
    Return the pursuer's recorded events topic: beside the range topic, else the only one.

    A namespaced pursuer (``/robot1/range``) records ``/robot1/guidance/events``.
    """
    name = TOPICS['events']
    found = sorted(t for t, ty in topics.items()
                   if ty == STRING and (t == name or t.endswith(name)))
    if range_topic is not None and range_topic.endswith('/range'):
        beside = range_topic[:-len('/range')] + name
        if beside in found:
            return {beside}
    return set(found) if len(found) == 1 else set()


def read_run(bag: str | Path, *, range_topic: str | None = None,
             command_topic: str | None = None, odom_topic: str | None = None) -> RecordedRun:
    """
    Read a recorded run (:data:`TOPICS` unless told otherwise).

    :param odom_topic: the odometry the pursuer read (default: ``/pursuer/wheel_odom``
        when the bag has it).
    :raises BagError: one line for an unusable bag, an absent or ambiguous topic.
    """
    bag = Path(bag)
    if not bag.exists() and not bag.is_symlink():
        raise BagError(f'{bag}: no such bag')
    followed(bag)               # a link loop: one line, not "no such bag" or a traceback
    if _is_sqlite(bag):
        topics, source = _sqlite(bag)
    else:
        topics = read_topics(bag)

        def source(wanted: set[str]) -> Iterator[tuple[str, str, int, bytes]]:
            return read_bag(bag, sorted(wanted))
    r_topic = _pick('range', range_topic, topics, (RANGE,), TOPICS['range'])
    c_topic = _pick('command', command_topic, topics, (TWIST, TWIST_STAMPED), TOPICS['command'])
    own = (_pick('odom', odom_topic, topics, (ODOMETRY,)) if odom_topic is not None else
           TOPICS['own_odometry'] if topics.get(TOPICS['own_odometry']) == ODOMETRY else None)
    pose = {TOPICS['pursuer_pose']: 'pursuer', TOPICS['target_pose']: 'target'}
    pose = {t: who for t, who in pose.items() if topics.get(t) == ODOMETRY}
    vectors = {t for t in (TOPICS['state'], TOPICS['truth']) if topics.get(t) == VECTOR}
    clock = {TOPICS['clock']} if topics.get(TOPICS['clock']) == CLOCK else set()
    events = _events_topic(topics, r_topic)
    wanted = ({t for t in (r_topic, c_topic, own) if t is not None} | set(pose) | vectors | clock
              | events)
    run = RecordedRun(bag, r_topic, c_topic, own)
    raw: list[tuple[int, bytes]] = []
    for topic, msgtype, log_time, data in source(wanted):
        msg = deserialize(data, msgtype)
        if topic == r_topic:
            run.ranges.append((log_time, _stamp(msg), float(msg.range), float(msg.min_range),
                               float(msg.max_range)))
            raw.append((log_time, data))
        elif topic == c_topic:
            stamped = msgtype == TWIST_STAMPED
            twist = msg.twist if stamped else msg
            run.commands.append((log_time, _stamp(msg) if stamped else None,
                                 float(twist.linear.x), float(twist.angular.z)))
        elif topic == TOPICS['state']:
            run.states.append((_stamp(msg), msg.vector.x, msg.vector.y, msg.vector.z))
        elif topic == TOPICS['truth']:
            run.rates.append((_stamp(msg), msg.vector.y))
        elif topic in clock:
            run.clock.append((log_time, to_seconds(msg.clock.sec, msg.clock.nanosec)))
        elif topic in events:
            run.events.append((log_time, str(msg.data)))
        if topic == own or topic in pose:
            p = msg.pose.pose.position
            if topic == own:
                q, tw = msg.pose.pose.orientation, msg.twist.twist
                run.odometry.append((log_time, _stamp(msg), p.x, p.y, yaw_of(q.x, q.y, q.z, q.w),
                                     tw.linear.x, tw.angular.z))
            if topic in pose:
                run.poses[pose[topic]][_stamp(msg)] = (p.x, p.y)
    order = sorted(range(len(run.ranges)), key=lambda k: run.ranges[k][0])   # stable
    run.ranges = [run.ranges[k] for k in order]
    run.raw_ranges = [raw[k][1] for k in order]
    run.commands.sort(key=lambda c: c[0])
    run.odometry.sort(key=lambda o: o[0])
    return run
