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
The suite's plan holds: tests that share one run (``xdist_group``) run on one worker.

``make test`` runs ``-n 3 --dist loadgroup``; a shared session fixture is made once per
worker, so a group spread over workers makes its run once per worker (with pytest 9 and
pytest-xdist 3.8 it was: xdist renames ``item._nodeid``, which pytest 9 no longer reads,
and the manoeuvre runs of test_system.py were made three times).
"""

import os
import subprocess
import sys

import pytest

SHARED = """
import os
import pytest

G = pytest.mark.xdist_group('shared')


@pytest.fixture(scope='session')
def run(tmp_path_factory):
    return os.environ['PYTEST_XDIST_WORKER']


@G
@pytest.mark.parametrize('i', range(4))
def test_grouped(run, i):
    with open(os.environ['GROUP_LOG'], 'a') as log:
        log.write(run + '\\n')


@pytest.mark.parametrize('i', range(4))
def test_free(i):
    pass
"""


@pytest.mark.slow
def test_a_group_runs_on_one_worker(tmp_path):
    (tmp_path / 'test_shared.py').write_text(SHARED)
    (tmp_path / 'pytest.ini').write_text('[pytest]\n')      # not the package's settings
    log = tmp_path / 'group.log'
    out = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          '-n', '3', '--dist', 'loadgroup', 'test_shared.py'],
                         capture_output=True, text=True, timeout=300, cwd=tmp_path,
                         env={**os.environ, 'GROUP_LOG': str(log)})
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert '8 passed' in out.stdout
    workers = log.read_text().split()
    assert len(workers) == 4 and len(set(workers)) == 1, workers
