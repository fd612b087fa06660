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
Regression tests against the committed reference bags in bags/.

The recorded range stream reproducing the recorded commands is
``test_regress.py`` (with the pytest helper users get). Closed loop: each bag's
metrics equal the numbers stored beside it. Format: both readers open the bags;
metadata.yaml is complete.
"""

import json
import math

from conftest import ROOT
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rangeguide_ros.bag.run import read_run
from rosbags.rosbag2 import Reader
import yaml

BAGS = ['paper_steady', 'paper_maneuver', 'noisy_uwb']
# Stated tolerances of the closed-loop comparison (the runs are deterministic, so
# these only absorb floating-point differences between machines).
TOLERANCES = {'settle_time': 0.05, 'steady_rms': 1e-4, 'steady_max': 1e-4,
              'mean_abs_psi_dot': 1e-4, 'switches': 2, 'duration': 1e-9}


def _note(name):
    return json.loads((ROOT / 'bags' / f'{name}.json').read_text())


@pytest.mark.parametrize('name', BAGS)
def test_closed_loop_metrics_match_the_stored_ones(name):
    note = _note(name)
    got = read_run(ROOT / 'bags' / name).metrics(note['d0'], note['band']).as_json_dict()

    def same(a, b, tol):
        return a == b or (a is not None and b is not None and abs(a - b) <= tol)
    diffs = [f'{k}: expected {note["metrics"][k]}, got {got[k]}' for k, tol in TOLERANCES.items()
             if not same(note['metrics'][k], got[k], tol)]
    assert not diffs, f'{name} behaviour changed:\n' + '\n'.join(diffs)


@pytest.mark.parametrize('name', BAGS)
def test_bags_open_with_both_readers_and_metadata_is_complete(name):
    path = ROOT / 'bags' / name
    assert sum(p.stat().st_size for p in path.iterdir()) < 3_000_000   # poses and events
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    for key in ('duration', 'starting_time', 'message_count', 'topics_with_message_count',
                'compression_format', 'compression_mode', 'relative_file_paths', 'files',
                'custom_data', 'ros_distro'):
        assert key in info, key
    for entry in info['topics_with_message_count']:
        meta = entry['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'].startswith('RIHS01_')
        assert isinstance(meta['offered_qos_profiles'], list) and meta['offered_qos_profiles']
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    with Reader(path) as reader:
        seen = {}
        for connection, _, _ in reader.messages():
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
        assert seen == counts
    with open(path / info['relative_file_paths'][0], 'rb') as f:
        ranges = [m.range for _, _, _, m in
                  make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                      topics=['/range'])]
    assert len(ranges) == counts['/range'] and all(math.isfinite(r) for r in ranges)
    # Jazzy's Range has `variance`: the recorded definition must carry it
    with open(path / info['relative_file_paths'][0], 'rb') as f:
        schemas = make_reader(f).get_summary().schemas.values()
    assert any(s.name == 'sensor_msgs/msg/Range' and b'float32 variance' in s.data
               for s in schemas)


def test_noisy_bag_is_noisy():
    run = read_run(ROOT / 'bags' / 'noisy_uwb')
    t_idx = np.searchsorted(run.t, run.range_t)
    noise = run.range_m - run.d[np.clip(t_idx, 0, run.t.size - 1)]
    assert np.std(noise) == pytest.approx(0.05, rel=0.1)
