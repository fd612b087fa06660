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

"""Every CLI given a missing, empty or corrupt input prints one line and exits 2."""

import os
import subprocess

from conftest import executable, isolate_dds, mcap_records, node_env, ROOT
import pytest

pytestmark = pytest.mark.slow  # runs the installed executables

DOMAIN = isolate_dds(36)


def _run(*args):
    return subprocess.run([str(executable(args[0])), *map(str, args[1:])],
                          env=node_env(DOMAIN),
                          capture_output=True, text=True, timeout=60)


def _bad_bags(tmp_path):
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'empty_0.mcap').write_bytes(b'')
    junk = tmp_path / 'junk'
    junk.mkdir()
    (junk / 'junk_0.mcap').write_bytes(os.urandom(4096))
    trunc = tmp_path / 'trunc'
    trunc.mkdir()
    src = next((ROOT / 'bags' / 'noisy_uwb').glob('*.mcap')).read_bytes()
    # a recorder killed while it wrote its last chunk: cut in the middle of that chunk
    # (a third of the file lay inside the first chunk once the bag was recorded faster)
    chunks = [(pos, length) for pos, opcode, length in mcap_records(src) if opcode == 0x06]
    assert len(chunks) >= 2, chunks
    start, length = chunks[-1]
    (trunc / 'trunc_0.mcap').write_bytes(src[:start + 9 + length // 2])
    # symbolic link loops: a RuntimeError traceback, and "no such bag" for the folder (#43)
    (tmp_path / 'loop.mcap').symlink_to(tmp_path / 'loop.mcap')
    (tmp_path / 'loopdir').symlink_to(tmp_path / 'loopdir')
    return [tmp_path / 'missing', empty, junk, trunc, tmp_path / 'loop.mcap',
            tmp_path / 'loopdir']


@pytest.mark.parametrize('tool', ['plot', 'metrics', 'replay', 'repair', 'regress'])
def test_bag_tools_refuse_bad_bags_in_one_line(tmp_path, tool):
    for bag in _bad_bags(tmp_path):
        if tool == 'repair' and bag.name == 'trunc':
            continue                          # a truncated bag is what repair is for
        out = (_run(tool, bag, '--out', tmp_path) if tool == 'plot'
               else _run(tool, bag, '--params', ROOT / 'config' / 'noisy_uwb.yaml')
               if tool == 'regress' else _run(tool, bag))
        assert out.returncode == 2, (tool, bag.name, out.stderr)
        assert 'Traceback' not in out.stderr and out.stderr.count('\n') == 1, out.stderr
        if bag.name.startswith('loop'):
            assert 'cannot be followed' in out.stderr, (tool, out.stderr)


@pytest.mark.parametrize('tool', ['plot', 'metrics', 'replay', 'repair', 'simulate', 'trio',
                                  'regress', 'check', 'tune', 'montecarlo', 'calibrate',
                                  'csv2bag'])
def test_unknown_option_is_one_line_exit_2(tool):
    out = _run(tool, '--no-such-option')
    assert out.returncode == 2 and 'Traceback' not in out.stderr
    assert out.stderr.strip().count('\n') == 0


def test_repair_mends_a_truncated_copy(tmp_path):
    trunc = _bad_bags(tmp_path)[3]
    out = _run('repair', trunc)
    assert out.returncode == 0, out.stderr
    assert 'kept' in out.stdout
    assert _run('metrics', trunc, '--band', '0.1').returncode == 0


def _executables():
    import ast
    tree = ast.parse((ROOT / 'setup.py').read_text())
    table = next(n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
                 and getattr(n.targets[0], 'id', '') == 'EXECUTABLES')
    return sorted(k.value for k in table.keys)


@pytest.mark.parametrize('exe', _executables())
def test_every_executable_prints_help_and_does_nothing_else(tmp_path, exe):
    # `recorder --help` recorded into ./bag/ and `pursuer --help` started the pursuer (#42)
    out = subprocess.run([str(executable(exe)), '--help'], env=node_env(DOMAIN), cwd=tmp_path,
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0 and out.stdout.startswith('usage: '), out.stdout + out.stderr
    assert exe in out.stdout.splitlines()[0] and 'Traceback' not in out.stderr
    assert list(tmp_path.iterdir()) == []           # no bag, no figure, nothing


@pytest.mark.parametrize('exe', ['plot', 'falsify', 'montecarlo', 'regress', 'simulate'])
def test_a_folder_flag_says_it_is_a_folder(tmp_path, exe):
    # the output flags were spelled six ways; falsify's --out "write the worst case here"
    # was a folder (#42): a folder is --out-dir, its old spelling still taken
    out = subprocess.run([str(executable(exe)), '--help'], env=node_env(DOMAIN),
                         capture_output=True, text=True, timeout=30)
    text = ' '.join(out.stdout.split())
    assert '--out-dir DIR' in text and 'folder to write' in text, out.stdout
    assert '--out ' not in text and '--figures' not in text
