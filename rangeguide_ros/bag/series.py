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

"""Time series of a recorded run, decoded from a bag without ROS."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .storage import BagError, deserialize, read_bag
from ..core.metrics import compute_metrics, Metrics
from ..core.stamps import pair_by_stamp, to_seconds

__all__ = ['RunSeries', 'load_run']


def _t(header) -> float:
    return to_seconds(header.stamp.sec, header.stamp.nanosec)


@dataclass(frozen=True)
class RunSeries:
    """
    A recorded run, by stamp (SI units).

    ``t``, ``pursuer_xy``, ``target_xy``, ``d``: both odometries paired by stamp;
    ``range_t``, ``range_m``: the readings; ``cmd_t``, ``cmd_speed``, ``cmd_u``: the
    pursuer's stamped commands; ``est_t``, ``d_hat``, ``d_dot_hat``, ``sigma``: its beliefs;
    ``truth_t``, ``truth_d_dot``: the plant's true range rate (empty in older bags).
    """

    t: np.ndarray
    pursuer_xy: np.ndarray
    target_xy: np.ndarray
    d: np.ndarray
    range_t: np.ndarray
    range_m: np.ndarray
    cmd_t: np.ndarray
    cmd_speed: np.ndarray
    cmd_u: np.ndarray
    est_t: np.ndarray
    d_hat: np.ndarray
    d_dot_hat: np.ndarray
    sigma: np.ndarray
    truth_t: np.ndarray
    truth_d_dot: np.ndarray

    def metrics(self, d0: float, band: float) -> Metrics:
        """Return the closed-loop metrics; u sampled at the odometry stamps."""
        if self.t.size < 2:
            raise BagError('bag has fewer than two paired odometry samples')
        idx = np.searchsorted(self.cmd_t, self.t, side='right') - 1
        u = np.where(idx >= 0, self.cmd_u[np.clip(idx, 0, None)], np.nan) \
            if self.cmd_t.size else np.full(self.t.size, np.nan)
        return compute_metrics(self.t, self.d, d0, self.pursuer_xy, self.target_xy, u,
                               band=band)


def load_run(bag: str | Path, *, pursuer_odom: str = '/pursuer/odom',
             target_odom: str = '/target/odom', range_topic: str = '/range',
             command_topic: str = '/guidance/command',
             state_topic: str = '/guidance/state', truth_topic: str = '/truth') -> RunSeries:
    """
    Decode a recorded run.

    :raises BagError: for an unreadable bag or one without the odometry topics.
    """
    pursuer: dict[float, tuple[float, float]] = {}
    target: dict[float, tuple[float, float]] = {}
    ranges, cmds, states, truth = [], [], [], []
    topics = [pursuer_odom, target_odom, range_topic, command_topic, state_topic, truth_topic]
    for topic, msgtype, _, data in read_bag(bag, topics):
        msg = deserialize(data, msgtype)
        if topic in (pursuer_odom, target_odom):
            p = msg.pose.pose.position
            (pursuer if topic == pursuer_odom else target)[_t(msg.header)] = (p.x, p.y)
        elif topic == range_topic:
            ranges.append((_t(msg.header), msg.range))
        elif topic == command_topic:
            cmds.append((_t(msg.header), msg.twist.linear.x, msg.twist.angular.z))
        elif topic == truth_topic:
            truth.append((_t(msg.header), msg.vector.y))
        else:
            states.append((_t(msg.header), msg.vector.x, msg.vector.y, msg.vector.z))
    if not pursuer or not target:
        raise BagError(f'{bag}: no {pursuer_odom} / {target_odom} messages to pair')
    keys, p, q = pair_by_stamp(pursuer, target)
    r = np.array(ranges, dtype=float).reshape(-1, 2)
    c = np.array(cmds, dtype=float).reshape(-1, 3)
    s = np.array(states, dtype=float).reshape(-1, 4)
    g = np.array(truth, dtype=float).reshape(-1, 2)
    return RunSeries(t=np.array(keys), pursuer_xy=p, target_xy=q, d=np.hypot(*(p - q).T),
                     range_t=r[:, 0], range_m=r[:, 1], cmd_t=c[:, 0], cmd_speed=c[:, 1],
                     cmd_u=c[:, 2], est_t=s[:, 0], d_hat=s[:, 1], d_dot_hat=s[:, 2],
                     sigma=s[:, 3], truth_t=g[:, 0], truth_d_dot=g[:, 1])
