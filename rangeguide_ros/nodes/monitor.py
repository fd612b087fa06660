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
``monitor``: collects ground truth and commands of a run and reports its metrics.

Subscribes ``pursuer/odom``, ``target/odom`` (pairs them by stamp) and
``guidance/command``. Used by ``trio`` to print the closed-loop metrics.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node

from .wire import planar_odometry, stamped_turn_rate
from ..core.metrics import compute_metrics, Metrics
from ..core.stamps import pair_by_stamp, to_seconds

__all__ = ['MonitorNode']


class MonitorNode(Node):
    """Ground-truth recorder in memory; :meth:`metrics` summarises the run."""

    def __init__(self, **kwargs: Any) -> None:
        """Subscribe to the odometry and command topics (serialized: it reads 2-3 fields)."""
        super().__init__('monitor', **kwargs)
        self._pursuer: dict[tuple[int, int], tuple[float, float]] = {}
        self._target: dict[tuple[int, int], tuple[float, float]] = {}
        self._u: dict[tuple[int, int], float] = {}
        self.create_subscription(Odometry, 'pursuer/odom', self._on_pursuer, 100, raw=True)
        self.create_subscription(Odometry, 'target/odom', self._on_target, 100, raw=True)
        self.create_subscription(TwistStamped, 'guidance/command', self._on_command, 100,
                                 raw=True)

    def _on_pursuer(self, raw: bytes) -> None:
        odom = planar_odometry(raw)
        self._pursuer[odom.stamp] = (odom.state.x, odom.state.y)

    def _on_target(self, raw: bytes) -> None:
        odom = planar_odometry(raw)
        self._target[odom.stamp] = (odom.state.x, odom.state.y)

    def _on_command(self, raw: bytes) -> None:
        stamp, turn_rate = stamped_turn_rate(raw)
        self._u[stamp] = turn_rate

    def series(self) -> dict[str, np.ndarray]:
        """Return t [s], pursuer_xy, target_xy [m], d [m] and u [rad/s] (NaN if none)."""
        keys, p, q = pair_by_stamp(self._pursuer, self._target)
        t = np.array([to_seconds(*k) for k in keys])
        u = np.array([self._u.get(k, np.nan) for k in keys])
        d = np.hypot(*(p - q).T) if len(keys) else np.empty(0)    # stopped before a sample
        return {'t': t, 'pursuer_xy': p, 'target_xy': q, 'd': d, 'u': u}

    def metrics(self, d0: float, band: float) -> Metrics | None:
        """Return the run's metrics, or None with fewer than two samples."""
        s = self.series()
        if s['t'].size < 2:
            return None
        return compute_metrics(s['t'], s['d'], d0, s['pursuer_xy'], s['target_xy'], s['u'],
                               band=band)
