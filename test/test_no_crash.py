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
No signal or argument ends the pursuer or a tool badly (#29): process-level cases.

SIGHUP (a closed terminal or SSH session) and SIGQUIT used to kill the pursuer
without its zero command; every Ctrl-C printed a FATAL line and a traceback.
"""

import signal
import time

from conftest import PursuerRig
import pytest

pytestmark = pytest.mark.slow  # pursuer processes over DDS

STOP = (0.0, 0.0)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT])
def test_every_stop_signal_ends_the_pursuer_cleanly_with_a_stop(sig):
    rig = PursuerRig(30 + [signal.SIGINT, signal.SIGTERM, signal.SIGHUP,
                           signal.SIGQUIT].index(sig))
    try:
        wall = time.time()
        rig.stream(0.6, lambda k: wall + k * 0.05)
        deadline = time.monotonic() + 30
        while not any(c != STOP for _, c in rig.cmds) and time.monotonic() < deadline:
            rig.spin(0.05)
        assert any(c != STOP for _, c in rig.cmds)        # it was driving
        n = len(rig.cmds)
        err = rig.close(sig, keep=True)
        deadline = time.monotonic() + 30          # wait for the zero command it sent
        while (len(rig.cmds) == n or rig.cmds[-1][1] != STOP) and time.monotonic() < deadline:
            rig.spin(0.05)
        assert rig.proc.returncode == 0, err[-2000:]
        assert rig.cmds[-1][1] == STOP
        assert 'Traceback' not in err and 'FATAL' not in err, err[-2000:]
    finally:
        rig.shutdown()


def test_workers_are_capped_at_the_runs_with_a_note(capsys):
    from rangeguide_ros.app.parallel import Runner
    with Runner(200) as runner:
        assert runner.run(abs, [-1, -2, 3]) == [1, 2, 3]
        assert runner.workers == 3
    assert '--workers 200: 3 started' in capsys.readouterr().err


@pytest.mark.parametrize('args', [['--band', '0'], ['--band', 'nan'], ['--band', '-1'],
                                  ['--band', 'inf'], ['--d-init', '0'],
                                  ['--write', 'PARAMS'], ['--write', 'missing/out.yaml']])
def test_tune_refuses_arguments_without_meaning_in_one_line(args, tmp_path):
    import shutil
    import subprocess
    from conftest import CONFIG, executable
    params = tmp_path / 'p.yaml'
    shutil.copy(CONFIG / 'paper_steady.yaml', params)
    args = [str(params) if a == 'PARAMS' else str(tmp_path / a) if '/' in a else a
            for a in args]
    run = subprocess.run([str(executable('tune')), str(params), *args, '--falsify-runs', '0'],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stdout[-500:]
    assert len(run.stderr.strip().splitlines()) == 1 and 'Traceback' not in run.stderr
