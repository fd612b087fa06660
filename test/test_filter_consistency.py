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
The default filter is consistent: its innovations and its errors match its own covariances.

In the closed loop (the simulator, the told noise = the sensor's), after the approach
(t > 50 s):

- NIS, the normalised innovation squared nu^2 / s, has mean 1 for a consistent filter.
  Measured over 8 noise seeds on ``noisy_uwb.yaml`` (sigma 0.05 m at 20 Hz): 0.925-1.036
  (seed-to-seed spread 0.04); the band 1 +- 0.15 is that spread's 4 standard deviations.
- NEES, the normalised error of (d, d') against the true range and rate, e^T P^-1 e,
  has mean 2 (two dimensions) for a consistent filter; below 2 the filter is
  conservative (its covariance covers more than its errors), above it over-confident,
  which is what loses a target. Measured: 1.16-1.43. Asserted: at most 2 (never
  over-confident) and at least 0.5 (the covariance at most 4x the squared error: it
  still says something).
"""

import dataclasses

from conftest import CONFIG
import numpy as np
import pytest
from rangeguide_ros.core.estimation.consistency import NoiseMonitor
from rangeguide_ros.core.estimation.turning import TurnAwareKalman
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file
from rangeguide_ros.tools.simulate import true_range_rate


def _consistency(monkeypatch, scenario):
    """Return (mean NIS, mean NEES) of the default filter over t > 50 s of one run."""
    posteriors, innovations, now = [], [], [0.0]
    correct, observe = TurnAwareKalman._correct, NoiseMonitor.observe

    def recorded_correct(self, dt, d):
        now[0] = self._t + dt
        correct(self, dt, d)
        posteriors.append((now[0], float(self._x[0]), float(self._x[1]), self._p[:2, :2].copy()))

    def recorded_observe(self, nu, s, *args):
        innovations.append((now[0], nu * nu / s))
        return observe(self, nu, s, *args)
    monkeypatch.setattr(TurnAwareKalman, '_correct', recorded_correct)
    monkeypatch.setattr(NoiseMonitor, 'observe', recorded_observe)
    r = simulate(scenario)
    t = np.array([p[0] for p in posteriors])
    errors = np.column_stack([np.array([p[1] for p in posteriors]) - np.interp(t, r.t, r.d),
                              np.array([p[2] for p in posteriors])
                              - np.interp(t, r.t, true_range_rate(r))])
    nees = np.array([e @ np.linalg.solve(p[3], e) for p, e in zip(posteriors, errors)])
    nis = np.array([v for at, v in innovations if at > 50.0])
    assert nis.size > 1000
    return float(nis.mean()), float(nees[t > 50.0].mean())


@pytest.mark.parametrize('seed', [0, 4, 6])
def test_the_default_filter_is_consistent_on_a_noisy_sensor(monkeypatch, seed):
    scenario = dataclasses.replace(scenario_from_file(CONFIG / 'noisy_uwb.yaml'),
                                   sensor_seed=seed)
    nis, nees = _consistency(monkeypatch, scenario)
    assert abs(nis - 1.0) <= 0.15, nis
    assert 0.5 <= nees <= 2.0, nees


@pytest.mark.parametrize('seed', [0, 1])
def test_the_default_filter_is_consistent_on_a_precise_sensor(monkeypatch, seed):
    # the paper's manoeuvring target with a sensor as precise as the file tells the filter
    # (0.01 m at 50 Hz): the ideal sensor made real, so that the told noise is the true one
    base = scenario_from_file(CONFIG / 'paper_maneuver.yaml')
    scenario = dataclasses.replace(base, sensor=dataclasses.replace(base.sensor, noise_std=0.01),
                                   sensor_seed=seed)
    assert scenario.told_noise_std == 0.01
    nis, nees = _consistency(monkeypatch, scenario)
    assert abs(nis - 1.0) <= 0.15, nis
    assert 0.5 <= nees <= 2.0, nees
