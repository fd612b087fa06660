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
Figures like the paper's Fig. 1-3, from plain arrays (simulations or bags).

Headless (matplotlib's Agg backend); nothing here needs a display or ROS.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use('Agg')
from matplotlib.figure import Figure  # noqa: E402  (backend must be chosen first)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.files import make_folder, write_atomic  # noqa: E402

__all__ = ['plot_run', 'run_figure', 'save_figure', 'verdict_text']


def verdict_text(m: Any) -> str:
    """Return a run's verdict for its figure: settling, steady error, turning (Metrics)."""
    settle = 'never' if not np.isfinite(m.settle_time) else f'{m.settle_time:.2f} s'
    return '\n'.join([
        f'settles within +-{m.band:g} m: {settle}',
        f'steady |d - d0| (from {m.steady_start:.0f} s):',
        f'  RMS {m.steady_rms:.4f} m, max {m.steady_max:.4f} m',
        f"mean |psi'| (last {m.window:.0f} s): {m.mean_abs_psi_dot:.4f} rad/s",
        f'u switches {m.switches_per_second:.1f} times a second',
        f'{m.duration:.0f} s of run'])


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG in one step (:func:`~rangeguide_ros.core.files.write_atomic`)."""
    path = Path(path)
    buffer = io.BytesIO()
    try:
        fig.savefig(buffer, format='png', dpi=90)
    finally:
        plt.close(fig)
    write_atomic(path, buffer.getvalue())
    return path


def plot_run(path: str | Path, **series: Any) -> Path:
    """
    Write the figure of :func:`run_figure` (same keyword arguments) as one PNG.

    :param path: output file (.png); parent directories are created.
    :return: the path written.
    """
    path = Path(path)
    make_folder(path.parent)
    return save_figure(run_figure(**series), path)


def _per_second(t: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the mean of ``u`` over each whole second of ``t`` (start times, means)."""
    finite = np.isfinite(u) & np.isfinite(t)
    t, u = t[finite], u[finite]
    if t.size == 0:
        return np.empty(0), np.empty(0)
    second = np.floor(t - t[0]).astype(int)
    counts = np.bincount(second)
    sums = np.bincount(second, weights=u)
    used = counts > 0
    return t[0] + np.flatnonzero(used), sums[used] / counts[used]


def run_figure(*, title: str, t: np.ndarray, pursuer_xy: np.ndarray, target_xy: np.ndarray,
               d: np.ndarray, d0: float, band: float, u: np.ndarray | None = None,
               d_dot: np.ndarray | None = None, d_dot_hat: np.ndarray | None = None,
               t_estimate: np.ndarray | None = None, verdict: str = '') -> Figure:
    """
    Return a figure read at a glance: trajectories, range, d - d0, and if given u and d'.

    A grid of two rows that fits a laptop screen (1215 x 684 pixels as written): the
    trajectories; the range on a scale that shows the approach; d - d0 on a scale of a
    few bands (the band itself visible); the turn-rate command as its mean over each
    second (the sign law switches tens of times a second: drawn raw it is a solid
    block); the estimated range rate d'_hat against the true d' (the truth drawn wide
    and light beneath the estimate, so neither hides the other); and the verdict with
    its numbers.

    :param title: figure title.
    :param t: times [s] of ``d``, ``pursuer_xy``, ``target_xy``, ``d_dot``.
    :param pursuer_xy: (N, 2) pursuer positions [m].
    :param target_xy: (N, 2) target positions [m].
    :param d: true range [m].
    :param d0: desired range [m].
    :param band: half-width of the band drawn around d0 [m] (the run's tolerance).
    :param u: turn-rate commands [rad/s] at ``t_estimate`` (or ``t``).
    :param d_dot: true range rate [m/s] at ``t``.
    :param d_dot_hat: estimated range rate [m/s] at ``t_estimate`` (or ``t``).
    :param t_estimate: times of ``u`` and ``d_dot_hat``, if they differ from ``t``.
    :param verdict: lines on the run (settling, steady RMS, ...) drawn in their own panel.
    :return: the figure (close it with ``matplotlib.pyplot.close``).
    """
    t_est = t if t_estimate is None else t_estimate
    fig, grid = plt.subplots(2, 3, figsize=(13.5, 7.6))
    axes = list(grid.flat)
    ax = axes[0]
    ax.plot(target_xy[:, 0], target_xy[:, 1], 'r-', lw=1.2, label='target')
    ax.plot(pursuer_xy[:, 0], pursuer_xy[:, 1], 'b-', lw=0.8, label='pursuer')
    ax.plot(*pursuer_xy[0], 'bo', ms=5)
    ax.plot(*target_xy[0], 'rs', ms=5)
    ax.set(xlabel='x [m]', ylabel='y [m]', title='trajectories')
    ax.set_aspect('equal', adjustable='datalim')
    ax.legend(loc='best', fontsize=8)
    ax = axes[1]
    ax.plot(t, d, 'k-', lw=1.0, label='d')
    ax.axhline(d0, color='g', ls='--', lw=1.0, label=f'd0 = {d0:g} m')
    ax.set(xlabel='t [s]', ylabel='range [m]', title='range to target')
    ax.legend(loc='best', fontsize=8)
    ax = axes[2]
    ax.axhspan(-band, band, color='g', alpha=0.2, label=f'band +-{band:g} m')
    ax.plot(t, d - d0, 'k-', lw=0.8, label='d - d0')
    ax.set_ylim(-5 * band, 5 * band)
    ax.set(xlabel='t [s]', ylabel='d - d0 [m]', title='range error (band scale)')
    ax.legend(loc='best', fontsize=8)
    ax = axes[3]
    if u is not None:
        starts, means = _per_second(t_est, u)
        ax.step(starts, means, where='post', lw=1.0)
        ax.axhline(0.0, color='0.6', lw=0.6)
        ax.set(xlabel='t [s]', ylabel='mean u [rad/s]',
               title='turn-rate command: mean over each second')
    else:
        ax.set_axis_off()
    ax = axes[4]
    if d_dot_hat is not None:
        if d_dot is not None:
            ax.plot(t, d_dot, '-', color='0.6', lw=3.0, label="true d'")
        ax.plot(t_est, d_dot_hat, 'm-', lw=0.7, label="d'_hat")
        ax.set(xlabel='t [s]', ylabel="d' [m/s]", title='range rate: estimate vs truth')
        ax.legend(loc='best', fontsize=8)
    else:
        ax.set_axis_off()
    ax = axes[5]
    ax.set_axis_off()
    if verdict:
        ax.text(0.0, 1.0, verdict, va='top', ha='left', family='monospace', fontsize=9,
                transform=ax.transAxes, wrap=True)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
