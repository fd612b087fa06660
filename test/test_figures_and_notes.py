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

"""The figure builder (read from the matplotlib objects) and the reference-bag note writer."""

import json
import shutil

from conftest import ROOT
import matplotlib.pyplot as plt
import numpy as np
import pytest
from rangeguide_ros.app.figures import plot_run, run_figure
from rangeguide_ros.tools.refbags import write_note


def _series(n=500):
    t = np.linspace(0.0, 50.0, n)
    target = np.c_[-0.1 * t, np.zeros(n)]
    pursuer = target + np.c_[2.0 * np.cos(0.25 * t), 2.0 * np.sin(0.25 * t)]
    d = np.hypot(*(pursuer - target).T)
    return {'t': t, 'pursuer_xy': pursuer, 'target_xy': target, 'd': d, 'd0': 2.0,
            'band': 0.05, 'u': np.sign(np.sin(3 * t)), 'd_dot': 0.1 * np.sin(t),
            'd_dot_hat': 0.1 * np.sin(t) + 0.01}


def test_run_figure_reads_at_a_glance():
    fig = run_figure(title='case', verdict='settles within +-0.05 m: 12.00 s', **_series())
    try:
        axes = fig.axes
        assert [a.get_title() for a in axes][:5] == [
            'trajectories', 'range to target', 'range error (band scale)',
            'turn-rate command: mean over each second', 'range rate: estimate vs truth']
        assert [a.get_xlabel() for a in axes][:5] == ['x [m]'] + ['t [s]'] * 4
        assert [a.get_ylabel() for a in axes][1:5] == ['range [m]', 'd - d0 [m]',
                                                       'mean u [rad/s]', "d' [m/s]"]
        # a grid a laptop shows whole (#42: five panels in one 2070 x 414 row)
        width, height = fig.get_size_inches() * 90
        assert width <= 1366 and height <= 768 and width / height < 2.5
        # the band is visible: the error axis spans a few bands, not the 0-13 m approach
        assert axes[2].get_ylim() == pytest.approx((-0.25, 0.25))
        band = list(axes[2].patches)
        assert band and 'band +-0.05 m' in [t.get_text() for t in axes[2].get_legend().texts]
        # the command as its mean over each second (raw, the sign law is a solid block)
        s = _series()
        starts, means = axes[3].lines[0].get_xdata(), axes[3].lines[0].get_ydata()
        assert np.allclose(np.diff(starts), 1.0)
        first = (s['t'] >= s['t'][0]) & (s['t'] < s['t'][0] + 1.0)
        assert means[0] == pytest.approx(np.mean(s['u'][first]))
        # d'_hat against the true d' (not d_hat - d0): truth wide beneath, estimate on top
        truth, estimate = axes[4].lines
        assert truth.get_label() == "true d'" and estimate.get_label() == "d'_hat"
        assert truth.get_linewidth() > 2 * estimate.get_linewidth()
        assert truth.get_zorder() <= estimate.get_zorder()
        # the verdict with its numbers on the figure
        assert [t.get_text() for t in axes[5].texts] == ['settles within +-0.05 m: 12.00 s']
        assert fig._suptitle.get_text() == 'case'
    finally:
        plt.close(fig)


def test_run_figure_without_optional_series_has_three_panels(tmp_path):
    s = _series()
    del s['u'], s['d_dot'], s['d_dot_hat']
    fig = run_figure(title='bare', **s)
    assert len([a for a in fig.axes if a.axison]) == 3
    plt.close(fig)
    path = plot_run(tmp_path / 'sub' / 'bare.png', title='bare', **s)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_write_note_reproduces_the_committed_note(tmp_path):
    bag = tmp_path / 'paper_steady'
    shutil.copytree(ROOT / 'bags' / 'paper_steady', bag)
    committed = json.loads((ROOT / 'bags' / 'paper_steady.json').read_text())
    record = write_note(bag, ROOT / committed['params'], 'the command')
    assert record['metrics'] == pytest.approx(committed['metrics'], rel=1e-9)
    assert record['band'] == 0.05 and record['d0'] == 2.0
    assert json.loads((tmp_path / 'paper_steady.json').read_text())['command'] == 'the command'
    note = (tmp_path / 'paper_steady.md').read_text()
    assert '| steady_rms |' in note and 'the command' in note


def test_region_figure_title_fits_and_the_legend_names_every_boundary():
    from rangeguide_ros.tools.montecarlo import EVIDENCE_SETS, region, region_figure
    b = EVIDENCE_SETS['maneuver_d0_7']
    fig = region_figure(b, region(b, cells=3, runs=2))
    try:
        fig.canvas.draw()
        ax = fig.axes[0]
        box = ax.title.get_window_extent()
        frame = fig.bbox
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and box.y1 <= frame.y1
        labels = [t.get_text() for t in ax.get_legend().texts]
        assert labels == ['boundary the checker approves', '(7) at lambda = 2',
                          '(7) at lambda = 4', '(7) at lambda = inf']
        assert ax.get_xlabel() == 'v* [m/s]' and ax.get_ylabel() == 'gamma [1/s]'
    finally:
        plt.close(fig)


def test_progress_lines_count_rate_and_eta():
    import io
    from rangeguide_ros.app.progress import Progress
    out = io.StringIO()
    p = Progress(3, 'runs', every=0.0, stream=out)
    for _ in range(3):
        p.step()
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and lines[0].startswith('runs: 1/3 (') and 'ETA' in lines[0]
    assert lines[-1].startswith('runs: 3/3') and 'done' in lines[-1]
