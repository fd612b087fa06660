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
Time-optimal lower bound for reaching the d0 circle around a steady target.

A unicycle at constant speed v with turning radius R >= v/umax: the shortest
path from a pose to any point within d0 of the target, with free final
heading, is an arc at the minimal radius followed by a straight segment (or an
arc alone). :func:`shortest_time_to_circle` searches the first arc's angle
on a fine grid in both turning directions; the straight part is exact.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ['shortest_time_to_circle']


def shortest_time_to_circle(x: float, y: float, theta: float, target_x: float,
                            target_y: float, d0: float, speed: float, max_turn_rate: float,
                            resolution: float = 1e-4) -> float:
    """
    Return the least time [s] to come within d0 [m] of a steady target.

    :param resolution: step of the first arc's angle [rad] (error <= R * resolution / speed).
    """
    if math.hypot(x - target_x, y - target_y) <= d0:
        return 0.0
    r = speed / max_turn_rate
    phi = np.arange(0.0, 2.0 * math.pi, resolution)
    best = math.inf
    for sign in (1.0, -1.0):
        th = theta + sign * phi
        # exact arc end points, turning centre at distance r to the side
        cx, cy = x - sign * r * math.sin(theta), y + sign * r * math.cos(theta)
        px, py = cx + sign * r * np.sin(th), cy - sign * r * np.cos(th)
        hx, hy = np.cos(th), np.sin(th)
        # smallest s >= 0 with |p + s h - T| = d0
        ox, oy = px - target_x, py - target_y
        b = ox * hx + oy * hy
        c = ox * ox + oy * oy - d0 * d0
        disc = b * b - c
        s = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
        s = np.where(c <= 0, 0.0, s)
        length = r * phi + np.where(s >= 0, s, np.nan)
        if np.any(np.isfinite(length)):
            best = min(best, float(np.nanmin(length)))
    return best / speed
