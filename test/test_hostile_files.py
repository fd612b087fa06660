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
Hostile round two (#43) on the user's files and the tools: nothing lost, nothing half.

Inputs are read with limits (a device, a FIFO, a sparse file refused by type and size
before they are opened; a BOM and CRLF accepted); stamps that cannot be ROS stamps
are refused with a hint; outputs are written whole or not at all (a temporary file
renamed into place, a bag built beside its place) and checked before the work;
the result is printed before anything that can fail; a bag of another distribution
decodes with the schema it carries; a writer interrupted inside a write leaves the
bag as of its last flush, its metadata saying so; a scheduler that never answers is
one line.
"""

import errno
import math
import os
from pathlib import Path
import socket
import subprocess
import time

from conftest import CONFIG, executable, node_env
import numpy as np
import pytest
from rangeguide_ros.bag import storage
from rangeguide_ros.bag.run import read_run
from rangeguide_ros.bag.storage import BagWriter, read_bag, read_metadata
from rangeguide_ros.core.errors import ConfigError, UserError
from rangeguide_ros.core.files import new_folder, write_atomic
from rangeguide_ros.core.tables import MAX_LINE, read_columns
from rangeguide_ros.core.world.sensor import read_trace
from rangeguide_ros.tools import csv2bag, falsify


def _csv(path, text):
    path.write_bytes(text.encode('utf-8'))
    return path


@pytest.mark.parametrize('kind', ['/dev/zero', 'fifo', 'sparse 2 GiB', 'directory'])
def test_a_trace_that_is_no_file_is_refused_by_type_and_size_at_once(tmp_path, kind):
    if kind == 'fifo':
        path = tmp_path / 'fifo'
        os.mkfifo(path)
    elif kind == 'sparse 2 GiB':
        path = tmp_path / 'sparse.csv'
        with open(path, 'wb') as f:
            f.truncate(2 * 1024 ** 3 + 1)
    elif kind == 'directory':
        path = tmp_path
    else:
        path = Path(kind)
    started = time.monotonic()
    with pytest.raises(ConfigError) as err:
        read_trace(str(path))
    assert time.monotonic() - started < 5.0        # the bar; it never opens them
    text = str(err.value)
    assert '\n' not in text and str(path) in text
    assert any(word in text for word in ('FIFO', 'device', 'sparse', 'larger', 'directory'))


def test_bom_and_crlf_are_read_long_lines_and_nul_are_refused(tmp_path):
    data = read_columns(_csv(tmp_path / 'a.csv', '\ufefft,error\r\n0.0,0.1\r\n0.5,\r\n'),
                        ('t', 'error'))
    assert data['t'].tolist() == [0.0, 0.5] and data['error'][0] == 0.1
    assert math.isnan(data['error'][1])
    with pytest.raises(ConfigError, match='longer than'):
        read_columns(_csv(tmp_path / 'b.csv', 't,error\n' + '1' * (MAX_LINE + 10) + '\n'),
                     ('t', 'error'))
    with pytest.raises(ConfigError, match='NUL'):
        read_columns(_csv(tmp_path / 'c.csv', 't,error\n0\0,1\n'), ('t', 'error'))


def test_csv2bag_refuses_milliseconds_with_a_hint_and_leaves_no_half_bag(tmp_path, capsys):
    csv = _csv(tmp_path / 'ms.csv', 't,range\n' + ''.join(
        f'{1e12 + 50 * k},{2.0 + 0.01 * k}\n' for k in range(20)))
    assert csv2bag.main([str(csv), str(tmp_path / 'bag')]) == 2
    err = capsys.readouterr().err
    assert 'milliseconds?' in err and err.count('\n') == 1 and 'Traceback' not in err
    assert os.listdir(tmp_path) == ['ms.csv']         # no bag, no temporary folder
    _csv(csv, 't,range\n' + ''.join(f'{1e9 + 0.05 * k},{2.0}\n' for k in range(20)))
    assert csv2bag.main([str(csv), str(tmp_path / 'bag')]) == 0       # the rerun is free
    assert sum(1 for _ in read_bag(tmp_path / 'bag')) == 20


def test_csv2bag_stopped_inside_the_writing_leaves_nothing(tmp_path, monkeypatch):
    csv = _csv(tmp_path / 'log.csv', 't,range\n' + ''.join(
        f'{0.05 * k},{2.0}\n' for k in range(100)))
    real = BagWriter.write
    calls = []

    def stopped(self, *args):
        calls.append(1)
        if len(calls) == 50:
            raise KeyboardInterrupt
        return real(self, *args)
    monkeypatch.setattr(BagWriter, 'write', stopped)
    assert csv2bag.main([str(csv), str(tmp_path / 'bag')]) == 130
    assert os.listdir(tmp_path) == ['log.csv']


def test_an_output_that_cannot_be_written_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / 'tuned.yaml'
    path.write_text('the user file\n')

    def full(fd):
        raise OSError(errno.ENOSPC, 'No space left on device')
    monkeypatch.setattr(os, 'fsync', full)
    with pytest.raises(UserError, match='No space left on device; it is as it was'):
        write_atomic(path, 'new text\n' * 1000)
    assert path.read_text() == 'the user file\n' and os.listdir(tmp_path) == ['tuned.yaml']
    monkeypatch.undo()
    write_atomic(path, 'new text\n')
    assert path.read_text() == 'new text\n'
    with pytest.raises(KeyboardInterrupt):
        with new_folder(tmp_path / 'bag') as bag:
            bag.mkdir()
            (bag / 'part').write_text('x')
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == ['tuned.yaml']


def test_falsify_prints_its_result_before_a_write_that_fails(tmp_path, monkeypatch, capsys):
    def full(path, data):
        raise UserError(f'cannot write {path}: File too large; it is as it was')
    monkeypatch.setattr('rangeguide_ros.app.cases.write_atomic', full)
    monkeypatch.setattr('rangeguide_ros.core.world.targets.write_atomic', full)
    code = falsify.main([str(CONFIG / 'paper_steady.yaml'), '--population', '2',
                         '--generations', '1', '--out', str(tmp_path / 'worst')])
    out, err = capsys.readouterr()
    assert code == 2 and 'worst found after' in out, (out, err)
    errors = [line for line in err.splitlines() if 'error' in line]   # beside the progress
    assert len(errors) == 1 and 'File too large' in errors[0] and 'Traceback' not in err


@pytest.mark.slow
@pytest.mark.parametrize('tool,args', [
    ('falsify', ['--population', '2', '--generations', '1', '--out']),
    ('montecarlo', ['--runs', '2', '--falsify-runs', '0', '--out']),
    ('plot', ['--out']),
])
def test_an_output_folder_that_is_a_file_is_refused_before_the_work(tmp_path, tool, args):
    taken = tmp_path / 'taken'
    taken.write_text('a file of the user\n')
    first = str(CONFIG / 'paper_steady.yaml') if tool != 'plot' else str(
        Path(__file__).resolve().parents[1] / 'bags' / 'paper_steady')
    out = subprocess.run([str(executable(tool)), first, *args, str(taken)],
                         env=node_env('0'), capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert 'not a folder' in out.stderr and out.stdout == ''
    assert taken.read_text() == 'a file of the user\n'


@pytest.mark.slow
@pytest.mark.parametrize('tool', ['montecarlo', 'falsify'])
def test_a_scheduler_that_never_answers_is_one_line(tool):
    listener = socket.socket()
    listener.bind(('127.0.0.1', 0))
    listener.listen(5)                  # accepts, never speaks
    try:
        address = f'tcp://127.0.0.1:{listener.getsockname()[1]}'
        extra = ['--runs', '2', '--falsify-runs', '0'] if tool == 'montecarlo' else []
        out = subprocess.run([str(executable(tool)), str(CONFIG / 'paper_steady.yaml'),
                              *extra, '--scheduler', address], env=node_env('0'),
                             capture_output=True, text=True, timeout=120)
    finally:
        listener.close()
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr
    assert 'did not answer' in out.stderr or 'no answer' in out.stderr


def _humble_bag(bag):
    """Write an MCAP bag as Humble's rosbag2 would: its Range has no variance."""
    from mcap.writer import Writer
    from rosbags.typesys import get_typestore, Stores
    humble = get_typestore(Stores.ROS2_HUMBLE)
    name, types = 'sensor_msgs/msg/Range', humble.types
    text, _ = humble.generate_msgdef(name, ros_version=2)
    assert 'variance' not in text
    bag.mkdir()
    with open(bag / f'{bag.name}_0.mcap', 'wb') as f:
        writer = Writer(f)
        writer.start(profile='ros2', library='humble-like')
        schema = writer.register_schema(name=name, encoding='ros2msg', data=text.encode())
        channel = writer.register_channel(topic='/range', message_encoding='cdr',
                                          schema_id=schema, metadata={})
        for k in range(40):
            ns = 10 ** 9 + k * 50_000_000
            stamp = types['builtin_interfaces/msg/Time'](sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
            msg = types[name](header=types['std_msgs/msg/Header'](stamp=stamp, frame_id='uwb'),
                              radiation_type=1, field_of_view=6.28, min_range=0.05,
                              max_range=100.0, range=5.0 + 0.01 * k)
            writer.add_message(channel, log_time=ns, publish_time=ns,
                               data=bytes(humble.serialize_cdr(msg, name)))
        writer.finish()


def test_a_humble_bag_decodes_with_the_schema_it_carries(tmp_path):
    _humble_bag(tmp_path / 'humble')
    run = read_run(tmp_path / 'humble')
    assert np.allclose(run.range_t, 1.0 + 0.05 * np.arange(40))
    msg = storage.deserialize(next(read_bag(tmp_path / 'humble'))[3], 'sensor_msgs/msg/Range')
    assert msg.variance == 0.0 and msg.range == pytest.approx(5.0)     # 0: unknown


@pytest.mark.parametrize('at', range(1, 400, 10))
def test_a_writer_interrupted_inside_a_write_keeps_the_bag_as_of_its_last_flush(
        tmp_path, monkeypatch, at):
    real = storage._FileSink.write
    calls = []

    def interrupted(self, data):
        calls.append(1)
        if len(calls) == at:
            raise KeyboardInterrupt        # a signal inside the MCAP writer
        return real(self, data)
    bag = tmp_path / 'bag'
    writer = BagWriter(bag)
    writer.add_topic('/x', 'std_msgs/msg/String')
    from rangeguide_ros.bag.storage import TYPESTORE
    cdr = TYPESTORE.serialize_cdr(TYPESTORE.types['std_msgs/msg/String'](data='y' * 3000),
                                  'std_msgs/msg/String')
    monkeypatch.setattr(storage._FileSink, 'write', interrupted)
    written = 0
    with pytest.raises(KeyboardInterrupt):
        for k in range(20_000):
            writer.write('/x', k, cdr)
            written += 1
            if k % 100 == 99:
                writer.flush()
        raise KeyboardInterrupt            # never interrupted: end the same way
    writer.close()
    monkeypatch.undo()
    claimed = read_metadata(bag)['message_count']
    assert sum(1 for _ in read_bag(bag)) == claimed <= written


def test_regress_shows_a_difference_with_the_digits_it_takes():
    # "recorded (v 0.5, u 0.585), now (v 0.5, u 0.585)" said nothing (#43)
    from rangeguide_ros.evaluation.regression import Divergence
    d = Divergence(stamp=12.5, log_time=12.6, recorded=(0.5, 0.5850000000000001),
                   new=(0.5, 0.585), ranges_around=((12.5, 2.0),))
    text = d.describe()
    assert 'recorded (v 0.5, u 0.5850000000000001), now (v 0.5, u 0.585)' in text, text
