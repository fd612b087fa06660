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
Innovation consistency: is the told range noise the noise the readings show.

A Kalman filter told too small a noise trusts each reading too much: its
innovations nu are larger than their predicted variance s says, and detectors
built on nu / sqrt(s) (outliers, steps, bursts) fire on plain noise. With the
told noise 3x too small, kalman_turn's burst detector read noise as upward
interference and the pursuer ran away (issue #25).

:class:`NoiseMonitor` watches the innovations over a window of readings and
estimates the reading noise the data shows,

    r_hat = median(nu^2) / m_1 - median(s - r),

where m_1 = 0.4549 is the median of a chi-square variable with one degree of
freedom (the median, not the mean, so that spikes and the first readings of a
burst do not count) and s - r is the part of the innovation variance that the
state's own uncertainty contributes. Innovations also grow when the model is
wrong rather than the noise (an actuator lag, drifting odometry): so r_hat is
checked against a second estimate that no model enters, the readings' own
scatter about the chord of their neighbours,

    r_diff = median(c_k^2 / (1 + w_a^2 + w_b^2)) / m_1,
    c_k = z_k - (w_a z_(k-1) + w_b z_(k+1)),  w_a = (t_(k+1) - t_k) / (t_(k+1) - t_(k-1)),

(w_b = 1 - w_a; each c_k has variance r (1 + w_a^2 + w_b^2) for white noise, plus
d'' T^2 / 2 of the motion over a sensor period T: millimetres at 10 Hz and more).
The data's noise is the smaller of the two. When it exceeds ``widen`` times the
noise in use, the filter widens to it; when a widened noise is ``widen``
times more than the data shows, it narrows back, **never below the told
value** (a told noise is only ever raised on evidence). With 50 readings the
median's own spread is about a third of r_hat, so ``widen`` = 2.5 in variance
(1.6x in standard deviation) keeps a correctly told filter where it is.
"""

from __future__ import annotations

from collections import deque
import math
from typing import Any

import numpy as np

__all__ = ['chord_value', 'NoiseMonitor', 'scaled_chord']

CHI2_1_MEDIAN = 0.45493642311957184   # median of a chi-square variable, 1 degree of freedom


def scaled_chord(t0: float, z0: Any, t1: float, z1: Any, t: float, z: Any) -> Any:
    """
    Return c_k^2 / (1 + w_a^2 + w_b^2) of the middle of three readings (None: no middle).

    The readings z0, z1, z [m] at t0 < t1 < t [s] (floats, or arrays of runs read at
    the same times); None when the times do not bracket t1.
    """
    if not (t0 < t1 < t and math.isfinite(t - t0)):
        return None
    return chord_value(t0, z0, t1, z1, t, z)


def chord_value(t0: Any, z0: Any, t1: Any, z1: Any, t: Any, z: Any) -> Any:
    """Return :func:`scaled_chord`'s value without its check (times may be arrays too)."""
    span = t - t0
    wa, wb = (t - t1) / span, (t1 - t0) / span
    c = z1 - (wa * z0 + wb * z)
    return c * c / (1.0 + wa * wa + wb * wb)


class NoiseMonitor:
    """
    Innovation consistency test of the reading noise variance (all in m^2).

    :param told: the reading noise variance the filter was told.
    :param window: readings per decision.
    :param widen: ratio of the data's variance to the one in use that changes it.
    """

    def __init__(self, told: float, *, window: int = 50, widen: float = 2.5) -> None:
        """Start at the told variance with an empty window."""
        self.told = float(told)
        self.variance = float(told)
        self.window = int(window)
        self.widen = float(widen)
        self.changes = 0
        self.shown = math.nan        # the variance the last full window showed
        self._nu2: deque[float] = deque(maxlen=self.window)
        self._state: deque[float] = deque(maxlen=self.window)
        self._chord: deque[float] = deque(maxlen=self.window)   # scaled c_k^2
        self._last: deque[tuple[float, float]] = deque(maxlen=2)   # (t, z) before

    @property
    def widened(self) -> bool:
        """Tell whether the data made the filter assume more noise than it was told."""
        return self.variance > self.told

    def reset(self, told: float | None = None) -> None:
        """Forget the window (and, given ``told``, go back to a new told variance)."""
        if told is not None:
            self.told = self.variance = float(told)
        self._nu2.clear()
        self._state.clear()
        self._chord.clear()
        self._last.clear()

    def _scatter(self, t: float, z: float) -> None:
        """Take reading z [m] at t [s]: the middle one of the last three gives a c_k^2."""
        if len(self._last) == 2:
            chord = scaled_chord(*self._last[0], *self._last[1], t, z)
            if chord is not None:
                self._chord.append(chord)
        self._last.append((t, z))

    def observe(self, nu: float, s: float, t: float | None = None,
                reading: float | None = None) -> bool:
        """
        Take one innovation nu [m] with its predicted variance s [m^2]; True if the noise changed.

        ``t`` [s] and ``reading`` [m] (the reading itself) feed the model-free check
        (the module docstring); without them r_hat alone decides. Decisions come once
        per full window (windows do not overlap), so each rests on readings filtered
        with the noise then in use.
        """
        if not (math.isfinite(nu) and math.isfinite(s) and s > 0.0):
            return False
        if t is not None and reading is not None and math.isfinite(t) and math.isfinite(reading):
            self._scatter(t, reading)
        self._nu2.append(nu * nu)
        self._state.append(max(0.0, s - self.variance))
        if len(self._nu2) < self.window:
            return False
        shown = (float(np.median(self._nu2)) / CHI2_1_MEDIAN - float(np.median(self._state)))
        if len(self._chord) >= self.window // 2:
            shown = min(shown, float(np.median(self._chord)) / CHI2_1_MEDIAN)
        self._nu2.clear()
        self._state.clear()
        self._chord.clear()
        self.shown = shown
        new = self.variance
        if shown > self.widen * self.variance:
            new = shown
        elif self.variance > self.told and shown * self.widen < self.variance:
            new = max(self.told, shown)
        if new == self.variance:
            return False
        self.variance = new
        self.changes += 1
        return True
