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
``calibrate``: a range sensor's offset, scale and noise from a recording with a reference.

Reads a CSV file with a header row naming its columns: ``t`` (stamp [s],
increasing), ``range`` (the sensor's reading [m]; empty, NaN or <= 0 where it
gave none) and ``reference`` (the true range at that stamp [m]: a tape
measure at static distances, motion capture, both robots' poses; empty where
unknown), and optionally ``speed`` (the moving end's speed [m/s], for the
correlation length in distance travelled). Other columns are ignored.

Prints the fit (:func:`~rangeguide_ros.core.world.calibration.calibrate`: offset,
scale, white and correlated noise with its correlation time and length, spikes,
the sensor's rate and stamp jitter); ``--write PATH`` writes a params-file
snippet the pursuer takes (``range_offset``, ``range_scale``,
``range_noise_std``, and the estimator and law settings the project knows best
for the errors found: ``config/noisy_uwb.yaml``'s for white errors,
``config/uwb_multipath.yaml``'s when the correlated part dominates); ``--figure
PATH`` draws the residual against the reference and its autocovariance beside the
fitted model. Exit code 0; 2 for
input it cannot use (one line).
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
from typing import Any, Sequence

import numpy as np

from ..app.cli import output_file_problem, Parser, run_cli
from ..core.errors import UserError
from ..core.files import write_atomic
from ..core.tables import read_columns
from ..core.world.calibration import (autocovariance, calibrate, Calibration, gains_for,
                                      GAINS_FROM)

COLUMNS = ('t', 'range', 'reference')
OPTIONAL = ('speed',)


def format_calibration(c: Calibration, source: str) -> str:
    """Return the printed report."""
    low, high = c.reference_span
    kind, gains = gains_for(c)
    length = ('' if math.isnan(c.correlation_length)
              else f', {c.correlation_length:.3f} m of travel')
    return '\n'.join([
        f'calibrate: {source}: {c.readings} readings, reference {low:.2f}-{high:.2f} m',
        f'  reading = {c.scale:.5f} * reference {"-" if c.offset < 0 else "+"} '
        f'{abs(c.offset):.4f} m',
        f'  noise left: {c.std:.4f} m = white {c.white_std:.4f} m + correlated '
        f'{c.correlated_std:.4f} m (Gauss-Markov, time constant {c.correlation_time:.3f} s'
        f'{length})',
        f'  spikes: {100.0 * c.spike_rate:.2f} % of the readings, {100.0 * c.spike_up:.0f} % '
        f'of them upward, largest {c.spike_max:.3f} m',
        f'  rate {c.rate_hz:.3f} Hz; stamp gaps: std {1e3 * c.gap_std:.2f} ms, largest '
        f'{1e3 * c.gap_max:.1f} ms',
        f'  the pursuer: range_offset {c.offset:.4f}, range_scale {c.scale:.5f}, '
        f'range_noise_std {c.calibrated_std:.4f}',
        f'  gains: {_gains_note(kind)} (' + ', '.join(
            f'{k} {v}' for k, v in gains.items()) + ')'])


def snippet(c: Calibration, source: str) -> str:
    """
    Return the params-file snippet for the pursuer: the calibration and the gains for it.

    The gains are :func:`~rangeguide_ros.core.world.calibration.gains_for` the errors
    found: those of ``config/noisy_uwb.yaml`` for white errors, of
    ``config/uwb_multipath.yaml`` when the correlated part dominates.
    """
    kind, gains = gains_for(c)
    return (f'# calibrate: from {source} ({c.readings} readings)\n'
            '/**/pursuer:\n'
            '  ros__parameters:\n'
            f'    range_offset: {c.offset:.4f}\n'
            f'    range_scale: {c.scale:.5f}\n'
            f'    range_noise_std: {c.calibrated_std:.4f}   # white {c.white_std:.4f} + '
            f'correlated {c.correlated_std:.4f} over {c.correlation_time:.2f} s\n'
            f'    # {_gains_note(kind)}\n'
            f'    # (for a 0.5 m/s pursuer and a 0.15 m/s target: for other speeds keep\n'
            f'    # v* = gamma * delta below v_2 - v_1, then run check on your file)\n'
            f'    estimator: {gains["estimator"]}\n'
            f'    gamma: {gains["gamma"]}\n'
            f'    delta: {gains["delta"]}\n'
            '    turn:\n'
            f'      accel_noise: {gains["turn.accel_noise"]}\n')


def _gains_note(kind: str) -> str:
    """Return why these gains, in one line."""
    why = ('the correlated part dominates' if kind == 'correlated'
           else 'the errors are mostly white')
    return f'{why}: the gains of {GAINS_FROM[kind]}'


def draw(path: Path, data: dict[str, np.ndarray], c: Calibration) -> None:
    """Write :func:`residual_figure` as a PNG."""
    from ..app.figures import save_figure
    save_figure(residual_figure(data, c), path)


def residual_figure(data: dict[str, np.ndarray], c: Calibration) -> Any:
    """Return the residual against the reference and its autocovariance with the model."""
    from ..app.figures import plt
    z, ref = data['range'], data['reference']
    r = z - (c.scale * ref + c.offset)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    # the residuals on their own scale; the spikes marked at its edge, not squeezing it
    scale = max(6.0 * c.std, 1e-3)
    spikes = np.isfinite(r) & (np.abs(r) > scale)
    left.plot(ref[~spikes], r[~spikes], '.', ms=1.5, label='residual')
    for sign, marker in ((1.0, 'r^'), (-1.0, 'rv')):
        these = spikes & (np.sign(r) == sign)
        if these.any():
            left.plot(ref[these], np.full(int(these.sum()), sign * scale * 0.97), marker, ms=4,
                      label=f'{int(these.sum())} spikes {"above" if sign > 0 else "below"} '
                            f'{sign * scale:+.2f} m (at the edge)')
    if spikes.any():
        left.legend(loc='lower right', fontsize=8)
    left.set_ylim(-scale, scale)
    left.set(xlabel='reference [m]', ylabel='reading - fit [m]',
             title=f'offset {c.offset:+.3f} m, scale {c.scale:.4f}')
    e = np.where(np.abs(r) <= max(5.0 * c.std, 0.2), r, np.nan)
    e = e - np.nanmean(e)
    period = 1.0 / c.rate_hz
    lags = np.arange(0, max(3, int(4 * c.correlation_time / period)) + 1)
    acov = [autocovariance(e, int(k)) for k in lags]
    right.plot(lags * period, acov, '.', label='residual')
    tau = c.correlation_time or period
    model = c.correlated_std ** 2 * np.exp(-lags * period / tau)
    model[0] += c.white_std ** 2
    right.plot(lags * period, model, '-', label='white + Gauss-Markov fit')
    right.set(xlabel='lag [s]', ylabel='autocovariance [m^2]')
    right.legend()
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``calibrate``."""
    parser = Parser(prog='calibrate', description=__doc__.strip().splitlines()[0])
    parser.add_argument('csv', type=Path, help='CSV with columns t, range, reference '
                        '(optional: speed)')
    parser.add_argument('--write', type=Path, metavar='PATH',
                        help='write a params-file snippet for the pursuer')
    parser.add_argument('--figure', type=Path, metavar='PATH', help='draw a PNG')
    args = parser.parse_args(argv)
    for option, path in (('--write', args.write), ('--figure', args.figure)):
        if path is not None and (problem := output_file_problem(option, path, (args.csv,))):
            parser.error(problem)

    def body() -> int:
        data = read_columns(args.csv, COLUMNS, OPTIONAL)
        try:
            result = calibrate(data['t'], data['range'], data['reference'], data.get('speed'))
        except UserError as err:
            raise UserError(f'{args.csv}: {err}') from None
        print(format_calibration(result, str(args.csv)))
        if args.write is not None:
            write_atomic(args.write, snippet(result, args.csv.name))
            print(f'written: {args.write}')
        if args.figure is not None:
            draw(args.figure, data, result)
            print(f'written: {args.figure}')
        return 0
    return run_cli('calibrate', body)


if __name__ == '__main__':
    sys.exit(main())
