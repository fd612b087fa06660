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
Write ``fast_run_mm.npz`` (this folder) from the shared ``fast_run.npz``; ``load`` reads it.

    python test/data/uwb_lias/derive.py ../shared/data/uwb_lias/fast_run.npz

Kept: per tag-anchor pair, the reading's error (reading - true range) in whole
millimetres (-32768: no reading) and the true range as millimetre steps from its
first value; the rows where the motion capture is trustworthy; the arrival
stamps in microseconds; each tag's speed in mm/s. The frame base is 100 Hz.
"""

from pathlib import Path
import sys

import numpy as np

HERE = Path(__file__).parent
DERIVED = HERE / 'fast_run_mm.npz'
RATE = 100.0           # [Hz] the UWB frames
NONE = -32768          # error_mm where the pair gave no reading


def derive(source: Path, target: Path = DERIVED) -> None:
    """Write the compact file from the shared run."""
    z = np.load(source)
    t = z['t']
    true = np.round(z['true_range'].astype(float) * 1000.0).astype(np.int64)
    error = z['reading'].astype(float) - z['true_range'].astype(float)
    pose = z['tag_pose'].astype(float)
    speed = np.stack([np.r_[0.0, np.hypot(*np.diff(pose[k, :, :2], axis=0).T) / np.diff(t)]
                      for k in range(pose.shape[0])])
    np.savez_compressed(
        target, pairs=z['pairs'],
        error_mm=np.where(np.isfinite(error), np.round(error * 1000.0), NONE).astype(np.int16),
        true_first_mm=true[0], true_step_mm=np.diff(true, axis=0).astype(np.int16),
        truth_valid=z['truth_valid'],
        t_arrival_us=np.round(z['t_arrival'] * 1e6).astype(np.int64),
        tag_speed_mm_s=np.round(speed * 1000.0).astype(np.uint16))


def load(path: Path = DERIVED) -> dict:
    """
    Return the run: ``t``, ``t_arrival`` [s]; ``reading``, ``true_range`` [m] (N, pairs).

    Also ``pairs`` (``a<anchor>-t<tag>``), ``truth_valid`` and ``speed`` [m/s] of
    each pair's tag (N, pairs). A reading is NaN where there was none.
    """
    z = np.load(path)
    true = np.vstack([z['true_first_mm'][None, :],
                      z['true_first_mm'] + np.cumsum(z['true_step_mm'].astype(np.int64),
                                                     axis=0)]) / 1000.0
    err = z['error_mm'].astype(float)
    err[z['error_mm'] == NONE] = np.nan
    pairs = [str(p) for p in z['pairs']]
    tags = [int(p.split('-t')[1]) for p in pairs]
    n = true.shape[0]
    return {'t': np.arange(n) / RATE, 't_arrival': z['t_arrival_us'] / 1e6,
            'reading': true + err / 1000.0, 'true_range': true, 'pairs': pairs,
            'truth_valid': z['truth_valid'],
            'speed': (z['tag_speed_mm_s'].astype(float) / 1000.0)[tags].T}


if __name__ == '__main__':
    derive(Path(sys.argv[1]))
    print(f'written: {DERIVED} ({DERIVED.stat().st_size} bytes)')
