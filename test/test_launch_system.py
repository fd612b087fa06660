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
``sim.launch.py`` under the real Jazzy launch (#42): launches that end.

A missing ``params_file``, an existing or blank ``record`` folder are refused at once
in one line; ``record:=123`` is a folder name like any other; a node that dies ends
the launch with a non-zero code and one line naming it (before, the lockstep plant
waited for ever). Runs the launch a native install has, or the shared snapshot
(``../shared/vendor/ros2_launch``); skipped, saying why, where neither is.
"""

import re
import signal
import subprocess
import sys
import time

from conftest import CONFIG, isolate_dds, LAUNCH, node_env
import pytest
from rangeguide_ros.bag.run import read_run

pytestmark = pytest.mark.slow


def _short(tmp_path, duration):
    """Write paper_maneuver.yaml with the plant's duration cut to ``duration`` [s]."""
    text = (CONFIG / 'paper_maneuver.yaml').read_text()
    path = tmp_path / 'short.yaml'
    path.write_text(re.sub(r'(\n\s+duration:)\s*[0-9.]+', rf'\g<1> {duration}', text))
    return path


def _launch(tmp_path, launch_pythonpath, offset, *args):
    env = node_env(isolate_dds(offset))
    env['PYTHONPATH'] = ':'.join(p for p in (launch_pythonpath, env['PYTHONPATH']) if p)
    return subprocess.Popen([sys.executable, '-c', LAUNCH, *args], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _errors(text):
    return [line for line in text.splitlines() if '[ERROR] [launch]' in line]


@pytest.mark.parametrize('case', ['missing params_file', 'record exists', 'record blank'])
def test_an_unusable_argument_is_refused_at_once_in_one_line(tmp_path, launch_pythonpath, case):
    args = {'missing params_file': ['params_file:=/nonexistent.yaml'],
            'record exists': ['record:=run1'], 'record blank': ['record:= ']}[case]
    (tmp_path / 'run1').mkdir()          # a first run's bag: the second is refused
    (tmp_path / 'run1' / 'keep').write_text('the first run\n')
    proc = _launch(tmp_path, launch_pythonpath, 10, *args)
    out = proc.communicate(timeout=60)[0]
    errors = _errors(out)
    assert proc.returncode != 0 and len(errors) == 1, out[-3000:]
    assert {'missing params_file': 'no such file', 'record exists': 'exists already',
            'record blank': 'a blank name'}[case] in errors[0]
    assert 'process started' not in out                 # no node ran
    assert (tmp_path / 'run1' / 'keep').read_text() == 'the first run\n'


def test_record_takes_any_string_as_a_name(tmp_path, launch_pythonpath):
    # record:=123 was typed INTEGER by launch_ros: the recorder died, the launch hung
    proc = _launch(tmp_path, launch_pythonpath, 11,
                   f'params_file:={_short(tmp_path, 5.0)}', 'record:=123')
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 0 and not _errors(out), out[-3000:]
    assert len(read_run(tmp_path / '123').ranges) > 0


def test_a_node_that_dies_ends_the_launch_naming_it(tmp_path, launch_pythonpath):
    import psutil
    proc = _launch(tmp_path, launch_pythonpath, 12, f'params_file:={_short(tmp_path, 300.0)}')
    try:
        deadline = time.monotonic() + 60
        target = None
        while target is None and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            target = next((p for p in psutil.Process(proc.pid).children(recursive=True)
                           if any(a.endswith('/target_sim') for a in p.cmdline())), None)
        assert target is not None, 'target_sim never started'
        time.sleep(1.0)                   # the run is under way
        killed = time.monotonic()
        target.send_signal(signal.SIGKILL)
        out = proc.communicate(timeout=60)[0]
        assert time.monotonic() - killed < 60
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=30)
    errors = _errors(out)
    assert proc.returncode != 0 and len(errors) == 1, out[-3000:]
    assert 'target_sim exited with code -9' in errors[0]
