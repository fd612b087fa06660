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
:class:`~.sensor.RangeChannel` of N runs sampled together, its readings bit for bit.

Each run keeps its own seed, so its own :class:`~.sensor.Stream` of every kind; the
batch takes a block of :data:`~.sensor.BLOCK` samples of each at once (the same
sequence the scalar channel draws one sample at a time) and does the sensor's
arithmetic elementwise, in its order (``math.exp`` element by element: numpy's
exp differs from it in the last bit). The channel's silences are followed;
latency, duplicates and reordering are not (the batch refuses them). What the
batch cannot follow is returned as not delivered: a dropped, invalid, silent or
out-of-limits sample, or one that is not positive.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .sensor import BLOCK, FaultConfig, RangeSensorConfig, SPIKE_LEAST, Stream, STREAMS
from ..elementwise import each

__all__ = ['BatchChannel']


class BatchChannel:
    """
    The range channels of N runs, one seed each, with no latency, duplicates or reordering.

    :meth:`step` is :meth:`~.sensor.RangeChannel.step` at one time for all runs.
    """

    def __init__(self, sensor: RangeSensorConfig, faults: FaultConfig,
                 seeds: Sequence[int]) -> None:
        """Make each run's streams (only those the sensor draws from)."""
        if faults.latency or faults.duplicate_probability or faults.reorder_probability:
            raise ValueError('a batch channel takes no latency, duplicates or reordering')
        c = self.config = sensor
        self.faults = faults
        n = self.n = len(seeds)
        names = ['draws', 'noise', 'faults']
        if math.isfinite(c.noise_dof):
            names.append('heavy')
        if c.nlos_rate > 0.0 and c.nlos_bias > 0.0:
            names.append('nlos')
        if c.trace is None and c.correlated_std > 0.0:
            names.append('markov')
        if c.trace is None and c.spike_probability > 0.0:
            names.append('spikes')
        self._streams = {name: [Stream(s, STREAMS[name], c.noise_dof) for s in seeds]
                         for name in names}
        self._blocks: dict[str, np.ndarray] = {}
        self._j = BLOCK                       # the sample's place in the blocks
        self._gm = (np.array([st.take(1)[0, 0] for st in self._streams['markov']])
                    * c.correlated_std if 'markov' in names else np.zeros(n))
        self._burst_left = np.zeros(n, dtype=int)
        self._burst_bias = np.zeros(n)
        self._travel = np.zeros(n)
        self._silent_until = np.full(n, -math.inf)

    def _next(self) -> dict[str, np.ndarray]:
        """Return this sample's variates of every stream, each (N, width)."""
        if self._j == BLOCK:
            self._blocks = {name: np.stack([st.take(BLOCK) for st in streams])
                            for name, streams in self._streams.items()}
            self._j = 0
        j = self._j
        self._j += 1
        return {name: block[:, j] for name, block in self._blocks.items()}

    def _bias(self, u: np.ndarray) -> np.ndarray:
        """Return each run's non-line-of-sight bias [m] (:meth:`~.sensor.RangeSensor._bias`)."""
        c = self.config
        start = (self._burst_left == 0) & (u[:, 0] < c.nlos_rate / c.rate_hz)
        self._burst_bias = np.where(start, c.nlos_bias * (0.5 + u[:, 1]), self._burst_bias)
        length = np.maximum(1, np.rint(c.nlos_duration * (0.5 + u[:, 2]) * c.rate_hz))
        self._burst_left = np.where(start, length.astype(int), self._burst_left)
        on = self._burst_left > 0
        self._burst_left = np.where(on, self._burst_left - 1, 0)
        return np.where(on, self._burst_bias, 0.0)

    def _real_error(self, t: float, travel: np.ndarray, v: dict[str, np.ndarray]) -> np.ndarray:
        """Return the Gauss-Markov part and a spike, or the trace's error [m], of each run."""
        c = self.config
        moved = np.maximum(travel, 0.0)
        self._travel = self._travel + moved
        if c.trace is not None:
            trace = c.trace
            where = self._travel.tolist() if c.trace_index == 'travel' else [t] * self.n
            return np.array([trace.at(w) for w in where])
        error = np.zeros(self.n)
        if c.correlated_std > 0.0:
            rho = each(math.exp, -moved / c.correlation_length)
            self._gm = rho * self._gm + np.sqrt(1.0 - rho * rho) * c.correlated_std \
                * v['markov'][:, 0]
            error = error + self._gm
        if c.spike_probability > 0.0:
            u = v['spikes']
            error = np.where(u[:, 0] < c.spike_probability,
                             error + (SPIKE_LEAST + u[:, 1] * (c.spike_max - SPIKE_LEAST)),
                             error)
        return error

    def step(self, t: float, d: np.ndarray,
             travel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Sample every run at t [s] (true ranges d, ``travel`` [m]); return readings, delivered.

        A run's reading counts only where ``delivered`` is True: one finite, positive
        reading stamped t, as its scalar channel would deliver it.
        """
        c, f = self.config, self.faults
        v = self._next()
        u = v['draws']
        noise = v['noise'][:, 0] * c.noise_std
        if 'heavy' in v:
            noise = noise * np.sqrt((c.noise_dof - 2.0) / v['heavy'][:, 0])
        if 'nlos' in v:
            noise = noise + self._bias(v['nlos'])
        if c.trace is not None:
            noise = self._real_error(t, travel, v)
        elif c.correlated_std > 0.0 or c.spike_probability > 0.0:
            noise = noise + self._real_error(t, travel, v)
        value = c.scale * d + c.bias + noise
        value = np.where(u[:, 2] < c.outlier_probability,
                         value + np.where(u[:, 3] < 0.5, c.outlier_size, -c.outlier_size),
                         value)
        delivered = ((u[:, 0] >= c.dropout_probability) & (u[:, 1] >= c.invalid_probability)
                     & (value >= c.min_range) & (value <= c.max_range) & (value > 0.0))
        silent = t < self._silent_until
        if f.burst_probability > 0.0 and f.burst_duration > 0.0:
            starts = ~silent & (v['faults'][:, 0] < f.burst_probability)
            self._silent_until = np.where(starts, t + f.burst_duration, self._silent_until)
            silent |= starts
        return value, delivered & ~silent & np.isfinite(value)
