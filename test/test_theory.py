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

"""The paper's conditions: special cases, the worked example, check, tune, Monte Carlo."""

import dataclasses
import json
import math

from conftest import CONFIG, shortened
import numpy as np
import pytest
from rangeguide_ros.core.analysis.theory import (Bounds, check, condition7_lhs, lambda_interval,
                                                 omega)
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.params.scenario import load_params_file
from rangeguide_ros.tools import check as check_cli
from rangeguide_ros.tools.montecarlo import evidence, EVIDENCE_SETS, region
from rangeguide_ros.tools.tune import propose

TABLE_I = Bounds(vmax2=0.5, umax2=1.0, vmax1=0.15, umax1=0.5, amax1=0.0, gamma=0.3,
                 delta=0.25 / 0.3, d0=2.0, d_init=12.0)
STEADY = dataclasses.replace(TABLE_I, vmax1=0.0, umax1=0.0)


def test_omega_special_cases():
    assert omega(0.25, 0.0, 0.5) == 0.0
    assert omega(0.1, 0.15, 0.5) < omega(0.2, 0.15, 0.5) < omega(0.3, 0.15, 0.5)
    assert math.isnan(omega(0.4, 0.15, 0.5))          # needs v* + vmax1 < vmax2


@pytest.mark.parametrize('lam', [1.2, 2.0, 5.0, 50.0])
def test_condition_7_reduces_to_11_for_a_steady_target(lam):
    lhs11 = (STEADY.r2 / (1 - 1 / lam)) ** 2 * STEADY.gamma ** 2 + STEADY.v_star ** 2
    assert condition7_lhs(STEADY, lam) == pytest.approx(lhs11)
    r = check(STEADY)
    assert r.theorem.startswith('Corollary 3.1') and r.omega == 0.0
    assert r.psi_dot_bound == pytest.approx(0.25)


def test_worked_example_of_the_reference():
    r = check(TABLE_I)
    assert r.omega == pytest.approx(0.355, abs=0.001)
    lo, hi = lambda_interval(TABLE_I)
    assert lo == pytest.approx(2.45, abs=0.01) and hi < lo
    c5 = next(c for c in r.conditions if c.name == '(5)')
    assert c5.bound == pytest.approx(4.5, abs=0.01) and not c5.holds
    assert all(c.holds for c in r.conditions if c.name != '(5)')
    assert not r.holds
    assert 'needs lambda > 2.45' in r.summary and 'd0 > 4.5 m (have 2 m)' in r.summary
    assert r.psi_dot_bound == pytest.approx(0.175)


def test_ellipse_grows_with_lambda_and_assumption_21():
    assert condition7_lhs(TABLE_I, 2.0) > condition7_lhs(TABLE_I, 4.0) > condition7_lhs(
        TABLE_I, 100.0)
    slow = dataclasses.replace(TABLE_I, vmax2=0.14)
    assert 'Assumption 2.1 fails' in check(slow).summary
    far = dataclasses.replace(TABLE_I, d0=7.0, d_init=15.0)
    assert check(far).holds


@pytest.mark.parametrize('field', ['gamma', 'delta', 'd0', 'vmax2'])
def test_meaningless_values_are_refused(field):
    with pytest.raises(UserError, match=field):
        dataclasses.replace(TABLE_I, **{field: 0.0})


def test_check_cli_on_the_paper_files(capsys):
    # the paper's verdict alone (test_falsify.py checks the sampled loop's)
    assert check_cli.main([str(CONFIG / 'paper_maneuver.yaml'), '--paper-only']) == 1
    out = capsys.readouterr().out
    assert 'Theorem 3.1 does not hold for any lambda' in out and 'Sampled' not in out
    assert 'omega = 0.354' in out and '(5)' in out and 'NO' in out
    assert check_cli.main([str(CONFIG / 'paper_steady.yaml'), '--paper-only']) == 0
    assert 'Corollary 3.1 (steady target) holds' in capsys.readouterr().out
    assert check_cli.main([str(CONFIG / 'paper_steady.yaml'), '--json', '--paper-only']) == 0
    data = json.loads(capsys.readouterr().out)
    assert data['holds'] is True and 'sampled' not in data


def test_check_shows_progress_of_its_sampled_loop_runs(capsys, tmp_path):
    # check was silent for 20-120 s while it simulated its adversaries (runs of 30 s here)
    check_cli.main([str(shortened('paper_steady.yaml', tmp_path, 30.0))])
    captured = capsys.readouterr()
    assert 'Sampled loop' in captured.out
    lines = [x for x in captured.err.splitlines() if x.startswith("check: the sampled loop's")]
    assert lines and lines[-1].startswith("check: the sampled loop's runs: 7/7 (") \
        and 'done' in lines[-1], captured.err      # 7 adversaries, one seed (ideal sensor)


def test_check_cli_bad_input_exits_2(tmp_path, capsys):
    assert check_cli.main([str(tmp_path / 'none.yaml')]) == 2
    bad = tmp_path / 'bad.yaml'
    bad.write_text('pursuer: {ros__parameters: {speed: -1.0}}')
    assert check_cli.main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 2 and 'speed must be >=' in err


def _params(name, duration):
    """
    Return a params file's nodes with runs of ``duration`` s instead of the file's 150.

    Settling is what tune ranks: the paper's gains settle in 52.6 s on the steady target,
    the proposals of the tests below in 38-42 s; the rest of a run only costs time.
    """
    params = load_params_file(CONFIG / name)
    params['plant'] = dict(params['plant'], duration=duration)
    return params


def test_tune_beats_the_paper_on_the_steady_scenario(capsys):
    params = _params('paper_steady.yaml', 90.0)
    prop = propose(params, grid=10, simulate_best=3, falsify_runs=4)
    assert prop is not None and prop.report.holds
    # its falsifier check of the proposal shows progress (it was silent): 8 runs
    err = capsys.readouterr().err
    assert f'tune: falsifier runs on gamma {prop.gamma:.3g}, delta {prop.delta:.3g}: 8/8 (' \
        in err, err
    assert prop.report.theorem.startswith('Corollary 3.1')
    assert prop.v_star > 0.25 and prop.settle_time < 52.0   # the paper's gains: 52.62 s


def test_tune_on_a_manoeuvring_target_meets_theorem_31():
    params = _params('paper_maneuver.yaml', 80.0)
    params['pursuer'] = dict(params['pursuer'], d0=7.0)
    params['target_sim'] = dict(params['target_sim'], initial_x=-15.0)
    prop = propose(params, band=0.1, grid=8, simulate_best=1, falsify_runs=0)
    assert prop is not None and prop.report.holds and prop.report.theorem == 'Theorem 3.1'
    assert len(prop.per_maneuver) == 6 and math.isfinite(prop.settle_time)


@pytest.mark.parametrize('name', sorted(EVIDENCE_SETS))
def test_monte_carlo_every_approved_run_converges(name):
    e = evidence(name, EVIDENCE_SETS[name], 24, seed=3, falsify_runs=4)
    assert e.approved == e.runs                   # starts are drawn to satisfy (6)
    assert e.converged_approved == e.approved, e
    # a quarter each against random manoeuvres and the three adversaries, all converged
    assert set(e.per_policy) == {'random', 'mimic', 'evasive', 'cut_inside'}
    assert all(r == 6 and c == r for r, c in e.per_policy.values()), e.per_policy
    # starts violating (6) are run and reported apart; the falsifier's worst is in the band
    assert e.violating_runs == 6 and 0 <= e.violating_converged <= 6
    assert e.falsified_target and e.falsified_worst <= 0.1, e


def test_monte_carlo_sets_go_beyond_table_I_speeds():
    speeds = {(b.vmax2, b.vmax1) for b in EVIDENCE_SETS.values()}
    assert len(speeds) >= 4 and any(v2 != 0.5 for v2, _ in speeds)


def test_tune_never_proposes_slower_than_the_current_gains():
    params = _params('paper_steady.yaml', 90.0)
    best = propose(params, grid=4, simulate_best=2, falsify_runs=0)
    # the current gains set to the best the same grid finds: no candidate can beat them
    params['pursuer'] = dict(params['pursuer'], gamma=best.gamma, delta=best.delta)
    prop = propose(params, grid=4, simulate_best=2, falsify_runs=4)
    assert prop.current and prop.settle_time == prop.current_settle_time
    assert (prop.gamma, prop.delta) == (best.gamma, best.delta)
    assert prop.falsified_target and prop.falsified_worst <= 0.05


def test_empirical_region_contains_the_approved_region():
    b = EVIDENCE_SETS['maneuver_d0_7']
    reg = region(b, cells=5, runs=4)
    # The theorem is asymptotic: with a tiny v* or gamma the approach from d(0) = 14 m
    # (at v*, then exponentially at rate gamma into the 0.1 m band) outlasts the 150 s
    # horizon. Cells whose sliding-surface time exceeds 100 s are left out.
    v, g = reg['v_star'], reg['gamma']
    delta = v / g
    ideal = np.maximum(14.0 - b.d0 - delta, 0) / v + np.log(np.maximum(delta / 0.1, 1)) / g
    fits = ideal <= 100.0
    assert (reg['approved'] & fits).sum() >= 3
    assert np.all(reg['fraction'][reg['approved'] & fits] == 1.0)
