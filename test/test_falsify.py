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

"""The theory tools on the user's real loop: scripted targets, falsify, check's sampled verdict."""

import dataclasses
import json
import math
import signal
import subprocess
import sys
import time

from conftest import CONFIG, executable, isolate_dds, node_env, shortened
import numpy as np
import pytest
from rangeguide_ros.app.cases import write_case
from rangeguide_ros.core.analysis.falsify import (Candidate, cross_entropy, evaluate, FAMILIES,
                                                  least_start_distance, search_space)
from rangeguide_ros.core.analysis.rates import escape_distance
from rangeguide_ros.core.analysis.sampled import sampling_band
from rangeguide_ros.core.analysis.theory import Bounds, check
from rangeguide_ros.core.errors import ConfigError
from rangeguide_ros.core.kinematics import UnicycleLimits, UnicycleState
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.core.world.targets import (make_target_model, read_script, run_length,
                                               Scripted, write_script)
from rangeguide_ros.params.scenario import (load_params_file, scenario_from_file,
                                            scenario_from_params, target_model_from_params)
from rangeguide_ros.tools import check as check_cli
from rangeguide_ros.tools import falsify as falsify_cli
from rangeguide_ros.tools.check import bounds_from_params

LIMITS = UnicycleLimits(0.15, 0.5, 0.0)
HERE, AWAY = UnicycleState(0.0, 0.0, 0.3), UnicycleState(3.0, 0.0, 0.0)


# -- target models --------------------------------------------------------------------------
def test_the_adversaries_steer_by_the_pursuer():
    mimic = make_target_model('mimic', LIMITS, gain=1.0)
    assert mimic.command(0.0, AWAY, HERE) == (0.15, pytest.approx(0.3))   # its heading
    cut = make_target_model('cut_inside', LIMITS, gain=1.0)
    assert cut.command(0.0, UnicycleState(3.0, 0.0, 0.5), HERE)[1] == pytest.approx(
        math.pi - 0.5)                                                      # towards it
    slow = make_target_model('evasive', LIMITS, speed_fraction=0.5, offset=0.1, gain=1.0)
    assert slow.command(0.0, AWAY, HERE) == (0.075, pytest.approx(0.1))    # away, + offset
    with pytest.raises(ConfigError):
        make_target_model('mimic', LIMITS, speed_fraction=1.5)


def test_a_scripted_target_holds_each_command_from_its_start(tmp_path):
    model = Scripted(LIMITS, times=[0.0, 1.0, 2.5], speeds=[0.1, 0.0, 0.15],
                     turn_rates=[0.2, -0.2, 0.0])
    got = [model.command(t, AWAY, HERE) for t in (0.0, 0.999, 1.0 - 1e-9, 1.0, 2.49, 2.5, 9.0)]
    assert got == [(0.1, 0.2), (0.1, 0.2), (0.0, -0.2), (0.0, -0.2), (0.0, -0.2),
                   (0.15, 0.0), (0.15, 0.0)]
    table = tmp_path / 't.csv'
    times, speeds, turns = [0.1 / 3, 0.2], [math.pi / 10, 0.0], [-1 / 7, 1e-300]
    write_script(table, times, speeds, turns)
    assert read_script(table) == {'times': times, 'speeds': speeds, 'turn_rates': turns}
    rows = run_length([0, 1, 2, 3], [1, 1, 2, 2], [0, 0, 0, 1])
    assert rows == ([0, 2, 3], [1, 2, 2], [0, 0, 1])
    for text, what in (('t,speed\n', 'start with'), ('t,speed,turn_rate\n1,2\n', ':2:'),
                       ('t,speed,turn_rate\n1,2,x\n', 'three numbers')):
        table.write_text(text)
        with pytest.raises(ConfigError, match=what):
            read_script(table)
    with pytest.raises(ConfigError, match='strictly increasing'):
        Scripted(LIMITS, times=[0.0, 0.0], speeds=[0, 0], turn_rates=[0, 0])
    with pytest.raises(ConfigError, match='cannot read'):
        read_script(tmp_path / 'none.csv')


def test_a_scripted_params_file_without_its_table_is_one_line(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/target_sim:\n  ros__parameters:\n    model: scripted\n')
    from rangeguide_ros.tools.simulate import main
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'scripted.path' in err


# -- check: the sampled loop ---------------------------------------------------------------
def test_the_sampling_band_is_derived_and_scales_with_the_period():
    b = Bounds(0.5, 1.0, 0.45, 0.1, 0.0, 0.02, 1.0, 4.0)
    assert sampling_band(b, 0.02) == pytest.approx(0.02 * (0.5 + 0.045) / 0.04)
    assert sampling_band(b, 0.005) == pytest.approx(sampling_band(b, 0.02) / 4)


def test_check_on_the_fast_target_fails_the_sampled_loop_at_50_hz_not_at_200(capsys):
    assert check_cli.main([str(CONFIG / 'fast_target.yaml'), '--json']) == 1
    fifty = json.loads(capsys.readouterr().out)
    assert fifty['holds'] is True                     # the paper's conditions hold
    s = fifty['sampled']
    assert s['holds'] is False and s['band'] > 0.1 and s['tolerance'] == 0.1
    assert s['band'] == pytest.approx(0.2725, abs=1e-4)
    assert s['simulated_band'] > 0.1                  # the simulation agrees: beyond 0.1 m
    assert s['worst_target'].startswith('mimic')
    assert check_cli.main([str(CONFIG / 'fast_target_200hz.yaml'), '--json']) == 0
    fast = json.loads(capsys.readouterr().out)
    assert fast['holds'] is True and fast['sampled']['holds'] is True
    assert fast['sampled']['band'] == pytest.approx(0.0681, abs=1e-4)
    assert fast['sampled']['simulated_band'] < s['simulated_band'] / 2


def test_check_on_the_paper_steady_file_holds_both_verdicts(capsys, monkeypatch):
    # the second check takes the first one's simulations (the same file: the same
    # deterministic runs) and judges them against its own tolerance
    from rangeguide_ros.core.analysis import sampled
    first, runs = [], sampled.simulated_band

    def once(*args, **kwargs):
        first.append(runs(*args, **kwargs) if not first else first[0])
        return first[-1]
    monkeypatch.setattr(sampled, 'simulated_band', once)
    assert check_cli.main([str(CONFIG / 'paper_steady.yaml')]) == 0
    out = capsys.readouterr().out
    assert 'Corollary 3.1' in out and 'holds on the tested adversaries.' in out
    assert 'NOT' not in out
    assert check_cli.main([str(CONFIG / 'paper_steady.yaml'), '--band', '0.001']) == 1
    assert 'does NOT hold' in capsys.readouterr().out
    with pytest.raises(SystemExit, match='2'):
        check_cli.main([str(CONFIG / 'paper_steady.yaml'), '--band', '-1'])
    assert len(first) == 2 and first[0] is first[1]


# -- falsify -------------------------------------------------------------------------------
def test_starts_meet_condition_6_when_the_theorem_can_hold():
    b = Bounds(0.5, 1.0, 0.15, 0.5, 0.01, 0.3, 0.83, 7.0)
    need = least_start_distance(b)
    assert check(Bounds(**{**b.__dict__, 'd_init': need})).holds
    assert not check(Bounds(**{**b.__dict__, 'd_init': need * 0.99})).holds
    assert least_start_distance(Bounds(0.5, 1.0, 0.15, 0.5, 0.0, 0.3, 0.83, 2.0)) is None


def _space(name):
    params = load_params_file(CONFIG / name)
    return search_space(scenario_from_params(params), bounds_from_params(params))


def _short(space, duration=60.0):
    """Return the same space with 60 s runs: for tests of the machinery, not of the loop."""
    return dataclasses.replace(space, base=dataclasses.replace(space.base, duration=duration))


def test_every_candidate_stays_within_the_declared_bounds():
    space = _short(_space('paper_maneuver.yaml'))
    rng = np.random.default_rng(4)
    for family in FAMILIES:
        c = Candidate(family, tuple(rng.uniform(0, 1, 19)), 7)
        from rangeguide_ros.core.analysis.falsify import scenario_of
        r = simulate(scenario_of(space, c))
        speed = np.abs(np.diff(np.unwrap(r.target[:, 2]))) / np.diff(r.t)
        assert r.target[:, 3].max() <= 0.15 + 1e-12 and speed.max() <= 0.5 + 1e-9
        assert space.r_range[0] - 1e-9 <= math.hypot(*r.target[0, :2]) <= space.r_range[1]


@pytest.mark.slow
def test_the_search_is_the_same_on_worker_processes():
    from rangeguide_ros.app.parallel import Runner
    space = _short(_space('paper_steady.yaml'), 30.0)
    here = cross_entropy(space, lambda b: [evaluate(space, c) for c in b], population=5,
                         generations=2, seed=5)
    with Runner(2) as runner:
        there = cross_entropy(space, lambda b: runner.run(evaluate, b, space), population=5,
                              generations=2, seed=5)
    assert here.evaluated == there.evaluated and len(here.evaluated) == 10


@pytest.mark.slow
def test_falsify_says_when_a_run_comes_closer_than_min_separation_and_exits_1(tmp_path):
    # a min_separation just below d0: the noisy loop's steady wander around d0 crosses it
    import yaml
    tree = yaml.safe_load((CONFIG / 'noisy_uwb.yaml').read_text())
    tree['/**/pursuer']['ros__parameters']['min_separation'] = 1.99
    case = tmp_path / 'tight.yaml'
    case.write_text(yaml.safe_dump(tree))
    out = subprocess.run([str(executable('falsify')), str(case), '--population', '2',
                          '--generations', '1', '--objective', 'nearest'],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 1, out.stdout + out.stderr[-2000:]
    line = next(x for x in out.stdout.splitlines() if 'every run' in x)
    assert 'closer than min_separation 1.99 m' in line and '(0 closer' not in line, line


@pytest.mark.slow
def test_falsify_writes_a_case_that_simulate_replays_exactly(tmp_path):
    # runs of 50 s: the search, the case and its replay are the same at any horizon
    given = shortened('paper_maneuver.yaml', tmp_path / 'given', 50.0)
    out = subprocess.run([str(executable('falsify')), str(given),
                          '--population', '3', '--generations', '2', '--out', str(tmp_path),
                          '--json', '--workers', '2'], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    found = json.loads(out.stdout)
    assert found['runs'] == 6 and found['family'] in FAMILIES
    assert abs(found['replayed_value'] - found['value']) <= 1e-6
    # every run judged for separation and runaway, from starts the pursuer can escape
    assert found['closer_than_min_separation'] == 0 and found['runaways'] == 0
    assert found['nearest_of_all'] >= found['min_separation'] == 0.5
    assert found['start_distances'][0] >= escape_distance(0.5, 0.5, 1.0, 0.15, 1 / 50, 0.01) - 1e-9
    case = tmp_path / 'paper_maneuver_worst.yaml'
    assert '    duration: 50.0' in case.read_text()
    sim = subprocess.run([str(executable('simulate')), str(case), '--json'],
                         capture_output=True, text=True, timeout=300)
    assert sim.returncode == 0, sim.stderr[-2000:]
    again = json.loads(sim.stdout)['paper_maneuver_worst']['steady_max']
    assert abs(again - found['value']) <= 1e-6
    # the live trio's target_sim builds the same scripted target from the written file
    params = load_params_file(case)['target_sim']
    model = target_model_from_params(params)
    table = read_script(case.parent / params['scripted.path'])
    assert isinstance(model, Scripted) and list(model.times) == table['times']
    # and the live trio (lockstep simulated time over DDS) replays the case: the first 20 s
    short = tmp_path / 'short.yaml'
    short.write_text(case.read_text().replace('    duration: 50.0', '    duration: 20.0'))
    metrics = tmp_path / 'live.json'
    live = subprocess.run([str(executable('trio')), '--metrics-json', str(metrics),
                           '--ros-args', '--params-file', str(short), '-p', 'use_sim_time:=true'],
                          env=node_env(isolate_dds(35)), capture_output=True, text=True,
                          timeout=300)
    assert live.returncode == 0, live.stderr[-2000:]
    offline = simulate(scenario_from_file(short)).metrics(0.05)
    assert abs(json.loads(metrics.read_text())['steady_max'] - offline.steady_max) <= 1e-9


@pytest.mark.slow
def test_falsify_finds_the_sampling_offset_of_the_fast_target():
    # the case: the paper's conditions hold, yet the sampled loop holds an offset
    # of 0.15-0.17 m against a target that copies the pursuer's heading. The search's
    # first generation (each family's plain setting: 4 runs of 3000 s, the time the loop
    # needs from a 47 m start) already finds it; `make bench` runs the default search
    # (16 x 8) and reports what it finds.
    space = _space('fast_target.yaml')
    assert space.meets_6 and space.r_range[0] > 40.0
    from rangeguide_ros.app.parallel import Runner
    with Runner(2) as runner:
        result = cross_entropy(space, lambda b: runner.run(evaluate, b, space), population=4,
                               generations=1, seed=2)
    found = result.best
    assert sorted(c.family for c, _ in result.evaluated) == sorted(FAMILIES)
    # beyond the file's tolerance (0.1 m), which the paper's conditions hold with exact d'
    assert found[0].family == 'mimic' and found[1].value > 0.1, found
    assert all(o.value < found[1].value for c, o in result.evaluated if c.family != 'mimic')


@pytest.mark.slow
def test_falsify_stops_on_ctrl_c_and_prints_the_worst_so_far(tmp_path):
    # a job started in the background inherits SIGINT ignored (Python then keeps it so):
    # the child gets the default disposition back, as a terminal's foreground job has it
    given = shortened('paper_maneuver.yaml', tmp_path / 'given', 30.0)   # a progress line soon
    proc = subprocess.Popen([str(executable('falsify')), str(given),
                             '--workers', '2', '--out', str(tmp_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    line = ''
    while 'runs:' not in line and time.monotonic() < deadline:
        line = proc.stderr.readline()         # the first progress line: some runs are done
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    assert 'interrupted' in err and 'Traceback' not in err
    assert 'worst found after' in out and (tmp_path / 'paper_maneuver_worst.yaml').exists()


@pytest.mark.slow
def test_without_a_scheduler_nothing_of_dask_is_imported(tmp_path):
    given = shortened('paper_steady.yaml', tmp_path, 20.0)
    code = ('import sys\nfrom rangeguide_ros.tools import falsify, montecarlo\n'
            f'falsify.main([{str(given)!r}, "--population", "2", '
            '"--generations", "1"])\n'
            'montecarlo.evidence("x", montecarlo.EVIDENCE_SETS["steady_table_I"], 2, '
            'falsify_runs=2)\n'
            'print(sorted(m for m in sys.modules if m.split(".")[0] in ("dask", "distributed")))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == '[]'


@pytest.mark.slow
def test_a_dask_cluster_gives_the_single_process_results():
    from distributed import LocalCluster
    from rangeguide_ros.app.parallel import Runner
    from rangeguide_ros.tools.montecarlo import EVIDENCE_SETS, evidence
    b = EVIDENCE_SETS['fast_pursuer_d0_4']
    space = _short(_space('paper_steady.yaml'), 30.0)
    # the evidence's batch chunks and a search, each on the cluster (the evidence's own
    # search is the same cross_entropy through the same runner: not run twice)
    alone = evidence('x', b, 4, seed=2, falsify_runs=0)
    here = cross_entropy(space, lambda c: [evaluate(space, x) for x in c], population=2,
                         generations=2, seed=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        with Runner(scheduler=cluster.scheduler_address) as runner:
            assert runner.where.startswith('Dask')
            spread = evidence('x', b, 4, seed=2, falsify_runs=0, runner=runner)
            there = cross_entropy(space, lambda c: runner.run(evaluate, c, space),
                                  population=2, generations=2, seed=1)
    assert spread == alone and here.evaluated == there.evaluated


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_line(capsys, monkeypatch):
    from rangeguide_ros.app import parallel
    monkeypatch.setattr(parallel, 'CONNECT_TIMEOUT', 1.0)      # 10 s by default
    assert falsify_cli.main([str(CONFIG / 'paper_steady.yaml'), '--scheduler',
                             'tcp://127.0.0.1:9']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'cannot reach the Dask scheduler' in err


def test_scenario_from_a_written_case_keeps_the_users_loop(tmp_path):
    space = _space('noisy_uwb.yaml')
    c = Candidate('piecewise', tuple([0.5] * 19), 3)
    path = write_case(CONFIG / 'noisy_uwb.yaml', space, c, tmp_path, 'noisy_uwb_worst', 'A case')
    sc = scenario_from_file(path)
    base = scenario_from_file(CONFIG / 'noisy_uwb.yaml')
    assert sc.estimator == base.estimator and sc.sensor == base.sensor and sc.law == base.law
    assert sc.sensor_seed == 3 and sc.target_model == 'scripted'
    assert simulate(sc).metrics(0.05).steady_max == evaluate(space, c).final_error
