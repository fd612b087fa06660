"""The figure builder (read from the matplotlib objects) and the reference-bag note writer."""

import json
import shutil

from conftest import ROOT
import matplotlib.pyplot as plt
import numpy as np
import pytest
from rangeguide_ros.tools.figures import plot_run, run_figure
from rangeguide_ros.tools.refbags import write_note


def _series(n=500):
    t = np.linspace(0.0, 50.0, n)
    target = np.c_[-0.1 * t, np.zeros(n)]
    pursuer = target + np.c_[2.0 * np.cos(0.25 * t), 2.0 * np.sin(0.25 * t)]
    d = np.hypot(*(pursuer - target).T)
    return {'t': t, 'pursuer_xy': pursuer, 'target_xy': target, 'd': d, 'd0': 2.0,
            'band': 0.05, 'u': np.sign(np.sin(3 * t)), 'd_hat': d + 0.01}


def test_run_figure_has_every_panel_with_labels_and_the_zoomed_estimate():
    fig = run_figure(title='case', **_series())
    try:
        axes = fig.axes
        assert [a.get_title() for a in axes] == [
            'trajectories', 'range to target', 'turn-rate command (last 10 s)',
            'estimate vs truth (zoomed)']
        assert [a.get_xlabel() for a in axes] == ['x [m]', 't [s]', 't [s]', 't [s]']
        assert axes[1].get_ylabel() == 'range [m]' and axes[2].get_ylabel() == 'u [rad/s]'
        assert axes[3].get_ylim() == pytest.approx((-0.25, 0.25))     # +-5 bands
        t_u = axes[2].lines[0].get_xdata()
        assert t_u.min() >= 40.0 - 1e-9                                # the last 10 s only
        assert fig._suptitle.get_text() == 'case'
    finally:
        plt.close(fig)


def test_run_figure_without_optional_series_has_two_panels(tmp_path):
    s = _series()
    del s['u'], s['d_hat']
    fig = run_figure(title='bare', **s)
    assert len(fig.axes) == 2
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
