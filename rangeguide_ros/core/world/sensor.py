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
Range sensor model with REP 117 semantics.

A reading is ``scale`` times the true range plus ``bias`` plus Gaussian noise,
occasionally an outlier (+-outlier_size), dropped (no message: ``None``) or
invalid (NaN). For UWB-like errors (what ``calibrate`` measures on a real
run) it may add a first-order Gauss-Markov part over the distance travelled
(``correlated_std``, ``correlation_length``: multipath changes as the robots
move, and stays while they stand) and upward spikes (``spike_probability``,
each uniform in [:data:`SPIKE_LEAST`, ``spike_max``]); or it may replay a
recorded error sequence (:class:`ErrorTrace`, indexed by time or by distance
travelled, wrapping around at its end) in place of the synthetic noise. Readings
below ``min_range`` are reported as -Inf and above ``max_range`` as +Inf, as
REP 117 asks of ``sensor_msgs/Range``. Each sample draws the same amount of
randomness whatever happens, so changing one probability does not reshuffle
the noise of the others: every kind of variate comes from its own generator
(:class:`Stream`, drawn in blocks, the same sequence as one at a time), so N
runs' samples can also be drawn a block at a time (``sensor_batch.py``).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..tables import read_columns
from ..validate import fraction, nonnegative, positive

__all__ = ['BLOCK', 'ErrorTrace', 'FaultConfig', 'RangeChannel', 'RangeSensor',
           'RangeSensorConfig', 'SPIKE_LEAST', 'Stream', 'STREAMS', 'StreamKind',
           'TRACE_INDEXES', 'read_trace']

SPIKE_LEAST = 0.2                  # [m] the smallest spike
TRACE_INDEXES = ('time', 'travel')
BLOCK = 1024                       # samples a stream draws at once
_APART = 15485863                  # the seeds of a sensor's streams lie this far apart


class StreamKind(NamedTuple):
    """One stream of a sensor: its seed's offset, its variate and how many a sample takes."""

    offset: int
    variate: str                   # 'uniform', 'normal' or 'chisquare' (noise_dof of them)
    width: int


STREAMS = {
    'draws': StreamKind(0, 'uniform', 4),             # dropout, invalid, outlier, its sign
    'noise': StreamKind(3 * _APART, 'normal', 1),     # the white noise
    'heavy': StreamKind(_APART, 'chisquare', 1),      # Student-t's scale (noise_dof)
    'nlos': StreamKind(4 * _APART, 'uniform', 3),     # a burst's start, bias and length
    'markov': StreamKind(2 * _APART, 'normal', 1),    # the Gauss-Markov part (a first, then one)
    'spikes': StreamKind(5 * _APART, 'uniform', 2),   # a spike and its size
    'faults': StreamKind(7919, 'uniform', 3),         # the channel's silence, duplicate, reorder
}


class Stream:
    """
    One kind of variate from its own generator, drawn :data:`BLOCK` samples at a time.

    :meth:`draw` (one sample) and :meth:`take` (k samples at once) give the same
    sequence as drawing each variate alone.
    """

    def __init__(self, seed: int, kind: StreamKind, dof: float = math.inf) -> None:
        """Seed the generator at ``seed + kind.offset``; ``dof``: of a chi-square stream."""
        self._rng = np.random.default_rng(seed + kind.offset)
        self.kind, self._dof = kind, dof
        self._rows: list[list[float]] = []
        self._left = np.zeros((0, kind.width))

    def _draw(self) -> np.ndarray:
        shape = (BLOCK, self.kind.width)
        if self.kind.variate == 'uniform':
            return self._rng.random(shape)
        if self.kind.variate == 'normal':
            return self._rng.standard_normal(shape)
        return self._rng.chisquare(self._dof, shape)

    def draw(self) -> list[float]:
        """Return the next sample's variates."""
        if not self._rows:
            self._rows = self._draw().tolist()[::-1]
        return self._rows.pop()

    def take(self, k: int) -> np.ndarray:
        """Return the next k samples' variates, shape (k, width)."""
        while len(self._left) < k:
            self._left = np.concatenate([self._left, self._draw()])
        out, self._left = self._left[:k], self._left[k:]
        return out


@dataclass(frozen=True)
class ErrorTrace:
    """
    A recorded error sequence: ``error[i]`` [m] at ``index[i]`` (time [s] or travel [m]).

    :meth:`at` interpolates linearly and wraps around at the end, so a short
    recording serves a long run; NaN (no reading there) stays NaN.
    """

    index: tuple[float, ...]
    error: tuple[float, ...]

    def __post_init__(self) -> None:
        """Refuse a trace without meaning."""
        x = np.asarray(self.index, dtype=float)
        if len(x) < 2 or len(x) != len(self.error) or not np.all(np.isfinite(x)) \
                or not np.all(np.diff(x) > 0.0):
            raise ConfigError('an error trace needs at least two rows, its index finite and '
                              'increasing')

    def at(self, x: float) -> float:
        """Return the error at index ``x`` (wrapped into the trace's span)."""
        xs, es = self.index, self.error
        lo, hi = xs[0], xs[-1]
        x = lo + (x - lo) % (hi - lo)
        k = min(max(bisect.bisect_right(xs, x), 1), len(xs) - 1)     # xs[k-1] <= x < xs[k]
        w = (x - xs[k - 1]) / (xs[k] - xs[k - 1])
        return float(es[k - 1] + w * (es[k] - es[k - 1])) if w > 0.0 else float(es[k - 1])


def read_trace(path: str, index: str = 'time') -> ErrorTrace:
    """
    Read an error trace: a CSV whose header names ``t`` (or ``travel``) and ``error``.

    :raises ConfigError: one line, for a missing or malformed file.
    """
    column = 't' if index == 'time' else 'travel'
    try:
        table = read_columns(path, (column, 'error'))
        return ErrorTrace(tuple(table[column]), tuple(table['error']))
    except ConfigError as err:
        raise ConfigError(f'sensor.trace (indexed by {index}): {err}') from None


@dataclass(frozen=True)
class RangeSensorConfig:
    """
    Settings of the range sensor.

    :param rate_hz: sample rate [Hz], > 0.
    :param noise_std: standard deviation of the additive Gaussian noise [m].
    :param dropout_probability: chance that a sample produces no message.
    :param outlier_probability: chance that a sample is off by +-outlier_size.
    :param outlier_size: size of an outlier [m].
    :param invalid_probability: chance that a sample is NaN (invalid).
    :param min_range: smallest reportable range [m]; below it the reading is -Inf.
    :param max_range: largest reportable range [m]; beyond it the reading is +Inf.
    :param noise_dof: degrees of freedom of a Student-t noise of the same standard
        deviation (heavy tails; > 2); ``inf`` keeps it Gaussian.
    :param nlos_rate: non-line-of-sight bursts per second (a positive bias on every
        reading while one lasts, as UWB shows behind an obstacle).
    :param nlos_bias: mean bias of a burst [m] (each burst: uniform in 0.5-1.5 times it).
    :param nlos_duration: mean length of a burst [s] (each: uniform in 0.5-1.5 times it).
    :param bias: constant offset of every reading [m] (a UWB antenna delay).
    :param scale: scale of the reported range: a reading is ``scale * d + bias + noise``.
    :param correlated_std: standard deviation of the Gauss-Markov part [m] (0: none).
    :param correlation_length: its correlation length in distance travelled [m].
    :param spike_probability: chance that a reading is a spike (upward).
    :param spike_max: the largest spike [m] (each uniform from SPIKE_LEAST to it).
    :param trace: a recorded error sequence replacing the synthetic noise (None: none).
    :param trace_index: ``time`` or ``travel``: what the trace is indexed by.
    """

    rate_hz: float = 50.0
    noise_std: float = 0.0
    dropout_probability: float = 0.0
    outlier_probability: float = 0.0
    outlier_size: float = 0.0
    invalid_probability: float = 0.0
    min_range: float = 0.05
    max_range: float = 100.0
    noise_dof: float = math.inf
    nlos_rate: float = 0.0
    nlos_bias: float = 0.3
    nlos_duration: float = 1.0
    bias: float = 0.0
    scale: float = 1.0
    correlated_std: float = 0.0
    correlation_length: float = 0.7
    spike_probability: float = 0.0
    spike_max: float = 3.0
    trace: ErrorTrace | None = None
    trace_index: str = 'time'

    def __post_init__(self) -> None:
        """Refuse settings without meaning."""
        positive('rate_hz', self.rate_hz)
        positive('scale', self.scale)
        nonnegative('correlated_std', self.correlated_std)
        positive('correlation_length', self.correlation_length)
        fraction('spike_probability', self.spike_probability)
        if not self.spike_max >= SPIKE_LEAST:
            raise ConfigError(f'spike_max must be >= {SPIKE_LEAST} m, got {self.spike_max!r}')
        if self.trace_index not in TRACE_INDEXES:
            raise ConfigError(f'trace_index must be time or travel, got {self.trace_index!r}')
        if not math.isfinite(self.bias):
            raise ConfigError(f'bias must be finite, got {self.bias!r}')
        if not (self.noise_dof > 2.0):
            raise ConfigError(f'noise_dof must be > 2 (inf: Gaussian), got {self.noise_dof!r}')
        for name in ('nlos_rate', 'nlos_bias', 'nlos_duration'):
            nonnegative(name, getattr(self, name))
        for name in ('noise_std', 'outlier_size'):
            nonnegative(name, getattr(self, name))
        for name in ('dropout_probability', 'outlier_probability', 'invalid_probability'):
            fraction(name, getattr(self, name))
        if not (0.0 <= self.min_range < self.max_range):
            raise ConfigError(
                f'need 0 <= min_range < max_range, got {self.min_range!r}, {self.max_range!r}')

    @property
    def variance(self) -> float:
        """Noise variance sigma^2 [m^2], for ``Range.variance``."""
        return self.noise_std ** 2


class RangeSensor:
    """Seeded generator of range readings from true ranges (one :class:`Stream` a kind)."""

    def __init__(self, config: RangeSensorConfig, seed: int = 0) -> None:
        """Create the sensor and its streams (:data:`STREAMS`)."""
        self.config = config
        self._draws = Stream(seed, STREAMS['draws'])
        self._noise = Stream(seed, STREAMS['noise'])
        self._heavy = (Stream(seed, STREAMS['heavy'], config.noise_dof)
                       if math.isfinite(config.noise_dof) else None)
        self._nlos = (Stream(seed, STREAMS['nlos'])
                      if config.nlos_rate > 0.0 and config.nlos_bias > 0.0 else None)
        self._markov = Stream(seed, STREAMS['markov'])
        self._spikes = Stream(seed, STREAMS['spikes'])
        self._burst_left = 0
        self._burst_bias = 0.0
        self._travel = 0.0
        self._time: float | None = None
        self._gm = (self._markov.draw()[0] * config.correlated_std
                    if config.correlated_std > 0.0 else 0.0)

    def _bias(self, nlos: Stream) -> float:
        """Return the non-line-of-sight bias of this sample [m] (0 outside a burst)."""
        c = self.config
        u_start, u_bias, u_len = nlos.draw()
        if self._burst_left == 0 and u_start < c.nlos_rate / c.rate_hz:
            self._burst_bias = c.nlos_bias * (0.5 + u_bias)
            self._burst_left = max(1, round(c.nlos_duration * (0.5 + u_len) * c.rate_hz))
        if self._burst_left == 0:
            return 0.0
        self._burst_left -= 1
        return self._burst_bias

    def _real_error(self, t: float | None, travel: float) -> float:
        """Return the Gauss-Markov part and a spike, or the trace's error [m]."""
        c = self.config
        self._travel += max(travel, 0.0)
        if t is not None:
            self._time = t
        if c.trace is not None:
            where = self._travel if c.trace_index == 'travel' else (self._time or 0.0)
            return c.trace.at(where)
        error = 0.0
        if c.correlated_std > 0.0:
            rho = math.exp(-max(travel, 0.0) / c.correlation_length)
            self._gm = rho * self._gm + math.sqrt(1.0 - rho * rho) * c.correlated_std \
                * self._markov.draw()[0]
            error += self._gm
        if c.spike_probability > 0.0:
            u_spike, u_size = self._spikes.draw()
            if u_spike < c.spike_probability:
                error += SPIKE_LEAST + u_size * (c.spike_max - SPIKE_LEAST)
        return error

    def measure(self, true_range: float, t: float | None = None,
                travel: float = 0.0) -> float | None:
        """
        Return one reading for the true range [m]: a float (maybe +-Inf or NaN) or None.

        ``t`` [s] is the sample time and ``travel`` [m] the distance both ends moved
        since the last sample (the Gauss-Markov part and a trace use them).
        """
        c = self.config
        u_drop, u_invalid, u_outlier, u_sign = self._draws.draw()
        noise = self._noise.draw()[0] * c.noise_std
        if self._heavy is not None:     # Student-t of the same standard deviation
            noise *= math.sqrt((c.noise_dof - 2.0) / self._heavy.draw()[0])
        if self._nlos is not None:
            noise += self._bias(self._nlos)
        if c.trace is not None:          # in place of the synthetic noise
            noise = self._real_error(t, travel)
        elif c.correlated_std > 0.0 or c.spike_probability > 0.0:
            noise += self._real_error(t, travel)
        if u_drop < c.dropout_probability:
            return None
        if u_invalid < c.invalid_probability:
            return math.nan
        value = c.scale * true_range + c.bias + noise
        if u_outlier < c.outlier_probability:
            value += c.outlier_size if u_sign < 0.5 else -c.outlier_size
        if value < c.min_range:
            return -math.inf
        if value > c.max_range:
            return math.inf
        return float(value)


@dataclass(frozen=True)
class FaultConfig:
    """
    Transport faults between the sensor and the pursuer.

    :param latency: every reading arrives this long after it was measured [s]
        (its stamp stays the measurement time).
    :param burst_probability: chance per sample that a burst of silence starts.
    :param burst_duration: length of a burst of silence [s].
    :param duplicate_probability: chance a reading is delivered twice.
    :param reorder_probability: chance a reading is held back and delivered after the next.
    :param clock_jump_at: when the simulated clock jumps [s] (with ``clock_jump_by`` > 0).
    :param clock_jump_by: from ``clock_jump_at`` the world runs this long [s] with no
        ``/clock``, no reading and no odometry going out (a simulator that stalled its
        clock, then caught up): the pursuer's ROS clock jumps forward by it (plus a
        step) with nothing in between, and its steady clock does not see it pass;
        both robots keep moving (the pursuer on its last command). 0: no jump.
        The channel is not stepped meanwhile.
    """

    latency: float = 0.0
    burst_probability: float = 0.0
    burst_duration: float = 0.0
    duplicate_probability: float = 0.0
    reorder_probability: float = 0.0
    clock_jump_at: float = 0.0
    clock_jump_by: float = 0.0

    def __post_init__(self) -> None:
        """Refuse settings without meaning."""
        for name in ('latency', 'burst_duration', 'clock_jump_at', 'clock_jump_by'):
            nonnegative(name, getattr(self, name))
        for name in ('burst_probability', 'duplicate_probability', 'reorder_probability'):
            fraction(name, getattr(self, name))

    @property
    def clock_stall(self) -> tuple[float, float] | None:
        """Return the simulated time [s] the clock stalls over, (start, end), or None."""
        if self.clock_jump_by <= 0.0:
            return None
        return (self.clock_jump_at, self.clock_jump_at + self.clock_jump_by)


class RangeChannel:
    """
    The path from the sensor to the pursuer: sample, then faults, then delivery.

    :meth:`step` is called at each sensor sample time with the true range and
    returns the ``(stamp, value)`` messages delivered at that time (maybe none,
    maybe several). The plant node and the offline simulator both use it.
    """

    def __init__(self, sensor: RangeSensorConfig, faults: FaultConfig | None = None,
                 seed: int = 0) -> None:
        """Create the channel; the fault draws are a stream of their own (``faults``)."""
        self.sensor = RangeSensor(sensor, seed)
        self.faults = faults or FaultConfig()
        self._draws = Stream(seed, STREAMS['faults'])
        self._queue: list[tuple[float, float]] = []
        self._held: tuple[float, float] | None = None
        self._silent_until = -math.inf

    def step(self, t: float, true_range: float,
             travel: float = 0.0) -> list[tuple[float, float]]:
        """Sample at time t [s] (both ends moved ``travel`` [m]); return what arrives at t."""
        f = self.faults
        u_burst, u_dup, u_reorder = self._draws.draw()
        reading = self.sensor.measure(true_range, t, travel)
        if t < self._silent_until:
            reading = None
        elif u_burst < f.burst_probability and f.burst_duration > 0.0:
            self._silent_until = t + f.burst_duration
            reading = None
        if reading is not None:
            self._queue.append((t, reading))
        if f.latency == 0.0:            # nothing waits: every reading is due at once
            due, self._queue = self._queue, []
        else:
            due = [m for m in self._queue if m[0] + f.latency <= t + 1e-9]
            self._queue = [m for m in self._queue if m[0] + f.latency > t + 1e-9]
        out: list[tuple[float, float]] = []
        for msg in due:
            if self._held is None and u_reorder < f.reorder_probability:
                self._held = msg
                continue
            out.append(msg)
            if u_dup < f.duplicate_probability:
                out.append(msg)
            if self._held is not None:
                out.append(self._held)
                self._held = None
        return out
