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
The sampled, noisy loop: the steady band of |d - d0| a real sensor leaves.

The paper's conditions are for continuous time and exact d'. A real pursuer
decides every sensor period T on an estimate of d', so two things widen the
band it holds once converged:

* **Sampling** (derived). On the sliding surface S = d' + chi(d - d0) = 0 the
  held command moves S between samples at a rate of at most
  A = vmax_2 umax_2 + vmax_1 umax_1 + amax_1 (the bound on how fast the turn
  commands change d''), and the finite-difference estimate lags d' by T/2. When
  the equivalent control sits near a bound (a target that copies the pursuer's
  heading holds it there), the correction comes one sample in many and S stays
  off zero by up to T A / 2 on one side; the surface then holds
  |d - d0| = |S| / gamma, so the sampling band is
  ``sampling_band = T A / (2 gamma)``. It scales with T: a 4x faster sensor
  leaves a 4x narrower band.
* **Noise, latency, estimator and actuator lag** (simulated). They are what
  the user's estimator makes of them, so :func:`simulated_band` runs the user's
  own loop (the scalar simulator, the params file's estimator, sensor and plant)
  in the sliding mode against the falsifier's adversaries at the declared
  bounds, :data:`CHECK_TARGETS`, and measures the largest |d - d0| over the
  last ``window`` seconds.

The predicted band is the larger of the two (:func:`predicted_band`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any, Callable

import numpy as np

from .theory import Bounds
from ..kinematics import UnicycleLimits, UnicycleState
from ..world.simulator import Scenario, simulate

__all__ = ['CHECK_TARGETS', 'SampledVerdict', 'predicted_band', 'sampling_band', 'seeds_of',
           'simulated_band']

# (label, model, settings): the falsifier's adversaries and the plain worst turns
CHECK_TARGETS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ('mimic', 'mimic', {'gain': 5.0}),
    ('mimic gain 20', 'mimic', {'gain': 20.0}),
    ('evasive', 'evasive', {}),
    ('cut_inside', 'cut_inside', {}),
    ('full turn left', 'constant_turn', {'turn_fraction': 1.0}),
    ('full turn right', 'constant_turn', {'turn_fraction': -1.0}),
    ('straight', 'straight', {}),
)


@dataclass(frozen=True)
class SampledVerdict:
    """The sampled loop's predicted band and whether it fits the tolerance."""

    period: float
    sampling: float
    simulated: float
    worst_target: str
    per_target: dict[str, float]
    band: float
    tolerance: float

    @property
    def holds(self) -> bool:
        """Tell whether the predicted band fits the tolerance."""
        return self.band <= self.tolerance


def sampling_band(b: Bounds, period: float) -> float:
    """Return the derived sampling band T A / (2 gamma) [m] (see the module docstring)."""
    a = b.vmax2 * b.umax2 + b.vmax1 * b.umax1 + b.amax1
    return period * a / (2.0 * b.gamma)


def seeds_of(base: Scenario, seeds: int | None = None) -> int:
    """Return the noise seeds :func:`simulated_band` runs (default: 1 ideal, 3 noisy)."""
    noisy = base.sensor.noise_std > 0.0 or base.sensor.nlos_rate > 0.0
    return seeds if seeds is not None else (3 if noisy else 1)


def simulated_band(base: Scenario, b: Bounds, *, warm_up: float = 50.0, window: float = 50.0,
                   seeds: int | None = None,
                   on_run: Callable[[], None] | None = None) -> dict[str, float]:
    """
    Return, per check target, the largest |d - d0| over the last ``window`` s [m].

    Each run starts on the d0 circle in the sliding mode (target abeam at d0,
    the pursuer moving tangentially), so after ``warm_up`` s only the steady band
    is left; the target holds the bounds the pursuer declares. A noisy sensor is
    run with ``seeds`` noise seeds (:func:`seeds_of`): ``len(CHECK_TARGETS)`` times
    that many runs, ``on_run`` called after each (a progress line).
    """
    n_seeds = seeds_of(base, seeds)
    limits = UnicycleLimits(b.vmax1, b.umax1, b.amax1)
    d0 = base.law.d0
    out: dict[str, float] = {}
    for label, model, settings in CHECK_TARGETS:
        worst = 0.0
        for k in range(n_seeds):
            sc = replace(base, pursuer_start=UnicycleState(0.0, 0.0, 0.0),
                         target_start=UnicycleState(0.0, d0, 0.0, b.vmax1),
                         target_limits=limits, target_model=model, target_settings=settings,
                         duration=warm_up + window, sensor_seed=base.sensor_seed + k)
            r = simulate(sc)
            last = r.t >= warm_up
            worst = max(worst, float(np.max(np.abs(r.d[last] - d0))))
            if on_run is not None:
                on_run()
        out[label] = worst
    return out


def predicted_band(base: Scenario, b: Bounds, tolerance: float = 0.1,
                   **options: Any) -> SampledVerdict:
    """Return the sampled-loop verdict: the larger of the derived and the simulated band."""
    period = 1.0 / base.sensor.rate_hz
    derived = sampling_band(b, period)
    per = simulated_band(base, b, **options)
    worst = max(per, key=lambda k: per[k])
    band = max(derived, per[worst])
    if not math.isfinite(band):
        band = math.inf
    return SampledVerdict(period, derived, per[worst], worst, per, band, tolerance)
