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
The closed loop on real UWB errors: the shared run's error streams in ``noisy_uwb.yaml``.

    python bench/real_uwb.py [--workers N] [--out-dir DIR]

Each of the 24 tag-anchor pairs of ``test/data/uwb_lias`` gives two streams:
one half of the run is replayed (``sensor.trace``, by time, wrapping over the
150 s run; the pair's own scale error as ``sensor.scale``), and ``calibrate``
on the other half gives the pursuer's ``range_offset``, ``range_scale`` and
``range_noise_std``. Per stream five runs, judged by the RMS of |d - d0| over
the last 50 s: ``raw`` (the default, uncalibrated), ``calibrated``, ``exact``
(calibrated, the exact d' fed to the law: the floor the estimator is measured
against), ``gaussian`` (white noise of the calibrated spread) and ``model``
(the correlated model with the figures ``calibrate`` gave), and ``agile`` with its
floor ``agile_exact`` (calibrated, :data:`AGILE` gains, those of
``config/uwb_multipath.yaml``; and both gains on the synthetic
sensor of ``noisy_uwb.yaml``, seeds 0-9). Prints one line per
kind: median and worst RMS, streams within 0.05 m, the nearest approach and the
largest growth of the range; ``config/uwb_multipath.yaml`` as it ships (the correlated
model fitted to the run, seeds 0-47) beside the real streams with its gains; and the
calibrated runs' d' error against the PCRB of white noise and of the measured
correlated error.
"""

import argparse
from dataclasses import replace
import json
import math
from pathlib import Path
import sys
import tempfile

import numpy as np
from rangeguide_ros.app.parallel import Runner
from rangeguide_ros.core.analysis.pcrb import matched_accel_std, rate_bound, reading_samples
from rangeguide_ros.core.world.calibration import calibrate, gains_for
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import load_params_file, scenario_from_file

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config' / 'noisy_uwb.yaml'
KINDS = ('raw', 'calibrated', 'exact', 'gaussian', 'model', 'agile', 'agile_exact', 'snippet',
         'snippet_exact')
# gains for correlated errors (docs/estimation.md), as config/uwb_multipath.yaml ships them:
# a steeper chi at the same v* = 0.249 m/s, a filter that lets d'' move more
MULTIPATH = ROOT / 'config' / 'uwb_multipath.yaml'
AGILE = {name: load_params_file(MULTIPATH)['pursuer'][name]
         for name in ('gamma', 'delta', 'turn.accel_noise')}
kinds: dict[str, int] = {}      # streams per kind of error calibrate found (its snippet's gains)


def _load():
    sys.path.insert(0, str(ROOT / 'test' / 'data' / 'uwb_lias'))
    try:
        from derive import load
    finally:
        sys.path.pop(0)
    return load()


def run_one(job):
    """
    Simulate one (name, plant, pursuer, exact, errors) job; return name and figures.

    The figures: (rms, nearest, growth), and with ``errors`` (the calibration's white
    std, correlated std and correlation time) the d' RMS error over the last 50 s with
    two PCRBs of the same path (Singer prior): white noise of the calibrated spread,
    and the white part with the correlated one as a Gauss-Markov error.
    """
    name, plant, pursuer, exact, errors = job
    sc = scenario_from_file(CONFIG, {'plant': plant, 'pursuer': pursuer})
    r = simulate(replace(sc, exact_rate=True) if exact else sc)
    late = r.t >= r.t[-1] - 50.0
    d0 = sc.law.d0
    out = (float(np.sqrt(np.mean((r.d[late] - d0) ** 2))), float(r.d.min()),
           float(r.d.max() - r.d[0]))
    if errors is None:
        return name, out
    tr, *args = reading_samples(r)
    accel = matched_accel_std(r.t, r.target)
    white = rate_bound(tr, *args, information=1.0 / errors['std'] ** 2, accel_std=accel)
    corr = rate_bound(tr, *args, information=1.0 / errors['white'] ** 2, accel_std=accel,
                      error_std=errors['correlated'], error_time=errors['time'])
    tail = tr >= tr[-1] - 50.0
    err = r.d_dot_hat - r.true_rate()
    return name, out + (float(np.sqrt(np.nanmean(err[late] ** 2))),
                        float(np.sqrt(np.mean(white[tail] ** 2))),
                        float(np.sqrt(np.mean(corr[tail] ** 2))))


def jobs(folder):
    """Write the replayed halves as traces; return every job."""
    run = _load()
    kinds.clear()
    t = run['t']
    n = t.size
    half = n // 2
    out = []
    for j, pair in enumerate(run['pairs']):
        z = run['reading'][:, j]
        d = np.where(run['truth_valid'], run['true_range'][:, j], np.nan)
        whole = calibrate(t, z, d)
        for h, (rows, other) in enumerate([(slice(half, n), slice(0, half)),
                                           (slice(0, half), slice(half, n))]):
            cal = calibrate(t[other], z[other], d[other], run['speed'][other, j])
            error = z[rows] - whole.scale * d[rows]     # the offset and what is left
            path = folder / f'{pair}_{h}.csv'
            with open(path, 'w') as f:
                f.write('t,error\n')
                for ti, ei in zip(t[rows] - t[rows][0], error):
                    f.write(f'{ti:.3f},{"" if math.isnan(ei) else f"{ei:.4f}"}\n')
            stream = f'{pair}_{h}'
            trace = {'sensor.noise_std': 0.0, 'sensor.scale': whole.scale,
                     'sensor.trace': str(path)}
            told = {'range_offset': cal.offset, 'range_scale': cal.scale,
                    'range_noise_std': max(cal.calibrated_std, 1e-3)}
            kind, chosen = gains_for(cal)       # what calibrate's snippet carries
            sensor = {'sensor.bias': cal.offset, 'sensor.scale': cal.scale}
            model = {**sensor, 'sensor.noise_std': cal.white_std,
                     'sensor.correlated_std': cal.correlated_std,
                     'sensor.correlation_length': max(cal.correlation_length, 1e-3),
                     'sensor.spike_probability': cal.spike_rate,
                     'sensor.spike_max': max(cal.spike_max, 0.2)}
            errors = {'std': max(cal.calibrated_std, 1e-3), 'white': max(cal.white_std, 1e-3),
                      'correlated': max(cal.correlated_std, 1e-3),
                      'time': max(cal.correlation_time, 0.05)}
            out += [(f'{stream} raw', trace, {}, False, None),
                    (f'{stream} calibrated', trace, told, False, errors),
                    (f'{stream} exact', trace, told, True, None),
                    (f'{stream} gaussian', {**sensor, 'sensor.noise_std': cal.std}, told, False,
                     None),
                    (f'{stream} model', model, told, False, None),
                    (f'{stream} agile', trace, {**told, **AGILE}, False, None),
                    (f'{stream} agile_exact', trace, {**told, **AGILE}, True, None),
                    (f'{stream} snippet', trace, {**told, **chosen}, False, None),
                    (f'{stream} snippet_exact', trace, {**told, **chosen}, True, None)]
            kinds[kind] = kinds.get(kind, 0) + 1
    return out


def synthetic(job):
    """Return the RMS of |d - d0| over the last ``tail`` s of (params file, seed, gains, tail)."""
    config, seed, over, tail = job
    sc = scenario_from_file(config, {'plant': {'seed': seed}, 'target_sim': {'seed': seed},
                                     'pursuer': over})
    r = simulate(sc)
    late = r.t >= r.t[-1] - tail
    return float(np.sqrt(np.mean((r.d[late] - sc.law.d0) ** 2)))


def main():
    """Run every stream and print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--workers', type=int, default=1)
    parser.add_argument('--out-dir', type=Path, help='write every run as JSON here')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        with Runner(args.workers) as runner:
            results = runner.run(run_one, jobs(Path(folder)))
            seeds = runner.run(synthetic, [(CONFIG, k, g, 20.0) for g in ({}, AGILE)
                                           for k in range(10)])
            model = np.array(runner.run(synthetic, [(MULTIPATH, k, {}, 50.0)
                                                    for k in range(48)]))
    if args.out_dir is not None:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        (args.out_dir / 'real_uwb.json').write_text(json.dumps(results))
    by, rates = {}, []
    for name, (rms, near, growth, *rate) in results:
        stream, kind = name.split()
        by.setdefault(kind, {})[stream] = (rms, near, growth)
        if rate:
            rates.append(rate)
    for kind in KINDS:
        a = np.array(list(by[kind].values()))
        print(f'{kind:10s} {len(a)} streams: median RMS {np.median(a[:, 0]):.4f} m, worst '
              f'{a[:, 0].max():.4f} m, {(a[:, 0] <= 0.05).sum()} within 0.05 m; nearest '
              f'{a[:, 1].min():.3f} m, largest growth {a[:, 2].max():.3f} m')
    ratio = np.array([by['model'][s][0] / by['calibrated'][s][0] for s in by['model']])
    floor = np.array([by['calibrated'][s][0] / by['exact'][s][0] for s in by['exact']])
    print(f'model / real (calibrated), per stream: median {np.median(ratio):.3f}, '
          f'{(np.abs(ratio - 1.0) <= 0.25).sum()} of {ratio.size} within 25 %')
    print(f'calibrated / exact floor: median {np.median(floor):.2f}, worst {floor.max():.2f}')
    agile = np.array([by['agile'][s][0] / by['agile_exact'][s][0] for s in by['agile']])
    print(f'agile / its exact floor: median {np.median(agile):.2f}, worst {agile.max():.2f}')
    routed = np.array([by['snippet'][s][0] / by['snippet_exact'][s][0] for s in by['snippet']])
    medians = [np.median([v[0] for v in by[k].values()]) for k in ('snippet', 'snippet_exact')]
    print(f'calibrate, then its snippet (gains per stream: {kinds}): median ratio to its exact '
          f'floor {np.median(routed):.2f}, worst {routed.max():.2f}; median RMS over the '
          f'median floor {medians[0] / medians[1]:.2f}')
    shipped, steep = np.array(seeds[:10]), np.array(seeds[10:])
    print(f'synthetic noisy_uwb.yaml, seeds 0-9, last-20-s RMS: shipped gains median '
          f'{np.median(shipped):.4f} worst {shipped.max():.4f} m; AGILE median '
          f'{np.median(steep):.4f} worst {steep.max():.4f} m, better on '
          f'{(steep < shipped).sum()} of 10 seeds')
    real = np.array(list(by['agile'].values()))[:, 0]
    print(f'config/uwb_multipath.yaml (the fitted model, AGILE gains), seeds 0-47, last 50 s: '
          f'median {np.median(model):.4f} worst {model.max():.4f} m; the real streams with the '
          f'same gains {np.median(real):.4f}, {real.max():.4f} m (median ratio '
          f'{np.median(model) / np.median(real):.3f})')
    e, white, corr = np.array(rates).T
    print(f"calibrated d' RMS error: median {np.median(e):.4f} m/s; PCRB (Singer) with white "
          f'noise of the calibrated spread {np.median(white):.4f} (ratio median '
          f'{np.median(e / white):.2f}), with the correlated error {np.median(corr):.4f} '
          f'(ratio median {np.median(e / corr):.2f}, smallest {np.min(e / corr):.2f}, '
          f'largest {np.max(e / corr):.2f})')


if __name__ == '__main__':
    main()
