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

"""Closed-loop metrics of a run: settling, steady-state error, circulation, smoothness."""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

import numpy as np

__all__ = ['Metrics', 'circulation_rate', 'compute_metrics', 'settle_time']


def settle_time(t: np.ndarray, error: np.ndarray, band: float) -> float:
    """
    Return the earliest time after which |error| <= band for every later sample [s].

    :return: ``t[0]`` if the error never leaves the band, ``inf`` if the last sample is outside.
    """
    outside = np.flatnonzero(~(np.abs(error) <= band))
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return math.inf if last == t.size - 1 else float(t[last + 1])


def circulation_rate(t: np.ndarray, pursuer_xy: np.ndarray, target_xy: np.ndarray) -> np.ndarray:
    """Return psi' [rad/s]: rate of the polar angle of the pursuer about the target."""
    rel = pursuer_xy - target_xy
    psi = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    return np.gradient(psi, t)


@dataclass(frozen=True)
class Metrics:
    """
    Summary of one run (SI units).

    ``settle_time`` [s] after which |d - d0| <= band; ``steady_rms`` and
    ``steady_max`` of d - d0 [m] over t >= steady_start; ``psi_dot_final`` the
    mean psi' over the last ``window`` seconds [rad/s] and ``mean_abs_psi_dot``
    its mean magnitude there; ``switches`` the number of sign changes of u;
    ``total_variation`` the sum of |u_k+1 - u_k| [rad/s]; both over the whole
    ``duration`` [s].
    """

    band: float
    settle_time: float
    steady_start: float
    steady_rms: float
    steady_max: float
    window: float
    psi_dot_final: float
    mean_abs_psi_dot: float
    switches: int
    total_variation: float
    duration: float

    @property
    def switches_per_second(self) -> float:
        """Sign changes of u per second of run [1/s]."""
        return self.switches / self.duration if self.duration > 0 else 0.0

    def as_dict(self) -> dict[str, float]:
        """Return the metrics as a plain dict."""
        return asdict(self)

    def as_json_dict(self) -> dict[str, float | None]:
        """Return the metrics for JSON: a non-finite value (never settled) becomes None."""
        return {k: (v if not isinstance(v, float) or math.isfinite(v) else None)
                for k, v in asdict(self).items()}


def compute_metrics(t: np.ndarray, d: np.ndarray, d0: float, pursuer_xy: np.ndarray,
                    target_xy: np.ndarray, u: np.ndarray, *, band: float = 0.05,
                    steady_start: float | None = None, window: float | None = None) -> Metrics:
    """
    Compute :class:`Metrics` from sampled series.

    :param t: times [s], increasing.
    :param d: true range [m].
    :param d0: desired range [m].
    :param pursuer_xy: (N, 2) pursuer positions [m].
    :param target_xy: (N, 2) target positions [m].
    :param u: turn-rate commands [rad/s].
    :param band: settling band on |d - d0| [m].
    :param steady_start: start of the steady-state window [s]; default t_end - window.
    :param window: length of the final window for psi' [s]; default the last 50 s, or the
        last third of a shorter run.
    """
    t = np.asarray(t, dtype=float)
    err = np.asarray(d, dtype=float) - d0
    t_end = float(t[-1])
    if window is None:
        window = min(50.0, (t_end - float(t[0])) / 3.0)
    start = t_end - window if steady_start is None else steady_start
    steady = t >= start
    final = t >= t_end - window
    psi_dot = circulation_rate(t, np.asarray(pursuer_xy), np.asarray(target_xy))
    u = np.asarray(u, dtype=float)
    u_valid = u[np.isfinite(u)]
    signs = np.sign(u_valid)
    signs = signs[signs != 0]
    return Metrics(
        band=band,
        settle_time=settle_time(t, err, band),
        steady_start=float(start),
        steady_rms=float(np.sqrt(np.mean(err[steady] ** 2))),
        steady_max=float(np.max(np.abs(err[steady]))),
        window=window,
        psi_dot_final=float(np.mean(psi_dot[final])),
        mean_abs_psi_dot=float(np.mean(np.abs(psi_dot[final]))),
        switches=int(np.count_nonzero(np.diff(signs))),
        total_variation=float(np.sum(np.abs(np.diff(u_valid)))),
        duration=t_end - float(t[0]),
    )
