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
The batch of runs takes the scalar machine's decisions, bit for bit (#41).

As filterpy tests its class form against its procedural form: fuzzed runs of the
shipped files the batch takes (``fast_target*.yaml``: finite differences, an
ideal sensor), every target family the rates draw, other gains per run, are
advanced together by :func:`run_batch` and one by one by :func:`simulate`; every
array of every step must be equal, and so must every verdict of the rates.
"""

import dataclasses
import math

from conftest import CONFIG
import numpy as np
import pytest
from rangeguide_ros.core.analysis.falsify import (batch_outcomes, Candidate, evaluate,
                                                  FAMILIES, scenario_of, search_space)
from rangeguide_ros.core.analysis.rates import (batch_verdicts, escapable, judge_run, Judgement,
                                                rate_candidates, RATE_FAMILIES,
                                                scenario_verdicts)
from rangeguide_ros.core.kinematics import UnicycleState
from rangeguide_ros.core.world.batch_loop import batch_problem, batched, MIN_BATCH, run_batch
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.pursuer_config import min_separation_of
from rangeguide_ros.params.scenario import (bounds_from_params, load_params_file,
                                            scenario_from_params)

FILES = ('fast_target.yaml', 'fast_target_200hz.yaml')


def _space(name, duration):
    params = load_params_file(CONFIG / name, {'plant': {'duration': duration}})
    bounds = bounds_from_params(params)
    space = search_space(scenario_from_params(params), bounds)
    return escapable(space, bounds, min_separation_of(params['pursuer'])), params


def _fuzzed(name, n, seed, duration):
    """Return n scenarios of the file: every family, gains and starts of their own."""
    space, _ = _space(name, duration)
    rng = np.random.default_rng(seed)
    out = []
    for c in rate_candidates(n, seed):
        s = scenario_of(space, c)
        law = dataclasses.replace(s.law, d0=float(rng.uniform(2.0, 6.0)),
                                  gamma=float(rng.uniform(0.02, 1.0)),
                                  delta=float(rng.uniform(0.2, 2.0)))
        r, bearing = rng.uniform(4.0, 15.0), rng.uniform(-math.pi, math.pi)
        t = s.target_start
        out.append(dataclasses.replace(s, law=law, target_start=UnicycleState(
            r * math.cos(bearing), r * math.sin(bearing), t.theta, t.v)))
    return out


@pytest.mark.parametrize('name, seed, duration', [(FILES[0], 0, 40.0), (FILES[0], 1, 40.0),
                                                  (FILES[1], 2, 20.0)])     # 200 Hz: 4000 steps
def test_every_array_of_every_step_is_the_scalar_simulators(name, seed, duration):
    scenarios = _fuzzed(name, 24, seed, duration)
    assert {s.target_model for s in scenarios} >= {'scripted', 'mimic', 'evasive',
                                                   'cut_inside'}
    batch = run_batch(scenarios, tolerance=0.05, hold=10.0, window=50.0, record=True)
    series = batch.series
    for i, s in enumerate(scenarios):
        r = simulate(s)
        assert np.array_equal(series['t'], r.t)
        expected = {'d': r.d, 'u': r.u, 'px': r.pursuer[:, 0], 'py': r.pursuer[:, 1],
                    'pth': r.pursuer[:, 2], 'tx': r.target[:, 0], 'ty': r.target[:, 1],
                    'tth': r.target[:, 2]}
        for key, value in expected.items():
            assert np.array_equal(series[key][:, i], value), (i, s.target_model, key)
        # what the batch kept is what the series say
        j = judge_run(r, 0.5, Judgement(tolerance=0.05))
        assert batch.nearest[i] == j.nearest and batch.farthest[i] == j.farthest
        assert batch.settle_time[i] == j.settle_time and batch.tail_error[i] == j.tail_error
        assert batch.within[i] == j.within and not batch.off_path[i]
        assert (batch.worst_after_settle[i] == j.worst_after_settle
                or math.isnan(batch.worst_after_settle[i]) and math.isnan(j.worst_after_settle))


def _same_verdicts(a, b):
    for x, y in zip(a, b):
        for field in dataclasses.fields(x):
            u, v = getattr(x, field.name), getattr(y, field.name)
            assert u == v or (isinstance(u, float) and math.isnan(u) and math.isnan(v)), field


def test_the_rates_verdicts_are_the_scalar_ones_and_a_run_off_the_path_runs_alone():
    # min_separation 6 m on runs that settle at d0 = 4 m: readings below it are believed
    # (the machine's rule): those runs leave the batch's path and are simulated alone
    space, _ = _space(FILES[0], 60.0)
    base = space.base
    space = dataclasses.replace(space, base=dataclasses.replace(
        base, rules=dataclasses.replace(base.rules, min_separation=6.0)))
    candidates = rate_candidates(30, 4)
    assert {c.family for c in candidates} == set(RATE_FAMILIES)
    judgement = Judgement(tolerance=0.05, lost_window=20.0)
    starts = [scenario_of(space, c) for c in candidates]
    near = [dataclasses.replace(s, target_start=UnicycleState(
        8.0 * math.cos(k), 8.0 * math.sin(k), s.target_start.theta, s.target_start.v))
        for k, s in enumerate(starts)]
    off = run_batch(near, tolerance=0.05, hold=10.0, window=20.0).off_path
    assert 0 < off.sum() < len(near)           # both paths are taken
    got = scenario_verdicts(near, 6.0, judgement)
    want = [judge_run(simulate(s), 6.0, judgement) for s in near]
    _same_verdicts(got, want)
    assert any(v.collision for v in want) and not all(v.collision for v in want)
    # and through the candidates, as montecarlo calls it
    _same_verdicts(batch_verdicts(space, 6.0, judgement, candidates[:6]),
                   [judge_run(simulate(s), 6.0, judgement) for s in starts[:6]])


@pytest.mark.parametrize('objective', ['final', 'settle', 'nearest'])
def test_the_searchs_outcomes_are_the_scalar_ones_on_both_paths(objective):
    # falsify's generations, tune's check and montecarlo's falsifier take batches: every
    # figure of every outcome equal to evaluate's, runs off the path (min_separation 49.5 m,
    # starts of 47-52 m: readings below it believed) simulated alone, files the batch
    # refuses run alone
    space, _ = _space(FILES[0], 30.0)
    space = dataclasses.replace(space, objective=objective)
    rng = np.random.default_rng(5)
    candidates = [Candidate(FAMILIES[k % len(FAMILIES)], tuple(rng.random(19).tolist()),
                            int(rng.integers(1000))) for k in range(10)]
    tight = dataclasses.replace(space, base=dataclasses.replace(space.base, rules=dataclasses
                                .replace(space.base.rules, min_separation=49.5)))
    refused, _ = _space('paper_steady.yaml', 30.0)
    for sp in (space, tight, dataclasses.replace(refused, objective=objective)):
        got = batch_outcomes(sp, candidates)
        assert got == [evaluate(sp, c) for c in candidates]
    off = run_batch([scenario_of(tight, c) for c in candidates], tolerance=0.05, hold=0.0,
                    window=10.0).off_path
    assert 0 < off.sum() < len(candidates)          # both paths taken


def _followed(batch, scenarios, scalar=None):
    """
    Assert every series of every run the batch followed equal to simulate's; return them.

    ``scalar``: the runs' simulations, when the caller has them; the result is a list of
    (scenario, simulation) of the followed runs. z is NaN where the gate refused it.
    """
    out = []
    for i, sc in enumerate(scenarios):
        if batch.off_path[i]:
            continue
        r = simulate(sc) if scalar is None else scalar[i]
        expected = {'d': r.d, 'z': r.z, 'd_hat': r.d_hat, 'd_dot_hat': r.d_dot_hat, 'u': r.u,
                    'px': r.pursuer[:, 0], 'py': r.pursuer[:, 1], 'pth': r.pursuer[:, 2],
                    'tx': r.target[:, 0], 'ty': r.target[:, 1], 'tth': r.target[:, 2]}
        for key, value in expected.items():
            assert np.array_equal(batch.series[key][:, i], value, equal_nan=True), (
                i, sc.target_model, key)
        out.append((sc, r))
    return out


# the share of runs the batch follows to the end (uwb_multipath's spikes: the gate
# refuses them, the filter skips them and the command is held, on the path)
KALMAN = {'noisy_uwb.yaml': 0.5, 'paper_steady.yaml': 0.5, 'paper_maneuver.yaml': 0.5,
          'uwb_multipath.yaml': 0.5, '../test/data/near_collision_5hz.yaml': 0.5,
          'robot.yaml': 0.5,        # exact odometry as the input: the interval before's
          'lagged_uwb.yaml': 0.5}   # lagged odometry, the turn lag told, the integrator


@pytest.mark.parametrize('name', sorted(KALMAN))
def test_kalman_turn_files_give_the_scalar_arrays_and_verdicts(name):
    # kalman_turn (turning_batch) on the files' own sensors, each run's readings from its
    # own channel (12 drawn runs of 30 s a file; bench/run.py compares 100 verdicts of
    # 1000): every array of every run on the path equal to simulate's, bit for bit (steps
    # of three readings, bursts, single gate refusals among them); a run off it (two
    # refusals in a row, a dropout, below min_separation) gets simulate's verdict all
    # the same
    space, _ = _space(name, 30.0)
    candidates = rate_candidates(12, 6)
    scenarios = [scenario_of(space, c) for c in candidates]
    assert not batch_problem(scenarios[0])
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    scalar = [simulate(sc) for sc in scenarios]
    on = len(_followed(batch, scenarios, scalar))
    assert on >= KALMAN[name] * len(scenarios), on
    judgement = Judgement(tolerance=0.1, lost_window=20.0)
    limit = space.base.rules.min_separation
    _same_verdicts(scenario_verdicts(scenarios, limit, judgement),
                   [judge_run(r, limit, judgement) for r in scalar])


@pytest.mark.parametrize('case', ['ideal50/random/d0=2/table1/ideal',
                                  's0.05@20/random/d0=3/table1/ideal'])
def test_a_target_whose_speed_ramps_moves_as_in_the_scalar_simulator(case):
    # the matrix's random target changes its speed at max_accel 0.05 m/s^2: the batch
    # moves a ramping robot by the scalar arc; every array equal, bit for bit
    from rangeguide_ros.tools.montecarlo import rate_space
    _, space, _ = rate_space(case)
    space = dataclasses.replace(space, base=dataclasses.replace(space.base, duration=30.0))
    scenarios = [scenario_of(space, c) for c in rate_candidates(12, 7)]
    assert not batch_problem(scenarios[0]) and scenarios[0].target_limits.max_accel == 0.05
    assert 'random' in {s.target_model for s in scenarios}
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    followed = _followed(batch, scenarios)
    ramps = sum(int(np.count_nonzero(np.diff(r.target[:, 3]))) for _, r in followed)
    assert len(followed) >= 6 and ramps > 100, (len(followed), ramps)


def test_drives_that_lag_move_as_in_the_scalar_simulator():
    # lagged_uwb's base (lags 0.1 s, bounded accelerations) with the commands as the
    # filter's input (no odometry, no turn lag told, no layer integrator): BatchPlant
    # moves the pursuers; every array of every run on the path equal to simulate's
    override = {'pursuer': {'ego_motion': 'commands', 'turn.actuator_lag': 0.0,
                            'layer_integral': 0.0}, 'plant': {'duration': 30.0}}
    params = load_params_file(CONFIG / 'lagged_uwb.yaml', override)
    bounds = bounds_from_params(params)
    space = escapable(search_space(scenario_from_params(params), bounds), bounds,
                      min_separation_of(params['pursuer']))
    scenarios = [scenario_of(space, c) for c in rate_candidates(12, 8)]
    assert not scenarios[0].actuator.ideal and not scenarios[0].odometry.enabled
    assert not batch_problem(scenarios[0])
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    followed = _followed(batch, scenarios)
    assert len(followed) >= 6, len(followed)
    sc, r = followed[0]         # the turn lags its command: another path than an ideal base's
    ideal = simulate(dataclasses.replace(sc, actuator=type(sc.actuator)()))
    assert np.abs(ideal.pursuer[:, 2] - r.pursuer[:, 2]).max() > 0.01


@pytest.mark.parametrize('case, seed, refusals', [('nlos/random/d0=2/table1/lag0.1', 10, 20),
                                                  ('s0.05@20/evasive/d0=2/table1/lag0.2', 11,
                                                   0)])
def test_lagged_plants_with_odometry_take_the_machines_decisions(case, seed, refusals):
    # the matrix's lagged plants: odometry at 50 Hz with scale error, gyro bias and noise
    # as the filter's input, the turn lag told (commands one lag ahead); with NLOS
    # bursts, readings the gate refuses (a refused reading commands nothing: that run's
    # schedule lacks the command) on the path too. Every array equal to simulate's
    from rangeguide_ros.tools.montecarlo import rate_space
    _, space, _ = rate_space(case)
    space = dataclasses.replace(space, base=dataclasses.replace(space.base, duration=30.0))
    scenarios = [scenario_of(space, c) for c in rate_candidates(12, seed)]
    s0 = scenarios[0]
    assert not batch_problem(s0) and s0.odometry.enabled and not s0.actuator.ideal
    assert s0.odometry.gyro_bias != 0.0 and s0.estimator_settings['turn_lag'] > 0.0
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    followed = _followed(batch, scenarios)
    refused = sum(int(np.isnan(r.z[1:]).sum()) for _, r in followed)
    assert len(followed) >= 5 and refused >= refusals, (len(followed), refused)


def test_a_jump_the_gate_takes_as_real_is_the_machines_recovery():
    # the NLOS case: a burst's readings refused twice in a row and agreeing, the third
    # taken as real (OutlierGate.recover_after), the two before it given to the filter
    # first; on the batch's path now, every array equal to simulate's
    from rangeguide_ros.tools.montecarlo import rate_space
    _, space, _ = rate_space('nlos/sinusoidal/d0=2/table1/ideal')
    space = dataclasses.replace(space, base=dataclasses.replace(space.base, duration=40.0))
    scenarios = [scenario_of(space, c) for c in rate_candidates(16, 9)]
    assert scenarios[0].gate.recover_after == 3 and not batch_problem(scenarios[0])
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    followed = _followed(batch, scenarios)
    gaps = [np.isnan(r.z[1:]) for _, r in followed]   # two refused in a row, then one taken
    recovered = sum(int(np.sum(g[:-2] & g[1:-1] & ~g[2:])) for g in gaps)
    assert len(followed) >= 12 and recovered >= 3, (len(followed), recovered)


def test_the_stream_rule_is_the_machines_own_count():
    # outliers on 15 % of the readings: the gate refuses them, and the stream rule
    # (SafetyMonitor.verdict: 5 suspects and 40 % of the readings in its window) stops
    # some runs. The batch counts as the machine does: runs with 7 or 8 refusals in 21
    # readings stay on the path, every array equal to simulate's; the tripped ones leave
    from rangeguide_ros.tools.montecarlo import rate_space
    _, space, _ = rate_space('s0.05@20/sinusoidal/d0=2/table1/ideal')
    sensor = dataclasses.replace(space.base.sensor, outlier_probability=0.15, outlier_size=2.0)
    base = dataclasses.replace(space.base, duration=30.0, sensor=sensor)
    scenarios = [scenario_of(dataclasses.replace(space, base=base), c)
                 for c in rate_candidates(16, 12)]
    batch = run_batch(scenarios, tolerance=0.1, hold=10.0, window=20.0, record=True)
    followed = _followed(batch, scenarios)
    crowded = [int(np.convolve(np.isnan(r.z[1:]), np.ones(21)).max()) for _, r in followed]
    assert len(followed) >= 3 and max(crowded) >= 7, crowded
    assert batch.off_path.sum() >= 4


def test_tunes_candidates_run_together_with_the_scalar_settling_times():
    # tune simulates its candidates' gains against every manoeuvre: those runs go as
    # one batch now; each settling time equals the scalar run's (metrics.settle_time)
    from rangeguide_ros.core.metrics import settle_time
    from rangeguide_ros.tools import tune
    params = load_params_file(CONFIG / 'paper_maneuver.yaml', {'plant': {'duration': 60.0}})
    base, b = scenario_from_params(params), bounds_from_params(params)
    faster = dataclasses.replace(b, gamma=0.6, delta=0.4)
    runs = [sc for bounds in (b, faster) for _, sc in tune._maneuvers(base, bounds)]
    assert len(batched(runs)) == len(runs) == 12
    scalar = [settle_time((r := simulate(sc)).t, r.d - sc.law.d0, 0.05) for sc in runs]
    assert tune._settle_times(0.05, runs) == scalar
    assert sum(math.isfinite(t) for t in scalar) >= 6, scalar


def test_what_the_batch_does_not_take_is_said_and_refused():
    lagged = scenario_from_params(load_params_file(CONFIG / 'lagged_uwb.yaml'))
    assert not batch_problem(lagged)
    broken = dataclasses.replace(lagged.odometry, fault='stop', fault_at=20.0)
    assert batch_problem(dataclasses.replace(lagged, odometry=broken)) == 'odometry faults'
    robot = scenario_from_params(load_params_file(CONFIG / 'robot.yaml'))
    assert not batch_problem(robot) and robot.odometry.enabled
    for change in ({'gyro_bias': 0.01}, {'rate_hz': 100.0}):
        odd = dataclasses.replace(robot, odometry=dataclasses.replace(robot.odometry, **change))
        assert batch_problem(odd) == ('odometry with errors, at another rate than the range '
                                      'or on a lagged plant, without a turn lag told'), change
    s = _fuzzed(FILES[0], MIN_BATCH, 0, 10.0)
    noisy = dataclasses.replace(s[0], sensor=dataclasses.replace(s[0].sensor, noise_std=0.01))
    assert batch_problem(noisy) == 'finite_difference on a sensor that is not ideal'
    assert batch_problem(dataclasses.replace(s[0], control_rate_hz=25.0)) == 'a control rate'
    safety = dataclasses.replace(s[0].rules.safety, timeout=0.01)
    quick = dataclasses.replace(s[0].rules, safety=safety)
    assert batch_problem(dataclasses.replace(s[0], rules=quick)) == \
        'a range_timeout within a sensor period'
    with pytest.raises(ValueError, match='not a batch scenario: finite_difference on a sensor'):
        run_batch([s[0], noisy], tolerance=0.05, hold=10.0, window=50.0)
    other = dataclasses.replace(s[1], duration=11.0)
    with pytest.raises(ValueError, match='one sensor and its faults, estimator, duration'):
        run_batch([s[0], other], tolerance=0.05, hold=10.0, window=50.0)
    # runs whose silences differ cannot share the ideal sensor's path
    # a few runs go one at a time (the batch's cost a step is fixed), the rest together
    assert batched(s[:MIN_BATCH - 1]) == [] and batched(s[:MIN_BATCH]) == list(range(MIN_BATCH))
    assert batched([*s[:MIN_BATCH], noisy]) == list(range(MIN_BATCH))
    faults = dataclasses.replace(s[1].faults, burst_probability=0.01)
    silent = dataclasses.replace(s[1], faults=faults)
    with pytest.raises(ValueError, match='its faults'):
        run_batch([s[0], silent], tolerance=0.05, hold=10.0, window=50.0)


@pytest.mark.slow
def test_montecarlo_of_a_batched_file_gives_the_scalar_rates(tmp_path, monkeypatch):
    # the whole row, whichever way the runs went (but how long they took)
    from rangeguide_ros.app.parallel import Runner
    from rangeguide_ros.tools import montecarlo
    import yaml
    tree = yaml.safe_load((CONFIG / FILES[0]).read_text())
    tree['/**/plant']['ros__parameters']['duration'] = 120.0
    short = tmp_path / 'short.yaml'
    short.write_text(yaml.safe_dump(tree))
    with Runner(1) as runner:
        batched = montecarlo.rates_of(short, 12, runner, seed=3, falsify_runs=0)
        monkeypatch.setattr(montecarlo, 'batch_problem', lambda s: 'forced')
        scalar = montecarlo.rates_of(short, 12, runner, seed=3, falsify_runs=0)
    assert batched.pop('batched') is True and scalar.pop('batched') is False
    for row in (batched, scalar):
        row.pop('wall_s')
    assert json_equal(batched, scalar)


def json_equal(a, b):
    import json
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
