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
Never collide, never run away (#25): the minimum separation, physical step decisions, a told noise.

Every closed-loop case here failed on the code before this issue: the 5 Hz
near-collision fell to 0.254 m; told 0.01 m of a 0.05 m noise, the pursuer
ran away (last-50-s RMS of |d - d0| 9.0 m at 50 Hz).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from rangeguide_ros.core.errors import ConfigError
from rangeguide_ros.core.estimation import make_estimator
from rangeguide_ros.core.guidance.controller import GuidanceController, OutlierGate
from rangeguide_ros.core.guidance.law import GuidanceLaw
from rangeguide_ros.core.guidance.step import PursuerStep
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.param_spec import PURSUER_PARAMS, resolve
from rangeguide_ros.params.pursuer_config import min_separation_of, PursuerConfig, step_rules_of
from rangeguide_ros.params.scenario import scenario_from_file

DATA = Path(__file__).parent / 'data'


def _late_rms(r, d0=2.0):
    late = r.t >= r.t[-1] - 50.0
    return float(np.sqrt(np.mean((r.d[late] - d0) ** 2)))


def test_the_5_hz_near_collision_holds_the_minimum_separation(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)        # the case names its table relative to itself
    case = DATA / 'near_collision_5hz.yaml'
    r = simulate(scenario_from_file(case))
    limit = step_rules_of(resolve(PURSUER_PARAMS, {})).min_separation
    assert limit == 0.5
    assert r.d[r.t > 5.0].min() >= limit                     # it was 0.254 m
    assert np.abs(r.d[r.t >= 100.0] - 2.0).max() <= 0.5      # and it does not lose it (1.75)


@pytest.mark.parametrize('seed', range(3))
def test_a_noise_told_5x_too_small_does_not_lose_the_target(config_dir, seed):
    over = {'pursuer': {'range_noise_std': 0.01},
            'plant': {'sensor.noise_std': 0.05, 'seed': seed}}
    r = simulate(scenario_from_file(config_dir / 'paper_maneuver.yaml', over))
    assert _late_rms(r) <= 0.10                                # 9.0 m before


TRUE_NOISE = 0.05      # [m] the sensor's, in the told-noise cases below


def _told(config_dir, told, seed):
    over = {'pursuer': {'range_noise_std': told},
            'plant': {'sensor.noise_std': TRUE_NOISE, 'sensor.rate': 20.0, 'seed': seed}}
    return simulate(scenario_from_file(config_dir / 'paper_maneuver.yaml', over))


@pytest.fixture(scope='session')
def correctly_told(config_dir):
    """Return seed -> the run told the true noise (made once per xdist worker)."""
    made = {}

    def of(seed):
        if seed not in made:
            made[seed] = _told(config_dir, TRUE_NOISE, seed)
        return made[seed]
    return of


@pytest.mark.parametrize('factor', [0.1, 0.2, 0.5, 2.0, 5.0, 10.0])
def test_no_told_noise_from_a_tenth_to_ten_times_the_true_one_runs_away(config_dir, factor,
                                                                        correctly_told):
    for seed in range(2):
        wrong, right = _told(config_dir, TRUE_NOISE * factor, seed), correctly_told(seed)
        assert wrong.d[wrong.t > 60.0].max() < 12.0 + 5.0       # no runaway
        assert _late_rms(wrong) <= max(0.10, 2.0 * _late_rms(right)), (factor, seed)


def test_the_filter_widens_a_noise_told_too_small_and_never_narrows_below_it():
    rng = np.random.default_rng(4)
    est = make_estimator('kalman_turn', measurement_std=0.01)
    for k in range(400):
        est.update(k * 0.05, 3.0 + 0.05 * rng.standard_normal())
    assert est.told_noise_std == 0.01
    assert 0.035 <= est.noise_std <= 0.07                # what the readings show: 0.05 m
    told_large = make_estimator('kalman_turn', measurement_std=0.5)
    for k in range(400):
        told_large.update(k * 0.05, 3.0 + 0.05 * rng.standard_normal())
    assert told_large.noise_std == 0.5                   # no evidence narrows a told noise


def test_large_innovations_from_a_wrong_model_are_not_taken_for_noise():
    # innovations 4x the told std whose readings scatter only as told (a lag or drift the
    # filter does not know) leave the noise alone; readings that scatter 4x widen it to that
    from rangeguide_ros.core.estimation.consistency import NoiseMonitor
    rng = np.random.default_rng(2)
    told, times = 0.02, np.arange(400) * 0.05
    path = 3.0 + 0.4 * np.sin(0.3 * times)               # a smooth range, 0.12 m/s at most
    for scatter, widened in ((told, False), (4 * told, True)):
        monitor = NoiseMonitor(told ** 2)
        readings = path + scatter * rng.standard_normal(times.size)
        for t, z in zip(times, readings):
            monitor.observe(4 * told * rng.standard_normal(), told ** 2, t, z)
        assert monitor.widened is widened, scatter
        if widened:
            assert 0.6 <= (monitor.variance / scatter ** 2) ** 0.5 <= 1.4, monitor.variance


def test_a_lagged_base_with_drifting_odometry_keeps_its_told_noise(monkeypatch):
    # a matrix case whose innovations outgrow the told 0.1 m (lag, drifting odometry): the
    # noise check widened it there (RMS 0.1007 m against 0.0866 m with the noise kept)
    from rangeguide_ros.core.estimation.consistency import NoiseMonitor
    from rangeguide_ros.evaluation.matrix import CASES, run_case
    decisions, observe = [], NoiseMonitor.observe

    def recorded(self, *args):
        changed = observe(self, *args)
        if not self._nu2:                   # a window was just judged
            decisions.append((self.shown, self.variance))
        return changed
    monkeypatch.setattr(NoiseMonitor, 'observe', recorded)
    case = next(c for c in CASES if c.name == 's0.1@10/random/d0=2/table1/lag0.1')
    result = run_case(case, ('default',))
    assert len(decisions) >= 20 and all(v == 0.1 ** 2 for _, v in decisions)
    assert result.metrics['default'].steady_rms <= 0.09


def test_a_reading_below_the_minimum_separation_is_believed_whatever_the_gate_says():
    law = GuidanceLaw(2.0, 0.5, 1.0, 0.3, 0.83)
    gate = OutlierGate(max_range_rate=0.65, noise_std=0.05)

    def controller():
        return GuidanceController(law, make_estimator('kalman_turn', measurement_std=0.05), gate)
    c = controller()
    for k in range(40):
        c.on_range(k * 0.05, 2.0)
    assert c.on_range(2.0, 0.4).reason == 'outlier'      # a 1.6 m drop: the gate refuses it
    c = controller()
    for k in range(40):
        c.on_range(k * 0.05, 2.0)
    out = c.on_range(2.0, 0.4, trusted=True)
    assert out.accepted and out.d_hat == pytest.approx(0.4, abs=0.05)


def test_the_step_believes_and_reports_a_near_reading():
    p = resolve(PURSUER_PARAMS, {'range_noise_std': 0.05})
    step = PursuerStep(PursuerConfig.from_params(p), step_rules_of(p), 0.0)
    for k in range(40):
        step.reading(k * 0.05, 2.0, ros_now=k * 0.05, steady_now=k * 0.05)
    out = step.reading(2.0, 0.45, ros_now=2.0, steady_now=2.0)
    assert out.accepted and out.d_hat == pytest.approx(0.45, abs=0.05)
    assert step.safety.too_close_count == 1
    assert 'closer than min_separation' in step.safety.separation(2.1)
    assert step.safety.separation(4.0) == ''             # a second later it is history


def test_a_burst_at_20_hz_is_still_a_burst_and_motion_at_5_hz_is_motion():
    # the same 0.3 m upward step: 3 readings at 20 Hz take 0.15 s (the speeds allow 0.1 m:
    # a burst), at 5 Hz 0.6 s (0.39 m: motion, taken at once)
    def run(rate):
        est = make_estimator('kalman_turn', measurement_std=0.02)
        rng = np.random.default_rng(1)
        n = int(20 * rate)
        for k in range(n):
            est.update(k / rate, 3.0 + 0.02 * rng.standard_normal())
        for k in range(n, n + 5):
            est.update(k / rate, 3.3 + 0.02 * rng.standard_normal())
        return est
    assert run(20.0).bursts == 1 and run(20.0).bias == pytest.approx(0.3, abs=0.05)
    slow = run(5.0)
    assert slow.bursts == 0 and slow.estimate().d == pytest.approx(3.3, abs=0.05)


def test_the_minimum_separation_is_checked_against_d0():
    p = resolve(PURSUER_PARAMS, {})
    assert min_separation_of(p) == 0.5                           # d0/4 = turn radius 0.5
    assert min_separation_of({**p, 'd0': 5.0}) == 1.25           # d0/4
    assert min_separation_of({**p, 'speed': 2.0}) == 1.0         # radius 2 m, at most d0/2
    assert min_separation_of({**p, 'min_separation': 0.3}) == 0.3
    with pytest.raises(ConfigError, match='must be below d0'):
        min_separation_of({**p, 'min_separation': 2.0})
    assert math.isfinite(step_rules_of(p).min_separation)
