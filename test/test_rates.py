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

"""Failure rates with confidence (core/analysis/rates.py, ``montecarlo PARAMS...``)."""

import dataclasses
import json
import math
from pathlib import Path
import subprocess

from conftest import CONFIG, executable, shortened
import numpy as np
import pytest
from rangeguide_ros.core.analysis.rates import (clopper_pearson_upper, detection_time,
                                                escape_distance, judge_run)
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file


@pytest.mark.parametrize('k,n,upper', [
    (0, 10_000, 2.9952e-4),     # 1 - 0.05 ** (1 / n): the bar of 3e-4
    (0, 10, 0.2589),
    (1, 10, 0.3942),            # tables of the one-sided Clopper-Pearson bound
    (5, 100, 0.10225),
    (10, 10, 1.0),
])
def test_the_clopper_pearson_upper_bound_matches_its_tables(k, n, upper):
    assert clopper_pearson_upper(k, n) == pytest.approx(upper, rel=2e-3)


@pytest.mark.parametrize('k,n', [(1, 10), (5, 100), (3, 2000)])
def test_at_the_bound_the_binomial_cdf_is_five_percent(k, n):
    p = clopper_pearson_upper(k, n)
    cdf = sum(math.comb(n, i) * p ** i * (1 - p) ** (n - i) for i in range(k + 1))
    assert cdf == pytest.approx(0.05, rel=1e-6)


def test_the_upper_bound_holds_its_coverage_over_simulated_counts():
    # the bound is exact: over many binomial draws the true p lies below it >= 95 % of times
    rng = np.random.default_rng(3)
    p, n = 0.02, 200
    counts = rng.binomial(n, p, size=400)
    covered = np.mean([clopper_pearson_upper(int(k), n) >= p for k in counts])
    assert covered >= 0.95


def test_bad_counts_are_refused():
    with pytest.raises(ValueError):
        clopper_pearson_upper(3, 2)
    with pytest.raises(ValueError):
        clopper_pearson_upper(0, 0)


def test_a_run_is_judged_for_collision_loss_and_runaway():
    r = simulate(dataclasses.replace(scenario_from_file(CONFIG / 'paper_steady.yaml'),
                                     duration=80.0))
    ok = judge_run(r, 0.5)
    assert not (ok.collision or ok.lost or ok.runaway) and ok.settle_time < 80.0
    near = dataclasses.replace(r, d=np.minimum(r.d, np.where(r.t > 70.0, 0.4, np.inf)))
    assert judge_run(near, 0.5).collision and judge_run(near, 0.5).nearest == 0.4
    lost = dataclasses.replace(r, d=np.where(r.t > 70.0, r.d + 1.5, r.d))
    assert judge_run(lost, 0.5).lost and not judge_run(lost, 0.5).runaway
    away = dataclasses.replace(r, d=r.d + np.where(r.t > 70.0, 20.0, 0.0))
    assert judge_run(away, 0.5).runaway
    # crossing d0 on the way in is not settling: a 1.5 m overshoot after it is no loss
    t = r.t
    cross = np.where(t < 10.0, 12.0 - t, np.where(t < 30.0, 2.0 + 1.5 * np.sin(
        np.pi * (t - 10.0) / 20.0), 2.0))
    crossing = dataclasses.replace(r, d=cross)
    v = judge_run(crossing, 0.5)
    assert not v.lost and 29.0 < v.settle_time <= 30.0        # back within 0.1 m


def test_lost_is_beyond_the_lost_band_at_the_end_or_never_within_the_tolerance():
    # "lost" was "never 10 s in a row within 0.1 m, or beyond 1 m after that": a run
    # tracking at the sensor's own error was lost, a settled run straying to 1 m was not
    from rangeguide_ros.core.analysis.rates import Judgement
    r = simulate(dataclasses.replace(scenario_from_file(CONFIG / 'paper_steady.yaml'),
                                     duration=150.0))
    t, d0 = r.t, r.scenario.law.d0
    base = judge_run(r, 0.5)
    assert not base.lost and base.within and base.tail_error < 0.1
    # settled, then 1.5 m away and back before the last 50 s: no loss (it was one before)
    early = dataclasses.replace(r, d=np.where((t > 60.0) & (t < 80.0), d0 + 1.5, r.d))
    assert not judge_run(early, 0.5).lost
    # 1.2 m away within the last 50 s: lost; 0.9 m: not
    for offset, lost in ((1.2, True), (0.9, False)):
        late = dataclasses.replace(r, d=np.where((t > 120.0) & (t < 125.0), d0 + offset, r.d))
        v = judge_run(late, 0.5)
        assert v.lost is lost and v.tail_error == pytest.approx(offset)
    # tracking 0.15 m off from the start (never within 0.1 m): lost, never within; with
    # a tolerance of 0.2 m (a file's own) the same run is settled and kept
    off = dataclasses.replace(r, d=np.full_like(r.d, d0 + 0.15))
    v = judge_run(off, 0.5)
    assert v.lost and not v.within and v.settle_time == math.inf
    wide = judge_run(off, 0.5, Judgement(tolerance=0.2))
    assert not wide.lost and wide.within and wide.settle_time == 0.0
    # a band the user sets: 0.9 m away at the end is lost beyond 0.5 m
    late = dataclasses.replace(r, d=np.where(t > 140.0, d0 + 0.9, r.d))
    assert judge_run(late, 0.5, Judgement(lost_band=0.5)).lost


def test_the_rates_draw_the_files_own_target_model_beside_the_searched_families():
    from rangeguide_ros.core.analysis.falsify import FILE_MODEL, scenario_of, search_space
    from rangeguide_ros.core.analysis.rates import RATE_FAMILIES, rate_candidates
    from rangeguide_ros.params.scenario import bounds_from_params, load_params_file
    drawn = rate_candidates(400, 3)
    counts = {f: sum(c.family == f for c in drawn) for f in RATE_FAMILIES}
    assert FILE_MODEL in RATE_FAMILIES and all(40 <= k <= 140 for k in counts.values()), counts
    params = load_params_file(CONFIG / 'noisy_uwb.yaml')
    base = scenario_from_file(CONFIG / 'noisy_uwb.yaml')
    space = search_space(base, bounds_from_params(params))
    own = next(c for c in drawn if c.family == FILE_MODEL)
    s = scenario_of(space, own)
    assert s.target_model == 'sinusoidal' == base.target_model
    assert dict(s.target_settings) == dict(base.target_settings)
    assert s.target_start.v == pytest.approx(0.15) and s.sensor_seed == own.seed
    r = math.hypot(s.target_start.x, s.target_start.y)
    assert space.r_range[0] <= r <= space.r_range[1]


def test_the_least_start_distance_is_the_half_turn_and_the_targets_closing():
    assert escape_distance(0.5, 0.5, 1.0, 0.15) == pytest.approx(0.5 + 1.0 + 0.15 * math.pi)
    assert escape_distance(0.5, 0.5, 1.0, 0.15, 0.2) == pytest.approx(
        0.5 + 1.0 + 0.15 * math.pi + 2 * 0.65 * 0.2)      # two 5 Hz periods at 0.65 m/s


def test_noise_lengthens_the_time_before_d_dot_has_a_sign():
    # a straight-line fit over t: slope std noise * sqrt(12 T) / t^1.5; resolved at half the
    # closing speed. robot.yaml (told 0.1 m at 50 Hz, closing 0.4 m/s): 0.39 s, not 0.04 s
    t = detection_time(0.4, 0.02, 0.1)
    assert 0.1 * math.sqrt(12 * 0.02) / t ** 1.5 == pytest.approx(0.2)
    assert t == pytest.approx(0.391, abs=1e-3)
    assert detection_time(0.4, 0.02, 0.0) == 0.04 and detection_time(0.4, 0.0, 0.1) == 0.0
    assert detection_time(0.65, 0.2, 0.05) == pytest.approx(0.4)   # 5 Hz: two periods
    assert escape_distance(0.5, 0.3, 1.0, 0.1, 0.02, 0.1) == pytest.approx(
        0.5 + 0.6 + 0.1 * math.pi + 0.4 * t)        # 1.571 m: falsify found 0.499 m from 1.43


@pytest.mark.slow
def test_montecarlo_reports_rates_of_a_users_params_file(tmp_path):
    run = subprocess.run([str(executable('montecarlo')), str(CONFIG / 'paper_steady.yaml'),
                          '--runs', '4', '--falsify-runs', '2', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert 'collision 0/4 (95 % upper 0.53)' in run.stdout     # 1 - 0.05 ** (1 / 4)
    row, = json.loads((tmp_path / 'rates.json').read_text())
    assert row['runs'] == 4 and row['runaway']['count'] == 0
    assert 0 <= row['lost']['never_within'] <= row['lost']['count']
    assert row['lost']['tolerance'] == 0.05          # paper_steady: an ideal sensor
    assert row['settle_time']['settled'] + row['settle_time']['never'] == 4
    assert row['start_distances'][0] >= row['min_separation']
    assert row['falsifier']['runs'] == 2
    assert row['where'] == 'this process' and row['wall_s'] > 0.0   # what bench/RESULTS shows


@pytest.mark.slow
@pytest.mark.parametrize('stop, code', [('SIGINT', 130), ('SIGTERM', 143)])
def test_montecarlo_stopped_by_ctrl_c_keeps_the_runs_that_finished(tmp_path, stop, code):
    # Ctrl-C during a file's runs dropped all of them: hours of a 10 000-run job lost;
    # SIGTERM (kill, or a job started in the background, which ignores Ctrl-C) killed it
    import signal
    from conftest import read_until
    given = shortened('paper_steady.yaml', tmp_path / 'given', 15.0)   # batches end soon
    proc = subprocess.Popen([str(executable('montecarlo')), str(given),
                             '--runs', '20000', '--falsify-runs', '0', '--out', str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            # a suite run in the background passes SIGINT on ignored
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        seen = read_until(proc, proc.stderr, 'runs: ')      # a progress line: some finished
        assert 'runs: ' in seen, seen
        proc.send_signal(getattr(signal, stop))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    out, err = out.decode(), err.decode()
    assert proc.returncode == code and 'Traceback' not in err, err[-2000:]
    row, = json.loads((tmp_path / 'rates.json').read_text())
    assert row['interrupted'] is True and 1 <= row['runs'] < 20000
    from rangeguide_ros.core.analysis.rates import clopper_pearson_upper
    for name in ('collision', 'lost', 'runaway'):      # over the runs that finished
        k = row[name]['count']
        assert row[name]['upper95'] == pytest.approx(clopper_pearson_upper(k, row['runs']))
    assert 'of 20000 runs of' in err and '(interrupted)' in out
    assert 'falsifier' not in row


def test_montecarlo_stopped_in_its_falsifier_search_keeps_every_run(monkeypatch):
    # all N runs finished, then Ctrl-C in the short search after them lost the N runs too
    from rangeguide_ros.app.parallel import Runner
    from rangeguide_ros.tools import montecarlo

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(montecarlo, 'cross_entropy', stopped)
    with Runner(1) as runner:
        with pytest.raises(montecarlo.RatesInterrupted) as stop:
            montecarlo.rates_of(CONFIG / 'paper_steady.yaml', 2, runner, falsify_runs=2)
    assert stop.value.row['runs'] == 2 and 'falsifier' not in stop.value.row


def test_montecarlo_says_what_lost_means_and_gives_the_settling_times():
    # the rates said "lost" without saying of what, and no settling time at all
    from types import SimpleNamespace
    from rangeguide_ros.core.analysis.rates import Judgement, RunVerdict
    from rangeguide_ros.tools.montecarlo import _rates_row, format_rates, lost_split

    def run(lost, settle, worst, within=True):
        return RunVerdict(collision=False, lost=lost, runaway=False, nearest=1.5,
                          settle_time=settle, worst_after_settle=worst, farthest=1.0,
                          tail_error=0.1, within=within)

    verdicts = [run(True, math.inf, math.nan, False), run(True, 30.0, 1.4),
                run(False, 20.0, 0.3), run(False, math.inf, math.nan), run(False, 40.0, 0.2)]
    row = _rates_row(Path('x.yaml'), verdicts, SimpleNamespace(r_range=(2.0, 17.0)), 0.5,
                     SimpleNamespace(where='this process'), 0.0, Judgement(tolerance=0.05))
    assert row['lost']['count'] == 2 and row['lost']['never_within'] == 1
    assert row['lost']['tolerance'] == 0.05 and row['lost']['band'] == 1.0
    assert row['settle_time']['settled'] == 3 and row['settle_time']['never'] == 2
    assert row['settle_time']['p50'] == 30.0 and row['settle_time']['max'] == 40.0
    text = format_rates(row)
    assert f'lost 2/5 (95 % upper {clopper_pearson_upper(2, 5):.2g}; 1 never within 0.05 m)' \
        in text
    assert 'lost: |d - d0| > 1 m in the last 50 s, or never within 0.05 m' in text
    assert 'settling (10 s within the tolerance): 3 of 5 runs, p50 30.0 s' in text
    clean = _rates_row(Path('x.yaml'), verdicts[2:3], SimpleNamespace(r_range=(2.0, 17.0)),
                       0.5, SimpleNamespace(where='this process'), 0.0)
    assert 'lost 0/1 (95 % upper 0.95)' in format_rates(clean)
    # rows under the earlier definitions (bench/rates) say which they are
    assert lost_split({'count': 5, 'never_settled': 4}) == \
        '; 4 never settled (earlier definition)'
    assert lost_split({'count': 0, 'never_settled': 0}) == ' (earlier definition)'
    assert lost_split({'count': 2}) == '; not split (earlier definition)'
    assert lost_split({'count': 0}) == ' (earlier definition)'


def test_montecarlo_seed_draws_other_runs_and_the_same_seed_the_same(capsys):
    # montecarlo had no --seed: any rerun repeated the first N draws of the committed sweep
    from rangeguide_ros.tools import montecarlo
    rows = {}
    for seed in (0, 7, 7):
        assert montecarlo.main([str(CONFIG / 'paper_steady.yaml'), '--runs', '3',
                                '--falsify-runs', '0', '--seed', str(seed)]) == 0
        out = capsys.readouterr().out
        rows.setdefault(seed, []).append(out.split('nearest')[1].split('\n')[0])
    assert rows[7][0] == rows[7][1] and rows[0][0] != rows[7][0], rows


def test_a_drawn_run_replays_bit_for_bit_through_the_case_montecarlo_writes(tmp_path):
    # #41: a run drawn by montecarlo --seed S is written as a case; simulate of it is that
    # run, array by array, for a draw of every family (the file's own target model too);
    # noisy_uwb: the sensor's noise from the draw's seed, kalman_turn, the gate
    from rangeguide_ros.core.analysis.falsify import scenario_of
    from rangeguide_ros.core.analysis.rates import RATE_FAMILIES, rate_candidates
    from rangeguide_ros.tools.montecarlo import rate_space, write_draw
    path, seed = CONFIG / 'noisy_uwb.yaml', 3
    _, space, limit = rate_space(path)
    drawn = rate_candidates(80, seed)
    first = {c.family: k for k, c in reversed(list(enumerate(drawn)))}
    assert set(first) == set(RATE_FAMILIES)
    for family, k in sorted(first.items()):
        run = simulate(scenario_of(space, drawn[k]))
        case = write_draw(path, seed, k, tmp_path)
        assert case.name == f'{path.stem}_seed{seed}_draw{k}.yaml'
        again = simulate(scenario_from_file(case))
        for array in ('t', 'pursuer', 'target', 'd', 'z', 'd_hat', 'd_dot_hat', 'sigma', 'u'):
            assert np.array_equal(getattr(run, array), getattr(again, array),
                                  equal_nan=True), (family, k, array)
        assert judge_run(run, limit) == judge_run(again, limit)


def test_a_drawn_run_of_a_matrix_case_is_written_and_replays_bit_for_bit(tmp_path, capsys):
    # montecarlo --case printed "--write-case K writes one as a case" and then refused
    # --write-case without PARAMS; a lagged plant: drifting odometry from the draw's seed
    from rangeguide_ros.core.analysis.falsify import scenario_of
    from rangeguide_ros.core.analysis.rates import rate_candidates
    from rangeguide_ros.tools import montecarlo
    name = 's0.05@20/steady/d0=2/table1/lag0.1'
    # --runs 0: the draw alone, no sweep first (a 10 000-run sweep names draw 9878)
    assert montecarlo.main(['--case', name, '--runs', '0', '--seed', '3', '--write-case', '1',
                            '--out-dir', str(tmp_path)]) == 0
    case = tmp_path / 's0.05@20_steady_d0=2_table1_lag0.1_seed3_draw1.yaml'
    assert capsys.readouterr().out == f'{name}: draw 1 written: {case}\n'
    assert not (tmp_path / 'rates.json').exists()
    assert case.read_text().startswith(f'# Draw 1 of montecarlo --seed 3 for matrix case {name}')
    _, space, limit = montecarlo.rate_space(name)
    run = simulate(scenario_of(space, rate_candidates(2, 3)[1]))
    again = simulate(scenario_from_file(case))
    assert again.scenario.odometry.enabled and again.scenario.odometry.gyro_bias != 0.0
    for array in ('t', 'pursuer', 'target', 'd', 'z', 'd_hat', 'd_dot_hat', 'sigma', 'u'):
        assert np.array_equal(getattr(run, array), getattr(again, array), equal_nan=True), array
    assert judge_run(run, limit) == judge_run(again, limit)


def test_montecarlo_names_its_failed_draws_and_writes_the_one_asked(tmp_path, capsys):
    from rangeguide_ros.tools import montecarlo
    args = [str(CONFIG / 'paper_steady.yaml'), '--runs', '3', '--falsify-runs', '0',
            '--seed', '3', '--out-dir', str(tmp_path)]
    assert montecarlo.main(args + ['--write-case', '2', '--write-case', '0']) == 0
    out = capsys.readouterr().out
    row, = json.loads((tmp_path / 'rates.json').read_text())
    assert set(row['failed_draws']) == {'collision', 'lost', 'runaway'}
    assert len(row['failed_draws']['lost']) == row['lost']['count']
    for k in (0, 2):
        case = tmp_path / f'paper_steady_seed3_draw{k}.yaml'
        assert f'draw {k} written: {case}' in out and case.with_suffix('.csv').is_file()
        assert case.read_text().startswith(f'# Draw {k} of montecarlo --seed 3 for ')
    for bad, said in ((['--write-case', '-1'], 'must be >= 0'),
                      (['--runs', '0'], '--runs 0 is for --write-case')):
        with pytest.raises(SystemExit) as stop:
            montecarlo.main(args + bad)
        assert stop.value.code == 2 and said in capsys.readouterr().err
    # a draw beyond --runs is written too: the draws of a seed do not depend on --runs
    assert montecarlo.main(args + ['--write-case', '5']) == 0
    assert (tmp_path / 'paper_steady_seed3_draw5.yaml').is_file()


def test_montecarlo_gives_the_rates_of_a_matrix_case(tmp_path, capsys):
    # --case: the matrix case's default estimate drawn as a params file's would be, its
    # row named by the case; the same verdicts as each drawn run simulated alone
    from rangeguide_ros.core.analysis.rates import (Judgement, rate_candidates,
                                                    run_verdict)
    from rangeguide_ros.tools import montecarlo
    name = 's0.05@20/steady/d0=2/table1/ideal'
    assert montecarlo.main(['--case', name, '--runs', '6', '--falsify-runs', '0',
                            '--out-dir', str(tmp_path)]) == 0
    row, = json.loads((tmp_path / 'rates.json').read_text())
    assert row['case'] == name and 'params' not in row and row['runs'] == 6
    assert row['lost']['tolerance'] == 0.1                    # the case's noisy sensor
    _, space, limit = montecarlo.rate_space(name)
    alone = [run_verdict(space, limit, Judgement(0.1), c) for c in rate_candidates(6, 0)]
    assert row['nearest'] == min(v.nearest for v in alone)
    assert row['farthest'] == max(v.farthest for v in alone)
    assert name in capsys.readouterr().out
    assert montecarlo.main(['--case', 'no/such/case', '--runs', '2']) == 2
    assert 'no such matrix case' in capsys.readouterr().err
