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
Vectorised Monte Carlo: many closed-loop runs at once with numpy.

Each run has its own gains, initial poses and target policy (``policy``, one of
:data:`POLICIES` per run): ``random`` manoeuvres (piecewise-constant speed and
turn commands within vmax_1, umax_1, amax_1, re-drawn after random holds) or a
closed-loop adversary that reacts to the pursuer at full speed — ``mimic``
(copies its heading), ``evasive`` (flees), ``cut_inside`` (turns into it),
as the scalar models of the same names with gain :data:`ADVERSARY_GAIN`. The
sensor is ideal and sampled every step; d' is estimated by the two-point
difference (the ``finite_difference`` estimator: with an ideal sensor the best
estimate). The law is
:mod:`~rangeguide_ros.core.guidance.law` and the motion
:func:`~rangeguide_ros.core.kinematics.step_arrays`,
the same exact arcs (and speed ramps) as the scalar simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .simulator import DEFAULT_DURATION
from ..guidance.law import sliding_variable, turn_rate_command
from ..kinematics import step_arrays, UnicycleLimits, wrap_angle

__all__ = ['ADVERSARY_GAIN', 'BatchResult', 'POLICIES', 'simulate_batch']

POLICIES = ('random', 'mimic', 'evasive', 'cut_inside')
ADVERSARY_GAIN = 5.0     # [1/s], the scalar models' default


@dataclass(frozen=True)
class BatchResult:
    """Per-run outcome: final-window max |d - d0| [m], converged flag, settle time [s]."""

    final_error: np.ndarray
    converged: np.ndarray
    settle_time: np.ndarray
    d_final: np.ndarray


def simulate_batch(*, gamma: np.ndarray, delta: np.ndarray, d0: np.ndarray, vmax2: float,
                   umax2: float, vmax1: float, umax1: float, amax1: float,
                   pursuer0: np.ndarray, target0: np.ndarray, duration: float = DEFAULT_DURATION,
                   rate: float = 50.0, band: float = 0.1, window: float = 30.0,
                   hold: tuple[float, float] = (2.0, 10.0), seed: int = 0,
                   policy: np.ndarray | int = 0) -> BatchResult:
    """
    Run ``n`` closed loops in lockstep; arrays of length n (or scalars broadcast).

    :param pursuer0: (n, 3) initial x, y, theta of the pursuer.
    :param target0: (n, 4) initial x, y, theta, v of the target.
    :param band: convergence band on |d - d0| over the final ``window`` seconds [m].
    :param policy: per run, the index of its target policy in :data:`POLICIES`.
    """
    n = pursuer0.shape[0]
    rng = np.random.default_rng(seed)
    gamma = np.broadcast_to(gamma, n).astype(float)
    delta = np.broadcast_to(delta, n).astype(float)
    d0 = np.broadcast_to(d0, n).astype(float)
    policy = np.broadcast_to(policy, n)
    adversary = policy > 0
    px, py, pth = (pursuer0[:, k].astype(float).copy() for k in range(3))
    tx, ty, tth, tv = (target0[:, k].astype(float).copy() for k in range(4))
    tv = np.clip(tv, 0.0, vmax1)
    pv = np.full(n, float(vmax2))
    p_limits = UnicycleLimits(vmax2, umax2)
    t_limits = UnicycleLimits(vmax1, umax1, amax1)
    dt = 1.0 / rate
    steps = int(round(duration * rate))
    switch = np.zeros(n)
    v_cmd = np.zeros(n)
    u_cmd = np.zeros(n)
    d_prev = np.hypot(px - tx, py - ty)
    last_out = np.zeros(n)          # last time [s] the run was outside the band
    final_err = np.zeros(n)
    for k in range(steps + 1):
        t = k * dt
        d = np.hypot(px - tx, py - ty)
        d_dot = (d - d_prev) / dt if k else np.zeros(n)
        d_prev = d
        err = d - d0
        u = turn_rate_command(sliding_variable(d, d_dot, d0, gamma, delta), umax2)
        outside = np.abs(err) > band
        last_out = np.where(outside, t, last_out)
        if t >= duration - window:
            final_err = np.maximum(final_err, np.abs(err))
        redraw = t >= switch
        if redraw.any():
            m = int(redraw.sum())
            v_cmd[redraw] = rng.uniform(0.0, vmax1, m)
            u_cmd[redraw] = rng.uniform(-umax1, umax1, m)
            switch[redraw] = t + rng.uniform(hold[0], hold[1], m)
        if adversary.any():
            heading = np.where(policy == 1, pth, np.arctan2(ty - py, tx - px))
            heading = np.where(policy == 3, np.arctan2(py - ty, px - tx), heading)
            v_cmd = np.where(adversary, vmax1, v_cmd)
            u_cmd = np.where(adversary, ADVERSARY_GAIN * wrap_angle(heading - tth), u_cmd)
        if k == steps:
            break                       # the state at t = duration is the last one
        px, py, pth, pv = step_arrays(px, py, pth, pv, pv, u, dt, p_limits)
        tx, ty, tth, tv = step_arrays(tx, ty, tth, tv, v_cmd, u_cmd, dt, t_limits)
    converged = final_err <= band
    settle = np.where(last_out >= duration, np.inf, last_out + dt)
    return BatchResult(final_err, converged, settle, np.hypot(px - tx, py - ty))
