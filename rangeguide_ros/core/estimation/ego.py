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
The pursuer's own motion, as the estimators that use it see it.

:class:`EgoMotion` answers "where was I, how fast and which way, at time t" in
the pursuer's own frame. It has two sources: the commands the controller sent
(dead-reckoned along exact arcs: perfect for an ideal plant only) and odometry
samples (the robot's wheel or visual odometry, in its odom frame). The first
odometry sample switches the source for good; an estimator that already used
commands starts afresh then (the frames differ). Neither source says anything
about where the target is.
"""

from __future__ import annotations

from collections import deque
import math
from typing import NamedTuple

from ..kinematics import step, UnicycleLimits, UnicycleState

__all__ = ['EgoMotion', 'EgoPose']

_FREE = UnicycleLimits(max_speed=1e9, max_turn_rate=1e9)


class EgoPose(NamedTuple):
    """Pose x, y [m], theta [rad], speed v [m/s] and turn rate w [rad/s] at one time."""

    x: float
    y: float
    theta: float
    v: float
    w: float


def _advance(p: EgoPose, dt: float) -> EgoPose:
    """Move a pose dt [s] >= 0 along its own arc (speed and turn rate held)."""
    if dt <= 0.0:
        return p
    s = step(UnicycleState(p.x, p.y, p.theta, p.v), p.v, p.w, dt, _FREE)
    return EgoPose(s.x, s.y, s.theta, p.v, p.w)


class EgoMotion:
    """The pursuer's pose over time, from held commands or from odometry samples."""

    ODOMETRY_KEPT = 64   # samples kept to answer for readings that arrive late

    def __init__(self) -> None:
        """Start with no knowledge: the first question fixes the origin of the command frame."""
        self.source = 'commands'
        self._pose: EgoPose | None = None     # command source: pose at _t under held command
        self._t = 0.0
        self._cmd = (0.0, 0.0)
        self._odom: deque[tuple[float, EgoPose]] = deque(maxlen=self.ODOMETRY_KEPT)

    @property
    def has_odometry(self) -> bool:
        """Tell whether odometry drives the pose."""
        return self.source == 'odometry'

    def command(self, t: float, speed: float, turn_rate: float) -> None:
        """Hold a new command from time t [s] on: speed [m/s] and turn rate [rad/s]."""
        if self._pose is not None and t > self._t:
            self._pose = _advance(self._pose, t - self._t)
            self._t = t
        self._cmd = (float(speed), float(turn_rate))
        if self._pose is not None:
            self._pose = self._pose._replace(v=self._cmd[0], w=self._cmd[1])

    def odometry(self, t: float, x: float, y: float, theta: float, v: float, w: float) -> bool:
        """
        Take an odometry sample at time t [s] in the odom frame.

        :return: True if this sample switched the source from commands to odometry.
        """
        values = (t, x, y, theta, v, w)
        if not all(math.isfinite(value) for value in values):
            return False
        if self._odom and t <= self._odom[-1][0]:
            return False                               # out of order or repeated: keep the older
        switched = self.source != 'odometry'
        self.source = 'odometry'
        self._odom.append((float(t), EgoPose(float(x), float(y), float(theta), float(v),
                                             float(w))))
        return switched

    @property
    def last_command(self) -> tuple[float, float]:
        """Return the last command held: speed [m/s], turn rate [rad/s]."""
        return self._cmd

    def lose_odometry(self, t: float | None) -> None:
        """
        Go back to the held commands from time t [s]: the odometry stopped or is refused.

        The pose at t (the last sample carried along its arc) is where the commands
        start from; the next odometry sample switches back.
        """
        if self.source != 'odometry':
            return
        if t is None:
            self._pose = None
        else:
            pose = self.at(t)
            self._pose, self._t = pose._replace(v=self._cmd[0], w=self._cmd[1]), t
        self.source = 'commands'
        self._odom.clear()

    def at(self, t: float) -> EgoPose:
        """Return the pose at time t [s] (extrapolated along the last arc when needed)."""
        if self.source == 'odometry':
            best = self._odom[0]
            for sample in reversed(self._odom):
                if sample[0] <= t:
                    best = sample
                    break
            return _advance(best[1], t - best[0])
        if self._pose is None:
            self._pose, self._t = EgoPose(0.0, 0.0, 0.0, *self._cmd), t
        return _advance(self._pose, t - self._t)
