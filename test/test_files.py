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
Hostile and careless files: repair never destroys data, YAML is parsed with limits.

Every bad file or path is one line and exit 2, and the recorder survives a full disk.
"""

import errno
import hashlib
import os
import random
import resource
import shutil
import signal
import subprocess
import time
import tracemalloc

from conftest import (CONFIG, DdsPeer, executable, isolate_dds, mcap_records, node_env,
                      read_until, ROOT)
from mcap.writer import Writer
import pytest
from rangeguide_ros.bag.repair import repair_bag
from rangeguide_ros.bag.run import read_run
from rangeguide_ros.bag.storage import (BagError, deserialize, read_bag, read_metadata, read_qos,
                                        read_topics)
from rangeguide_ros.params.params_file import ParamsFileError
from rangeguide_ros.params.safeyaml import load_yaml, YamlError
from rangeguide_ros.params.scenario import load_params_file
from sensor_msgs.msg import Range
import yaml

DOMAIN = isolate_dds(3)
CUT, CHUNK = 30, 3      # [s] of the reference bag the tests repair, and of each chunk


def _cut(source, bag, seconds, chunk):
    """Write the first ``seconds`` of bag ``source`` to ``bag``, a chunk every ``chunk`` s."""
    from rangeguide_ros.bag.storage import BagWriter
    qos, start, part = read_qos(source), None, 0
    with BagWriter(bag) as w:
        for topic, msgtype in read_topics(source).items():
            w.add_topic(topic, msgtype, qos.get(topic, ()))
        for topic, _, log_time, data in read_bag(source):
            start = log_time if start is None else start
            if (log_time - start) // (chunk * 10 ** 9) > part:
                part = (log_time - start) // (chunk * 10 ** 9)
                w.flush()
            if log_time - start >= seconds * 10 ** 9:
                break
            w.write(topic, log_time, data)
    return bag


@pytest.fixture(scope='module')
def cut_bags(tmp_path_factory):
    """
    Cut the reference bags short: every record kind of a recording in a few chunks.

    ``source_bag``: paper_steady's first 30 s in chunks of 3 s (the tests' bag to damage and
    repair, a fifth of the whole); ``10 s``: noisy_uwb's and paper_steady's first 10 s
    in chunks of 1 s (the fuzz test's sources).
    """
    root = tmp_path_factory.mktemp('cut')
    bags = ROOT / 'bags'
    return {'source_bag': _cut(bags / 'paper_steady', root / 'paper_steady', CUT, CHUNK),
            '10 s': [_cut(bags / n, root / f'{n}_10s', 10, 1)
                     for n in ('noisy_uwb', 'paper_steady')]}


@pytest.fixture
def source_bag(cut_bags):
    """Return the cut reference bag the tests copy, damage and repair (see ``cut_bags``)."""
    return cut_bags['source_bag']


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _tree(bag):
    return {p.name: _digest(p) for p in sorted(bag.iterdir()) if p.is_file()}


def _run(*args, timeout=60):
    return subprocess.run([str(executable(args[0])), *map(str, args[1:])], env=node_env(DOMAIN),
                          capture_output=True, text=True, timeout=timeout)


def _one_line(out, code=2):
    assert out.returncode == code, out.stderr[-2000:]
    assert 'Traceback' not in out.stderr and out.stderr.strip().count('\n') == 0, out.stderr
    assert len(out.stderr) < 400, out.stderr[:400]


def _alias_bomb():
    lines = ['a0: &a0 [x, x, x, x, x, x, x, x, x, x]']
    lines += [f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 10) + ']' for i in range(1, 9)]
    return '\n'.join(lines) + '\n'


def _damaged_copy(source_bag, tmp_path, name='bag', opcode=0x06, min_length=0):
    """
    Copy the bag; flip 300 bytes in the middle of the record (a chunk) nearest its middle.

    Only records of at least ``min_length`` bytes are taken (a message index of more
    than 300 bytes keeps its header: its entries are what is damaged).
    """
    bag = tmp_path / name
    shutil.copytree(source_bag, bag)
    mcap = next(bag.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    pos, _, length = min((r for r in mcap_records(data) if r[1] == opcode
                          and r[2] >= min_length),
                         key=lambda r: abs(r[0] - len(data) // 2))
    middle = pos + 9 + length // 2 - min(150, length // 2)
    span = min(300, length)
    data[middle:middle + span] = bytes(b ^ 0xFF for b in data[middle:middle + span])
    mcap.write_bytes(bytes(data))
    return bag, mcap


def test_a_corrupt_message_index_is_rebuilt_and_every_message_kept(tmp_path, source_bag):
    # the chunks are intact, so every message survives; an index reader would have read
    # garbage offsets, so the bag is not "intact" and the index is written anew
    bag, mcap = _damaged_copy(source_bag, tmp_path, opcode=0x07, min_length=400)
    before = sorted(read_bag(source_bag))
    report = repair_bag(bag)
    assert report.repaired and report.skipped == () and 'indexes rebuilt' in report.stopped_by
    assert sorted(read_bag(bag)) == before
    assert not repair_bag(bag).repaired


# -- repair -----------------------------------------------------------------------------
def test_repair_leaves_an_intact_bag_untouched(tmp_path, source_bag):
    bag = tmp_path / 'bag'
    shutil.copytree(source_bag, bag)
    before = _tree(bag)
    report = repair_bag(bag)
    assert not report.repaired and report.total == sum(1 for _ in read_bag(source_bag))
    assert _tree(bag) == before


def test_repair_twice_keeps_the_original_and_changes_nothing_the_second_time(tmp_path, source_bag):
    bag, mcap = _damaged_copy(source_bag, tmp_path)
    original = _digest(mcap)
    first = repair_bag(bag)
    assert first.repaired and first.damaged.name == mcap.name + '.damaged'
    assert _digest(first.damaged) == original            # the original, byte for byte
    after_first = _tree(bag)
    second = repair_bag(bag)
    assert not second.repaired and _tree(bag) == after_first
    assert sum(1 for _ in read_bag(bag)) == first.total


def test_repair_salvages_the_data_after_a_corrupt_chunk_in_the_middle(tmp_path, source_bag):
    bag, mcap = _damaged_copy(source_bag, tmp_path)
    report = repair_bag(bag)
    total = sum(1 for _ in read_bag(source_bag))
    # one chunk (3 s of every topic) alone is lost
    assert total - total * CHUNK // CUT * 1.2 <= report.total < total
    assert len(report.skipped) == 1
    assert 'salvaged' in report.stopped_by
    last = max(t for *_, t, _ in read_bag(bag))
    assert last > (CUT - 1) * 1e9        # the last second of the bag survived


def test_repair_never_follows_a_planted_symlink(tmp_path, source_bag):
    bag, mcap = _damaged_copy(source_bag, tmp_path)
    victim = tmp_path / 'victim'
    victim.mkdir()
    (victim / 'keep.txt').write_text('mine')
    (bag / '.repair').symlink_to(victim)
    report = repair_bag(mcap)                           # the .mcap path itself also works
    assert report.repaired and (victim / 'keep.txt').read_text() == 'mine'


def test_a_second_repair_after_new_damage_never_overwrites_the_first_original(
        tmp_path, source_bag):
    bag, mcap = _damaged_copy(source_bag, tmp_path)
    first_original = _digest(mcap)
    repair_bag(bag)
    data = bytearray(mcap.read_bytes())
    data[1000:1200] = bytes(200)
    mcap.write_bytes(bytes(data))
    second_original = _digest(mcap)
    repair_bag(bag)
    assert _digest(bag / (mcap.name + '.damaged')) == first_original
    assert _digest(bag / (mcap.name + '.damaged.1')) == second_original


# -- paths in a bag -----------------------------------------------------------------------
def test_a_symlinked_mcap_leading_outside_is_refused(tmp_path, source_bag):
    outside = tmp_path / 'elsewhere.mcap'
    shutil.copy(next(source_bag.glob('*.mcap')), outside)
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'bag_0.mcap').symlink_to(outside)
    with pytest.raises(BagError, match='outside the bag'):
        list(read_bag(bag))


@pytest.mark.parametrize('path', ['../x.mcap', '/etc/passwd', 'a/../../x.mcap'])
def test_metadata_paths_leading_outside_are_refused(tmp_path, path, source_bag):
    bag = tmp_path / 'bag'
    shutil.copytree(source_bag, bag)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['relative_file_paths'] = [path]
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    with pytest.raises(BagError, match='outside the bag'):
        read_topics(bag)


@pytest.mark.parametrize('text', [_alias_bomb(), '[' * 5000 + ']' * 5000, '- 1\n- 2\n',
                                  'rosbag2_bagfile_information: !!python/object:os.system x\n'])
def test_hostile_metadata_is_one_bag_error(tmp_path, text, source_bag):
    bag = tmp_path / 'bag'
    shutil.copytree(source_bag, bag)
    (bag / 'metadata.yaml').write_text(text)
    with pytest.raises(BagError) as info:
        read_metadata(bag)
    assert len(str(info.value)) < 300 and '\n' not in str(info.value)


# -- YAML limits ----------------------------------------------------------------------------
@pytest.mark.parametrize('text,match', [(_alias_bomb(), 'alias'),
                                        ('[' * 5000 + ']' * 5000, 'deeper'),
                                        ('- ' * 5000 + 'x', 'deeper'),
                                        ('x: ' + 'y' * 2_000_000, 'larger')])
def test_yaml_limits_hold_in_bounded_memory(text, match):
    tracemalloc.start()
    try:
        with pytest.raises(YamlError, match=match):
            load_yaml(text)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6        # the 617-byte bomb once took 376 MB


# -- hostile bags through the tools (one line, exit 2) -----------------------------------
def _write_bag(tmp_path, *, schema='sensor_msgs/msg/Range', qos='- reliability: reliable\n'):
    bag = tmp_path / 'hostile'
    bag.mkdir()
    with open(bag / 'hostile_0.mcap', 'wb') as f:
        w = Writer(f)
        w.start(profile='ros2', library='test')
        sid = w.register_schema(name=schema, encoding='ros2msg', data=b'float32 range')
        cid = w.register_channel(topic='/range', message_encoding='cdr', schema_id=sid,
                                 metadata={'offered_qos_profiles': qos})
        for k in range(5):
            w.add_message(channel_id=cid, log_time=k, publish_time=k, data=b'\x00' * 40)
        w.finish()
    return bag


HOSTILE = {
    'invalid QoS YAML': {'qos': 'reliability: [reliable\n'},
    'QoS a list of lists': {'qos': '- [1, 2]\n'},
    'QoS with a python tag': {'qos': '- !!python/object/apply:os.system [ls]\n'},
    'QoS policy of nonsense': {'qos': '- reliability: sometimes\n'},
    'unknown type name': {'schema': 'sensor_msgs/msg/Ranger'},
    'two-part type name': {'schema': 'sensor_msgs/Range'},
}


@pytest.mark.slow
@pytest.mark.parametrize('case', sorted(HOSTILE))
def test_replay_refuses_hostile_channel_metadata_in_one_line(tmp_path, case):
    bag = _write_bag(tmp_path, **HOSTILE[case])
    _one_line(_run('replay', bag, '--rate', '0'))


@pytest.mark.parametrize('case', sorted(HOSTILE))
def test_readers_and_repair_on_hostile_channel_metadata(tmp_path, case):
    bag = _write_bag(tmp_path, **HOSTILE[case])
    with pytest.raises(BagError):
        read_topics(bag) if 'type' in case else read_qos(bag)
    before = _tree(bag)
    try:
        repair_bag(bag)            # an intact file: nothing to repair, or one line
    except BagError:
        pass
    assert {k: v for k, v in _tree(bag).items() if k != 'metadata.yaml'} == before


@pytest.mark.slow
def test_plot_of_a_bag_with_odometry_but_no_commands(tmp_path, source_bag):
    # keep only the two odometry topics of a reference bag
    from rangeguide_ros.bag.storage import BagWriter
    bag = tmp_path / 'odom_only'
    topics = ['/pursuer/odom', '/target/odom']
    with BagWriter(bag) as w:
        for topic in topics:
            w.add_topic(topic, 'nav_msgs/msg/Odometry')
        for topic, _, log_time, data in read_bag(source_bag, topics):
            w.write(topic, log_time, data)
    out = _run('plot', bag, '--out', tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert (tmp_path / 'odom_only.png').exists()


# -- output paths ------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize('case', ['unwritable', 'under a regular file'])
def test_recorder_refuses_a_bad_output_path_before_it_subscribes(tmp_path, case):
    if case == 'unwritable':
        parent = tmp_path / 'ro'
        parent.mkdir()
        parent.chmod(0o500)
        path = parent / 'bag'
        if subprocess.run(['id', '-u'], capture_output=True, text=True).stdout.strip() == '0':
            path = '/proc/rangeguide_bag'     # root writes anywhere but here
    else:
        (tmp_path / 'file').write_text('x')
        path = tmp_path / 'file' / 'bag'
    _one_line(_run('recorder', '--ros-args', '-p', f'path:={path}', timeout=30))


@pytest.mark.slow
def test_trio_refuses_an_existing_record_path_before_starting(tmp_path):
    (tmp_path / 'run1').mkdir()
    out = _run('trio', '--record', tmp_path / 'run1', '--ros-args', '--params-file',
               CONFIG / 'paper_steady.yaml', '-p', 'use_sim_time:=true', timeout=30)
    _one_line(out)
    assert 'exists already' in out.stderr and '[plant]' not in out.stderr


# -- disk full -----------------------------------------------------------------------------
def _limit_file_size():
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)     # a failed write, not a killed process
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))


class _Device:
    """``os`` for the bag writer on a device of ``capacity`` bytes (short writes at its end)."""

    def __init__(self, capacity):
        self.capacity = capacity

    def __getattr__(self, name):
        return getattr(os, name)

    def write(self, fd, data):
        room = self.capacity - os.lseek(fd, 0, os.SEEK_CUR)
        if room <= 0:
            raise OSError(errno.EFBIG, 'File too large')
        return os.write(fd, bytes(data[:room]))

    def pwrite(self, fd, data, offset):
        room = self.capacity - offset
        if room <= 0:
            raise OSError(errno.EFBIG, 'File too large')
        return os.pwrite(fd, bytes(data[:room]), offset)


def test_a_flush_whose_end_marker_is_cut_short_fails_and_the_bag_stays_readable(
        tmp_path, monkeypatch):
    # the chunk of the second flush fits, its 50-byte end marker does not: pwrite writes
    # part of it and reports no error; the flush must fail and the bag end at the first
    from rangeguide_ros.bag import storage
    probe = tmp_path / 'probe'
    with storage.BagWriter(probe) as w:
        w.add_topic('/range', 'sensor_msgs/msg/Range')
        first = w._sink.offset
        for i in range(40):
            w.write('/range', i, _range_cdr(i))
        w.flush()
        second = w._sink.offset
    monkeypatch.setattr(storage, 'os', _Device(second + 20))
    bag = tmp_path / 'bag'
    w = storage.BagWriter(bag)
    w.add_topic('/range', 'sensor_msgs/msg/Range')
    assert w._sink.offset == first
    for i in range(40):
        w.write('/range', i, _range_cdr(i))
    with pytest.raises(storage.BagWriteError):
        w.flush()
    monkeypatch.undo()
    assert sum(1 for _ in read_bag(bag)) == 0 == read_metadata(bag)['message_count']


def _range_cdr(i):
    from rclpy.serialization import serialize_message
    return serialize_message(Range(range=float(i)))


@pytest.mark.slow
def test_recorder_on_a_full_disk_keeps_what_it_flushed_and_says_what_it_lost(tmp_path, capsys):
    bag = tmp_path / 'full'
    proc = subprocess.Popen([str(executable('recorder')), '--ros-args', '-p', f'path:={bag}',
                             '-p', 'topics:=[range]', '-p', 'flush_period:=0.2'],
                            env=node_env(DOMAIN), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_limit_file_size)
    peer = DdsPeer('filler', DOMAIN)
    node, ex = peer.node, peer.executor
    pub = node.create_publisher(Range, 'range', 100)
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1
        sent = 0
        while sent < 6000:             # ~ 300 kB of CDR: far beyond the 64 kB limit
            msg = Range(range=float(sent), min_range=0.0, max_range=1e6)
            msg.header.frame_id = f'frame_{sent:08d}'
            pub.publish(msg)
            sent += 1
            if sent % 50 == 0:
                ex.spin_once(timeout_sec=0.02)
        seen = read_until(proc, proc.stderr, 'write failed', 120)   # the failure, then stop
        proc.send_signal(signal.SIGINT)
        err = seen + proc.communicate(timeout=30)[1]
    finally:
        if proc.poll() is None:
            proc.kill()
        peer.close()
    assert proc.returncode == 1, err[-2000:]
    assert 'Traceback' not in err
    errors = [line for line in err.splitlines() if 'write failed' in line]
    assert len(errors) == 1 and 'lost' in errors[0], err[-2000:]
    readable = sum(1 for _ in read_bag(bag))           # without repair
    meta = read_metadata(bag)
    assert meta['message_count'] == readable > 0
    received = int(err.split('/range: received ')[1].split(',')[0])
    written = int(err.split('/range: received ')[1].split('written ')[1].split()[0])
    assert written == readable < received <= sent
    with capsys.disabled():
        print(f'\ndisk full (64 KB limit): sent {sent}, received {received}, written and '
              f'readable {readable}, lost {received - readable}')


# -- fuzz: a fixed number of mutated inputs per reader, from a fixed seed -------------------
def _mutate(rng, data):
    data = bytearray(data)
    if rng.random() < 0.3:
        return bytes(data[:rng.randrange(len(data))])
    for _ in range(rng.randrange(1, 40)):
        data[rng.randrange(len(data))] = rng.randrange(256)
    return bytes(data)


def test_fuzz_params_files(tmp_path):
    rng = random.Random(11)
    sources = [p.read_bytes() for p in sorted(CONFIG.glob('*.yaml'))]
    path = tmp_path / 'p.yaml'
    outcomes = {'read': 0, 'refused': 0}
    for _ in range(300):
        path.write_bytes(_mutate(rng, rng.choice(sources)))
        try:
            load_params_file(path)
            outcomes['read'] += 1
        except ParamsFileError as err:
            assert '\n' not in str(err) and len(str(err)) < 500
            outcomes['refused'] += 1
    assert outcomes['refused'] > 50 and sum(outcomes.values()) == 300


def test_fuzz_metadata(tmp_path, source_bag):
    rng = random.Random(12)
    source = (source_bag / 'metadata.yaml').read_bytes()
    bag = tmp_path / 'bag'
    shutil.copytree(source_bag, bag)
    mcap = _digest(next(bag.glob('*.mcap')))
    for _ in range(300):
        (bag / 'metadata.yaml').write_bytes(_mutate(rng, source))
        try:
            read_metadata(bag)
            read_topics(bag)
        except BagError as err:
            assert '\n' not in str(err)
    assert _digest(next(bag.glob('*.mcap'))) == mcap


def test_fuzz_mcap_records_read_and_repair(tmp_path, cut_bags):
    # 40 mutants of small bags (a few chunks each, every record kind of a recording):
    # each reader refuses in one line or reads, and repair never loses the original
    rng = random.Random(13)
    sources = [next(b.glob('*.mcap')).read_bytes() for b in cut_bags['10 s']]
    assert all(20_000 < len(s) < 200_000 for s in sources), [len(s) for s in sources]
    for k in range(40):
        data = _mutate(rng, rng.choice(sources))
        bag = tmp_path / f'f{k}'
        bag.mkdir()
        mcap = bag / f'f{k}_0.mcap'
        mcap.write_bytes(data)
        for reader in (lambda b: [deserialize(d, t) for _, t, _, d in read_bag(b)],
                       read_topics, read_qos, read_run):
            try:
                reader(bag)
            except BagError as err:
                assert '\n' not in str(err)
        try:
            report = repair_bag(bag)
        except BagError:
            assert mcap.read_bytes() == data          # refused: nothing touched
            continue
        kept = report.damaged if report.repaired else mcap
        assert kept.read_bytes() == data              # the original is never lost


def test_no_test_repaired_a_reference_bag_in_place():
    assert not list((ROOT / 'bags').glob('*/*.damaged*'))
