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

"""csv2bag (#26): a user's range log becomes a bag the pursuer's tools replay."""

from pathlib import Path

import pytest
from rangeguide_ros.bag.storage import deserialize, read_bag
from rangeguide_ros.tools import csv2bag, regress

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def _log(path, rows, header='t,range,variance'):
    path.write_text(header + '\n' + ''.join(','.join(map(str, r)) + '\n' for r in rows))
    return path


def test_a_log_stamped_since_boot_becomes_range_messages_that_regress_replays(tmp_path, capsys):
    rows = [(100.0 + 0.05 * k, round(2.0 + 0.01 * k, 4), 0.0025) for k in range(200)]
    rows[7] = (rows[7][0], '', 0.0025)               # no reading in that row: no message
    csv = _log(tmp_path / 'log.csv', rows)
    assert csv2bag.main([str(csv), str(tmp_path / 'bag'), '--frame-id', 'uwb0']) == 0
    got = [(log, deserialize(data, kind)) for _, kind, log, data in read_bag(tmp_path / 'bag')]
    assert len(got) == 199
    for (log, msg), row in zip(got, rows[:7] + rows[8:]):
        assert log == round(row[0] * 1e9)                                # logged at its stamp
        assert msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec == log
        assert msg.range == pytest.approx(row[1]) and msg.variance == pytest.approx(0.0025)
        assert (msg.min_range, msg.header.frame_id) == (pytest.approx(0.05), 'uwb0')
        assert msg.max_range == 100.0
    capsys.readouterr()
    # the pursuer step replays it: two configurations compared on the log (what-if)
    assert regress.main([str(tmp_path / 'bag'), '--params', str(CONFIG / 'robot.yaml'),
                         '--against', str(CONFIG / 'noisy_uwb.yaml'),
                         '--out', str(tmp_path)]) in (0, 1)
    assert '199 ranges' in capsys.readouterr().out


@pytest.mark.parametrize('case', ['no range column', 'not a number', 'decreasing', 'limits',
                                  'bag exists', 'missing file', 'relative topic'])
def test_csv2bag_refuses_unusable_input_in_one_line(tmp_path, capsys, case):
    csv = _log(tmp_path / 'log.csv', [(0.0, 2.0, 0.0), (0.1, 2.0, 0.0)])
    args = [str(csv), str(tmp_path / 'bag')]
    if case == 'no range column':
        _log(csv, [(0.0, 2.0)], header='t,distance')
    elif case == 'not a number':
        _log(csv, [(0.0, 'two', 0.0)])
    elif case == 'decreasing':
        _log(csv, [(1.0, 2.0, 0.0), (0.5, 2.0, 0.0)])
    elif case == 'limits':
        args += ['--min-range', '0', '--max-range', '0']
    elif case == 'bag exists':
        (tmp_path / 'bag').mkdir()
    elif case == 'missing file':
        args[0] = str(tmp_path / 'nope.csv')
    else:
        args += ['--topic', 'range']
    try:
        code = csv2bag.main(args)
    except SystemExit as stop:           # the argument parser's refusal
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and 'Traceback' not in err, err
    assert case == 'bag exists' or not (tmp_path / 'bag').exists()
