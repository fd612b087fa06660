"""
Vectorised Monte Carlo: many closed-loop runs at once with numpy.

Each run has its own gains, initial poses and random target manoeuvre
(piecewise-constant speed and turn commands within vmax_1, umax_1, amax_1,
re-drawn after random holds). The sensor is ideal and sampled every step;
d' is estimated by the two-point difference (the exact law needs d', and with
an ideal sensor this is the best estimate). The pursuer moves exactly along
its arcs; the target's speed ramp is integrated with its mid-step speed along
the arc (second-order accurate, bounds still enforced exactly).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['BatchResult', 'simulate_batch']


@dataclass(frozen=True)
class BatchResult:
    """Per-run outcome: final-window max |d - d0| [m], converged flag, settle time [s]."""

    final_error: np.ndarray
    converged: np.ndarray
    settle_time: np.ndarray
    d_final: np.ndarray


def _advance(x, y, th, v, u, dt):
    half = 0.5 * u * dt
    small = np.abs(half) < 1e-6
    sinc = np.where(small, 1.0 - half * half / 6.0, np.sin(half) / np.where(small, 1.0, half))
    step = v * dt * sinc
    return x + step * np.cos(th + half), y + step * np.sin(th + half), th + 2.0 * half


def simulate_batch(*, gamma: np.ndarray, delta: np.ndarray, d0: np.ndarray, vmax2: float,
                   umax2: float, vmax1: float, umax1: float, amax1: float,
                   pursuer0: np.ndarray, target0: np.ndarray, duration: float = 150.0,
                   rate: float = 50.0, band: float = 0.1, window: float = 30.0,
                   hold: tuple[float, float] = (2.0, 10.0), seed: int = 0) -> BatchResult:
    """
    Run ``n`` closed loops in lockstep; arrays of length n (or scalars broadcast).

    :param pursuer0: (n, 3) initial x, y, theta of the pursuer.
    :param target0: (n, 4) initial x, y, theta, v of the target.
    :param band: convergence band on |d - d0| over the final ``window`` seconds [m].
    """
    n = pursuer0.shape[0]
    rng = np.random.default_rng(seed)
    gamma = np.broadcast_to(gamma, n).astype(float)
    delta = np.broadcast_to(delta, n).astype(float)
    d0 = np.broadcast_to(d0, n).astype(float)
    px, py, pth = (pursuer0[:, k].astype(float).copy() for k in range(3))
    tx, ty, tth, tv = (target0[:, k].astype(float).copy() for k in range(4))
    tv = np.clip(tv, 0.0, vmax1)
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
        sigma = d_dot + gamma * np.clip(err, -delta, delta)
        u = umax2 * np.sign(sigma)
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
        dv = np.clip(v_cmd - tv, -amax1 * dt, amax1 * dt) if amax1 < np.inf else v_cmd - tv
        v_new = np.clip(tv + dv, 0.0, vmax1)
        px, py, pth = _advance(px, py, pth, vmax2, u, dt)
        tx, ty, tth = _advance(tx, ty, tth, 0.5 * (tv + v_new), u_cmd, dt)
        tv = v_new
    converged = final_err <= band
    settle = np.where(last_out >= duration, np.inf, last_out + dt)
    return BatchResult(final_err, converged, settle, np.hypot(px - tx, py - ty))
