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
Reproduce Section V / Table I of the paper with the ideal sensor (50 Hz), per estimator.

The scenarios are the params files in config/, the same ones the nodes run.
The manoeuvring target is ``sinusoidal``: v_1 = 0.15 m/s constant, u_1(t) =
0.5 sin(2 pi t / 30 s) rad/s, starting at (-12, 0, pi).
"""

import numpy as np
import pytest

from rangeguide_ros.core.estimation import ESTIMATORS as SHIPPED
from rangeguide_ros.core.metrics import circulation_rate, compute_metrics
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file

# every estimator the package ships (the registry), the default kalman_turn first
ESTIMATORS = list(SHIPPED)
# the runs are shared by the tests of this module: it stays on one xdist worker
pytestmark = pytest.mark.xdist_group('paper')


@pytest.fixture(scope='session')
def run(config_dir):
    """Return (name, estimator) -> the simulated run, each made once on this worker."""
    made = {}

    def of(name, estimator):
        if (name, estimator) not in made:
            sc = scenario_from_file(config_dir / f'{name}.yaml',
                                    {'pursuer': {'estimator': estimator}})
            assert sc.estimator == estimator
            made[name, estimator] = simulate(sc)
        return made[name, estimator]
    return of


def _err_after(result, t0):
    late = result.t >= t0
    return np.abs(result.d[late] - result.scenario.law.d0)


@pytest.mark.parametrize('estimator', ESTIMATORS)
def test_steady_target_vstar_025(run, estimator):
    r = run('paper_steady', estimator)
    assert r.scenario.law.v_star == pytest.approx(0.249)
    assert r.t[-1] == pytest.approx(150.0)
    assert _err_after(r, 60.0).max() <= 0.05
    # Corollary 3.1: |w_inf| = vmax_2 / d0 = 0.25 rad/s; final = mean over the last 20 s
    psi_dot = circulation_rate(r.t, r.pursuer[:, :2], r.target[:, :2])
    final = abs(np.mean(psi_dot[r.t >= 130.0]))
    assert final == pytest.approx(0.5 / 2.0, rel=0.03)


@pytest.mark.parametrize('estimator', ESTIMATORS)
def test_steady_target_vstar_045(run, estimator):
    r = run('paper_steady_fast', estimator)
    assert r.scenario.law.v_star == pytest.approx(0.45)
    assert _err_after(r, 35.0).max() <= 0.05


@pytest.mark.parametrize('estimator', ESTIMATORS)
def test_maneuvering_target(run, estimator):
    r = run('paper_maneuver', estimator)
    assert r.scenario.target_model == 'sinusoidal'
    assert np.ptp(r.target[:, 2]) > 1.0          # the target really turns
    assert _err_after(r, 90.0).max() <= 0.10
    # Proposition 3.1: eventually |psi'| >= (vmax_2 - vmax_1) / d0
    m = compute_metrics(r.t, r.d, 2.0, r.pursuer[:, :2], r.target[:, :2], r.u, window=50.0)
    assert m.mean_abs_psi_dot >= (0.5 - 0.15) / 2.0


@pytest.mark.parametrize('estimator', ESTIMATORS)
def test_faster_approach_with_larger_v_star(run, estimator):
    slow = run('paper_steady', estimator)
    fast = run('paper_steady_fast', estimator)
    m_slow = compute_metrics(slow.t, slow.d, 2.0, slow.pursuer[:, :2], slow.target[:, :2], slow.u)
    m_fast = compute_metrics(fast.t, fast.d, 2.0, fast.pursuer[:, :2], fast.target[:, :2], fast.u)
    assert m_fast.settle_time < 0.7 * m_slow.settle_time
