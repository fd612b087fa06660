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
A range sensor's errors from a recording with a reference.

:func:`calibrate` fits ``reading = scale * reference + offset`` to the readings
that are not spikes, then splits what remains into a white part and a
first-order Gauss-Markov part (exponentially correlated, as UWB multipath over
a short travel): with ``e`` the residual and ``C(k)`` its autocovariance at lag
``k`` samples, ``C(0) = s_c^2 + s_w^2`` and ``C(k) = s_c^2 rho^k`` for ``k >= 1``;
``s_c`` and ``rho`` come from a straight-line fit of ``log C(k)`` over the lags
where ``C`` is still above ``C(1) / e``. A spike is a reading farther from the
fit than :data:`SPIKE_K` robust standard deviations (the median absolute
deviation times 1.4826) and at least :data:`SPIKE_MIN` m.

The sample period is the median gap between the stamps; the stamps' jitter is
reported (the standard deviation and the largest of the gaps). The readings are
taken as a sequence on that period (the correlation time is in samples times
the period); with the moving end's speed, the correlation length in distance
travelled too.

Pure numpy; the ``calibrate`` tool (``rangeguide_ros.tools.calibrate``) reads the
files and writes the report.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from ..errors import ConfigError

__all__ = ['Calibration', 'GAINS', 'GAINS_FROM', 'SPIKE_K', 'SPIKE_MIN', 'autocovariance',
           'calibrate', 'gains_for', 'gauss_markov_fit']

SPIKE_K = 5.0        # a spike is beyond this many robust standard deviations of the fit
SPIKE_MIN = 0.2      # [m] and beyond this
MIN_READINGS = 50    # fewer usable readings say nothing about correlation


@dataclass(frozen=True)
class Calibration:
    """
    What a recording says about its sensor (lengths in m, times in s).

    :param readings: readings used (finite, positive, with a finite reference).
    :param offset: ``reading = scale * reference + offset``: the constant part [m].
    :param scale: the proportional part.
    :param std: standard deviation of what the fit leaves, spikes left out [m].
    :param white_std: its white part [m].
    :param correlated_std: its Gauss-Markov part [m].
    :param correlation_time: the Gauss-Markov part's time constant [s] (0: none found).
    :param correlation_length: the same in distance travelled [m] (NaN: no speed given).
    :param spike_rate: fraction of the readings that are spikes.
    :param spike_up: fraction of the spikes above the fit.
    :param spike_max: largest spike's distance from the fit [m] (0: none).
    :param rate_hz: the sensor's rate (from the median stamp gap) [Hz].
    :param gap_std: standard deviation of the stamp gaps [s].
    :param gap_max: largest stamp gap [s].
    :param reference_span: smallest and largest reference range [m].
    """

    readings: int
    offset: float
    scale: float
    std: float
    white_std: float
    correlated_std: float
    correlation_time: float
    correlation_length: float
    spike_rate: float
    spike_up: float
    spike_max: float
    rate_hz: float
    gap_std: float
    gap_max: float
    reference_span: tuple[float, float]

    @property
    def calibrated_std(self) -> float:
        """Return the noise std of a calibrated range, the pursuer's ``range_noise_std`` [m]."""
        return self.std / self.scale

    @property
    def correlated(self) -> bool:
        """Tell whether the correlated part dominates (then :data:`GAINS` ``correlated``)."""
        return self.correlated_std > self.white_std


# The estimator and law settings the project knows best for each kind of error, for the
# speeds of config/noisy_uwb.yaml (a 0.5 m/s pursuer, a 0.15 m/s target): white errors,
# that file's own; correlated (multipath), config/uwb_multipath.yaml's (docs/estimation.md,
# "Real UWB errors"). test_calibration.py holds them equal to the files.
GAINS = {
    'white': {'estimator': 'kalman_turn', 'gamma': 0.3, 'delta': 0.83,
              'turn.accel_noise': 0.001},
    'correlated': {'estimator': 'kalman_turn', 'gamma': 1.0, 'delta': 0.249,
                   'turn.accel_noise': 0.01},
}
GAINS_FROM = {'white': 'config/noisy_uwb.yaml', 'correlated': 'config/uwb_multipath.yaml'}


def gains_for(c: Calibration) -> tuple[str, dict[str, object]]:
    """Return the kind of the errors (``white``, ``correlated``) and its :data:`GAINS`."""
    kind = 'correlated' if c.correlated else 'white'
    return kind, dict(GAINS[kind])


def autocovariance(e: np.ndarray, lag: int) -> float:
    """Return the autocovariance of a zero-mean ``e`` at ``lag`` samples, NaN left out pairwise."""
    n = e.size
    finite = np.isfinite(e)
    z = np.where(finite, e, 0.0)
    both = finite[:n - lag] & finite[lag:]
    count = int(both.sum())
    return float(np.dot(z[:n - lag], z[lag:]) / count) if count else math.nan


def gauss_markov_fit(e: np.ndarray, max_lag: int) -> tuple[float, float, float]:
    """
    Return (white std, correlated std, rho per sample) of a zero-mean residual ``e``.

    ``e`` may hold NaN (left out pairwise). The residual is white (correlated part 0,
    rho 0) unless its lag-1 autocorrelation stands out of what white noise shows
    (more than 3 / sqrt(n): a white residual's lag-1 value has standard deviation
    1 / sqrt(n)) and the fitted time constant exceeds one sample: a decay within one
    period is no correlation a filter could use (before, white noise with one
    negative lag-2 value was fitted as all correlated, time constant 0).
    """
    c = [autocovariance(e, 0), autocovariance(e, 1)]
    n = int(np.isfinite(e).sum())
    white = (math.sqrt(max(c[0], 0.0)), 0.0, 0.0)
    if not (c[0] > 0.0 and c[1] > 3.0 * c[0] / math.sqrt(max(n, 1))):
        return white
    floor = c[1] * math.exp(-1.0)
    while len(c) <= max_lag and c[-1] > floor:   # lags 1..len(c)-2 stay above C(1)/e^2
        c.append(autocovariance(e, len(c)))
    lags = np.array([k for k in range(1, len(c)) if c[k] > 0.0 and (k == 1 or c[k] > floor)])
    if lags.size < 2:
        return white                    # it fell below C(1)/e within one lag: no time constant
    logs = np.log(np.asarray(c)[lags])
    slope, intercept = np.polyfit(lags, logs, 1)
    rho = min(math.exp(slope), 1.0 - 1e-9)
    if not rho > math.exp(-1.0):        # a time constant below the sample period: white
        return white
    var_c = min(math.exp(intercept), c[0])
    return math.sqrt(max(c[0] - var_c, 0.0)), math.sqrt(var_c), rho


def calibrate(t: np.ndarray, reading: np.ndarray, reference: np.ndarray,
              speed: np.ndarray | None = None) -> Calibration:
    """
    Return a sensor's calibration from readings and a reference range (see the module).

    :param t: stamps [s], increasing.
    :param reading: the sensor's ranges [m] (NaN, inf or <= 0: not used).
    :param reference: the true ranges at the same stamps [m].
    :param speed: the moving end's speed [m/s], for the correlation length.
    :raises ConfigError: with one line if the data cannot be calibrated on.
    """
    t, z, ref = (np.asarray(a, dtype=float) for a in (t, reading, reference))
    if not (t.ndim == 1 and t.shape == z.shape == ref.shape):
        raise ConfigError(f'stamps, readings and reference must be one column each of the '
                          f'same length, got {t.shape}, {z.shape}, {ref.shape}')
    gaps = np.diff(t)
    if not (np.all(np.isfinite(t)) and np.all(gaps > 0.0)):
        raise ConfigError('the stamps must be finite and increasing')
    use = np.isfinite(z) & (z > 0.0) & np.isfinite(ref)
    if int(use.sum()) < MIN_READINGS:
        raise ConfigError(f'{int(use.sum())} usable readings (finite, positive, with a '
                          f'reference): at least {MIN_READINGS} needed')
    span = (float(ref[use].min()), float(ref[use].max()))
    if not span[1] - span[0] > 0.1:
        raise ConfigError(f'the reference spans only {span[0]:.3f}-{span[1]:.3f} m: offset '
                          'and scale need readings at two distances at least 0.1 m apart')
    inlier = use.copy()
    for _ in range(4):                  # fit, drop the spikes, fit again
        scale, offset = np.polyfit(ref[inlier], z[inlier], 1)
        r = z - (scale * ref + offset)
        mad = float(np.median(np.abs(r[use] - np.median(r[use]))))
        limit = max(SPIKE_K * 1.4826 * mad, SPIKE_MIN)
        new = use & (np.abs(r) <= limit)
        if np.array_equal(new, inlier):
            break
        inlier = new
    spikes = use & ~inlier
    e = np.where(inlier, r, math.nan)
    e -= np.nanmean(e)
    period = float(np.median(gaps))
    white, correlated, rho = gauss_markov_fit(e, max_lag=min(e.size // 10, 2000))
    tau = -period / math.log(rho) if rho > 0.0 else 0.0
    length = math.nan
    if speed is not None:
        v = np.asarray(speed, dtype=float)[inlier]
        length = tau * float(np.nanmean(np.abs(v))) if np.any(np.isfinite(v)) else math.nan
    n_spikes = int(spikes.sum())
    return Calibration(
        readings=int(use.sum()), offset=float(offset), scale=float(scale),
        std=float(np.nanstd(e)), white_std=white, correlated_std=correlated,
        correlation_time=tau, correlation_length=length,
        spike_rate=n_spikes / int(use.sum()),
        spike_up=float(np.mean(r[spikes] > 0.0)) if n_spikes else 0.0,
        spike_max=float(np.max(np.abs(r[spikes]))) if n_spikes else 0.0,
        rate_hz=1.0 / period, gap_std=float(np.std(gaps)), gap_max=float(gaps.max()),
        reference_span=span)
