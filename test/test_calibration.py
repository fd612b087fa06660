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
Range calibration (#26): a sensor that reports scale * d + bias, and the pursuer that undoes it.

The shared UWB run shows +0.09 to +0.32 m of offset per tag-anchor pair and
about 1.5 % of scale; the bias passed one for one into d - d0.
"""

import math
from pathlib import Path
import subprocess
import sys

from conftest import CONFIG, executable
import numpy as np
import pytest
from rangeguide_ros.core.errors import ConfigError
from rangeguide_ros.core.guidance.safety import SafetyConfig
from rangeguide_ros.core.guidance.step import CONTACT, StepRules
from rangeguide_ros.core.world.calibration import calibrate
from rangeguide_ros.core.world.sensor import RangeSensor, RangeSensorConfig
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import load_params_file, scenario_from_file

DATA = Path(__file__).parent / 'data'

BIAS, SCALE, D0 = 0.14, 1.015, 2.0     # about the shared run's, at 2 m


def test_the_sensor_reports_scale_times_the_range_plus_its_bias():
    sensor = RangeSensor(RangeSensorConfig(bias=BIAS, scale=SCALE))
    for d in (0.5, 2.0, 7.25):
        assert sensor.measure(d) == pytest.approx(SCALE * d + BIAS, abs=1e-12)
    with pytest.raises(ConfigError, match='scale'):
        RangeSensorConfig(scale=0.0)
    with pytest.raises(ConfigError, match='bias'):
        RangeSensorConfig(bias=math.nan)


def test_the_step_calibrates_valid_readings_only():
    rules = StepRules(SafetyConfig(timeout=0.5), range_offset=BIAS, range_scale=SCALE)
    value, low, high = rules.calibrate(SCALE * 3.0 + BIAS, 0.05, 100.0)
    assert value == pytest.approx(3.0, abs=1e-12) and low is None and high is None
    assert rules.calibrate(0.1, 0.05, 100.0)[0] == CONTACT       # below the offset: contact
    for raw in (math.nan, math.inf, -1.0, 0.01):                 # refused as they came
        assert rules.calibrate(raw, 0.05, 100.0) == (raw, 0.05, 100.0) or math.isnan(raw)
    assert rules.calibrate(200.0, 0.05, 100.0) == (200.0, 0.05, 100.0)
    plain = StepRules(SafetyConfig(timeout=0.5))
    assert plain.calibrate(2.5, 0.05, 100.0) == (2.5, 0.05, 100.0)
    with pytest.raises(ConfigError, match='range_scale'):
        StepRules(SafetyConfig(timeout=0.5), range_scale=-1.0)


def _late(r):
    late = r.t >= r.t[-1] - 50.0
    return r.d[late] - D0


def _run(config_dir, seed, sensor=None, pursuer=None):
    over = {'plant': {'seed': seed, **(sensor or {})}, 'pursuer': pursuer or {}}
    return simulate(scenario_from_file(config_dir / 'noisy_uwb.yaml', over))


@pytest.mark.parametrize('seed', range(3))
def test_a_calibrated_pursuer_holds_d0_where_an_uncalibrated_one_keeps_the_bias(config_dir,
                                                                                seed):
    biased = {'sensor.bias': BIAS, 'sensor.scale': SCALE}
    plain = _late(_run(config_dir, seed))
    raw = _late(_run(config_dir, seed, biased))
    told = _late(_run(config_dir, seed, biased, {'range_offset': BIAS, 'range_scale': SCALE}))
    # uncalibrated: the reading is held where the unbiased one was, so the error gains
    # (d0 - bias) / scale - d0 (-0.167 m; seen -0.141 to -0.155 against +0.008 to +0.023)
    kept = (D0 - BIAS) / SCALE - D0
    assert abs(raw.mean() - (plain.mean() + kept)) <= 0.02
    # calibrated: the readings are the unbiased ones with the noise / scale, same draws
    assert abs(told.mean() - plain.mean()) <= 0.01
    rms_plain, rms_told = (float(np.sqrt(np.mean(e ** 2))) for e in (plain, told))
    assert rms_told <= 1.1 * rms_plain


# -- calibrate: the core fit and the tool -------------------------------------------------

def _synthetic(seed, n=200_000, rate=100.0, offset=0.15, scale=1.02, white=0.024, corr=0.05,
               tau=1.5, spikes=0.01):
    """Return t, reading, reference of a sensor with white + Gauss-Markov noise and spikes."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    ref = 5.0 + 4.0 * np.sin(2.0 * np.pi * t / 40.0)
    rho = math.exp(-1.0 / (rate * tau))
    drive = rng.standard_normal(n) * corr * math.sqrt(1.0 - rho * rho)
    m = np.empty(n)
    m[0] = rng.standard_normal() * corr
    for i in range(1, n):
        m[i] = rho * m[i - 1] + drive[i]
    z = scale * ref + offset + m + rng.standard_normal(n) * white
    up = rng.random(n) < spikes
    z[up] += rng.uniform(0.5, 3.0, int(up.sum()))
    return t, z, ref


@pytest.mark.parametrize('seed', range(3))
def test_calibrate_recovers_a_synthetic_sensor_within_10_percent(seed):
    t, z, ref = _synthetic(seed)
    c = calibrate(t, z, ref, np.full(t.size, 0.46))
    truth = {'offset': 0.15, 'scale': 1.02, 'white_std': 0.024, 'correlated_std': 0.05,
             'std': math.hypot(0.024, 0.05), 'correlation_time': 1.5,
             'correlation_length': 1.5 * 0.46, 'spike_rate': 0.01, 'rate_hz': 100.0}
    for name, value in truth.items():
        assert getattr(c, name) == pytest.approx(value, rel=0.10), name
    assert c.spike_up == 1.0 and c.spike_max <= 3.0 + 0.3


def _white(seed):
    """#42's case: 20 Hz i.i.d. errors (0.04 m), offset, scale, spikes, gaps, a speed column."""
    rng = np.random.default_rng(seed)
    n = 20 * 600
    t = np.arange(n) / 20.0
    ref = 3.0 + 2.0 * np.sin(t / 40.0)
    z = 1.012 * ref + 0.15 + rng.standard_normal(n) * 0.04
    z[rng.random(n) < 0.0025] += 1.2              # spikes
    z[np.arange(n) % 97 == 0] = math.nan          # one row in 97 without a reading
    return t, z, ref, np.full(n, 0.3)


@pytest.mark.parametrize('seed', range(20))
def test_white_noise_is_called_white_not_correlated(seed):
    # seed 3 was "white 0.0000 m + correlated 0.0401 m, time constant 0.000 s" (#42)
    c = calibrate(*_white(seed))
    assert c.white_std == pytest.approx(0.04, rel=0.1)
    assert c.correlated_std < 0.01 and c.correlation_time == 0.0
    assert c.offset == pytest.approx(0.15, abs=0.01) and c.scale == pytest.approx(1.012, abs=2e-3)


@pytest.mark.parametrize('kind', ['white', 'correlated'])
def test_the_snippet_carries_the_gains_for_the_errors_found(tmp_path, kind):
    # the snippet carried no gains: "calibrate, then follow" ended on noisy_uwb's gains
    # whatever the errors (#42); the gains are those of the shipped files, to the digit
    from rangeguide_ros.core.world.calibration import GAINS, GAINS_FROM
    from rangeguide_ros.tools.calibrate import snippet
    t, z, ref = _synthetic(0)[:3] if kind == 'correlated' else _white(0)[:3]
    c = calibrate(t, z, ref)
    assert c.correlated is (kind == 'correlated')
    (tmp_path / 'cal.yaml').write_text(snippet(c, 'x.csv'))
    p = load_params_file(tmp_path / 'cal.yaml')['pursuer']
    shipped = load_params_file(CONFIG.parent / GAINS_FROM[kind])['pursuer']   # config/...
    for name, value in GAINS[kind].items():
        assert p[name] == value == shipped[name], name
    assert p['range_noise_std'] == pytest.approx(c.calibrated_std, abs=1e-4)
    # and the file a user follows with: the snippet over a shipped scenario
    from rangeguide_ros.params.scenario import pursuer_settings_of
    sections = load_params_file(CONFIG / 'noisy_uwb.yaml', {'pursuer': p})
    assert sections['pursuer']['gamma'] == GAINS[kind]['gamma']
    pursuer_settings_of(sections)           # a tree the node builds (no refusal)


def test_calibrate_refuses_data_without_meaning_in_one_line():
    t = np.arange(100) / 10.0
    with pytest.raises(ConfigError, match='increasing'):
        calibrate(t[::-1], t + 1.0, t + 1.0)
    with pytest.raises(ConfigError, match='two distances'):
        calibrate(t, np.full(100, 2.0), np.full(100, 2.0))
    with pytest.raises(ConfigError, match='usable readings'):
        calibrate(t, np.full(100, math.nan), t + 1.0)


def _shared_pair_csv(path, pair='a0-t0'):
    """Write one pair of the shared UWB run as a calibrate CSV; return its columns."""
    sys.path.insert(0, str(DATA / 'uwb_lias'))
    try:
        from derive import load
    finally:
        sys.path.pop(0)
    run = load()
    j = run['pairs'].index(pair)
    ref = np.where(run['truth_valid'], run['true_range'][:, j], np.nan)
    cols = {'t': run['t_arrival'], 'range': run['reading'][:, j], 'reference': ref,
            'speed': run['speed'][:, j]}
    with open(path, 'w', encoding='utf-8') as f:
        f.write('t,range,reference,speed,comment\n')
        for row in zip(*cols.values()):
            f.write(','.join('' if math.isnan(v) else f'{v:.6f}' for v in row) + ',x\n')
    return cols


def _tool(*args):
    return subprocess.run([str(executable('calibrate')), *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_calibrate_on_the_shared_uwb_run_agrees_with_a_direct_computation(tmp_path):
    cols = _shared_pair_csv(tmp_path / 'a0-t0.csv')
    out = _tool(tmp_path / 'a0-t0.csv', '--write', tmp_path / 'cal.yaml',
                '--figure', tmp_path / 'cal.png')
    assert out.returncode == 0, out.stderr
    # direct: least squares of reading on reference, readings within 0.5 m of the
    # median error (the spikes reach 3.3 m), residual std
    z, ref = cols['range'], cols['reference']
    ok = np.isfinite(z) & np.isfinite(ref)
    near = ok & (np.abs(z - ref - np.median((z - ref)[ok])) < 0.5)
    scale, offset = np.polyfit(ref[near], z[near], 1)
    std = float(np.std(z[near] - (scale * ref[near] + offset)))
    p = load_params_file(tmp_path / 'cal.yaml')['pursuer']        # the pursuer takes it
    assert p['range_offset'] == pytest.approx(offset, abs=0.01)
    assert p['range_scale'] == pytest.approx(scale, abs=0.002)
    assert p['range_noise_std'] == pytest.approx(std / scale, rel=0.10)
    assert 'rate 100.0' in out.stdout and (tmp_path / 'cal.png').stat().st_size > 10_000


def test_uwb_multipath_yaml_carries_the_model_calibrate_fits_to_the_shared_run(config_dir):
    # config/uwb_multipath.yaml says its sensor is the shared run's, fitted: keep it so
    sys.path.insert(0, str(DATA / 'uwb_lias'))
    try:
        from derive import load
    finally:
        sys.path.pop(0)
    run = load()
    fits = [calibrate(run['t'], run['reading'][:, j],
                      np.where(run['truth_valid'], run['true_range'][:, j], np.nan),
                      run['speed'][:, j]) for j in range(len(run['pairs']))]

    def median(name):
        return float(np.median([getattr(c, name) for c in fits]))

    params = load_params_file(config_dir / 'uwb_multipath.yaml')
    sensor, pursuer = params['plant'], params['pursuer']
    assert sensor['sensor.noise_std'] == pytest.approx(median('white_std'), rel=0.10)
    assert sensor['sensor.correlated_std'] == pytest.approx(median('correlated_std'), rel=0.10)
    assert sensor['sensor.correlation_length'] == pytest.approx(median('correlation_length'),
                                                                rel=0.10)
    assert sensor['sensor.spike_max'] == pytest.approx(median('spike_max'), rel=0.10)
    # spikes: more than calibrate's median share (a harsher draw), within the pairs' range
    rates = [c.spike_rate for c in fits]
    assert np.median(rates) <= sensor['sensor.spike_probability'] <= max(rates)
    assert pursuer['range_noise_std'] == pytest.approx(median('calibrated_std'), rel=0.10)
    assert sensor['sensor.bias'] == 0.0 and sensor['sensor.scale'] == 1.0     # calibrated


@pytest.mark.slow
@pytest.mark.parametrize('case', ['missing', 'no reference', 'not a number', 'one distance'])
def test_calibrate_refuses_unusable_files_in_one_line(tmp_path, case):
    path = tmp_path / 'in.csv'
    rows = {'no reference': 't,range\n0,1\n',
            'not a number': 't,range,reference\n0,1,1\n0.1,one,1\n',
            'one distance': 't,range,reference\n' + ''.join(f'{i / 10},2.1,2\n'
                                                            for i in range(100))}
    if case != 'missing':
        path.write_text(rows[case])
    out = _tool(path)
    assert out.returncode == 2 and 'Traceback' not in out.stderr, out.stderr
    assert out.stderr.count('\n') == 1, out.stderr


@pytest.mark.slow
@pytest.mark.parametrize('option', ['--write', '--figure'])
def test_calibrate_never_writes_over_its_input(tmp_path, option):
    # `calibrate X.csv --write X.csv` replaced the recording by the 6-line snippet (#43)
    path = tmp_path / 'ref.csv'
    path.write_text('t,range,reference\n' + ''.join(
        f'{i / 20},{2.0 + 0.1 * (i % 30) + 0.01 * (i % 7)},{2.0 + 0.1 * (i % 30)}\n'
        for i in range(400)))
    before = path.read_bytes()
    (tmp_path / 'link.csv').symlink_to(path)
    for target in (path, tmp_path / 'link.csv', tmp_path / '.' / 'ref.csv'):
        out = _tool(path, option, target)
        assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
        assert 'is the input' in out.stderr
        assert path.read_bytes() == before


def test_a_csv_with_a_byte_order_mark_and_crlf_reads_as_any_other(tmp_path):
    # Excel's "CSV UTF-8" starts with a BOM: "no column t in the header ['\ufefft', ...]" (#43)
    from rangeguide_ros.core.tables import read_columns
    text = 't,range,reference\r\n0,2.1,2.0\r\n0.05,2.2,2.1\r\n'
    plain, marked = tmp_path / 'plain.csv', tmp_path / 'marked.csv'
    plain.write_bytes(text.replace('\r\n', '\n').encode())
    marked.write_bytes(b'\xef\xbb\xbf' + text.encode())
    a = read_columns(plain, ('t', 'range', 'reference'))
    b = read_columns(marked, ('t', 'range', 'reference'))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_the_residual_panel_is_scaled_to_the_residuals_with_the_spikes_marked():
    # the +1.2 m spikes squeezed the residuals into a strip (#42)
    from rangeguide_ros.app.figures import plt
    from rangeguide_ros.tools.calibrate import residual_figure
    t, z, ref, speed = _white(1)
    c = calibrate(t, z, ref, speed)
    fig = residual_figure({'range': z, 'reference': ref}, c)
    try:
        left = fig.axes[0]
        low, high = left.get_ylim()
        assert high == pytest.approx(6 * c.std) and low == pytest.approx(-6 * c.std)
        residual, spikes = left.lines
        assert spikes.get_marker() == '^' and len(spikes.get_xdata()) > 10
        assert np.nanmax(np.abs(residual.get_ydata())) <= high
    finally:
        plt.close(fig)
