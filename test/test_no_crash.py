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


STOPS = [[signal.SIGINT], [signal.SIGTERM], [signal.SIGHUP], [signal.SIGQUIT],
         [signal.SIGINT, signal.SIGINT]]      # the last: Ctrl-C twice


@pytest.mark.parametrize('sigs', STOPS, ids=['+'.join(s.name for s in sigs) for sigs in STOPS])
def test_every_stop_signal_ends_the_pursuer_cleanly_with_a_stop(sigs):
    rig = PursuerRig(30 + STOPS.index(sigs))
    *first, sig = sigs
    try:
        wall = time.time()
        rig.stream(0.6, lambda k: wall + k * 0.05)
        deadline = time.monotonic() + 30
        while not any(c != STOP for _, c in rig.cmds) and time.monotonic() < deadline:
            rig.spin(0.05)
        assert any(c != STOP for _, c in rig.cmds)        # it was driving
        n = len(rig.cmds)
        for early in first:
            rig.proc.send_signal(early)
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


# (tool, its arguments before the output option, the option, what the option names)
OUTPUTS = [('falsify', ['PARAMS', '--population', '2', '--generations', '1'], '--out-dir',
            'dir'),
           ('montecarlo', ['PARAMS', '--runs', '1', '--falsify-runs', '0'], '--out-dir', 'dir'),
           ('simulate', ['PARAMS'], '--out-dir', 'dir'),
           ('regress', ['BAG', '--params', 'PARAMS'], '--junit', 'file'),
           ('tune', ['PARAMS', '--falsify-runs', '0'], '--write', 'file')]
# what cannot take the output: a folder option (made when missing) refuses a file or a path
# under one; a file option refuses a folder or a path in a missing folder
UNUSABLE = {'dir': ('a file', 'under a file'), 'file': ('a folder', 'in a missing folder')}
CASES = [(*o, where) for o in OUTPUTS for where in UNUSABLE[o[3]]]


@pytest.mark.parametrize('tool,before,option,kind,where', CASES,
                         ids=[f'{c[0]}-{c[4]}' for c in CASES])
def test_an_unusable_output_path_is_refused_before_the_work(tool, before, option, kind, where,
                                                            tmp_path, capsys):
    # a traceback came after the work was done (falsify's result lost)
    import importlib
    from conftest import CONFIG, ROOT
    (tmp_path / 'taken').write_text('x')
    (tmp_path / 'folder').mkdir()
    target = {'a file': tmp_path / 'taken', 'under a file': tmp_path / 'taken' / 'out',
              'a folder': tmp_path / 'folder',
              'in a missing folder': tmp_path / 'none' / 'out'}[where]
    names = {'PARAMS': str(CONFIG / 'paper_steady.yaml'),
             'BAG': str(ROOT / 'bags' / 'paper_steady')}
    argv = [names.get(a, a) for a in before] + [option, str(target)]
    main = importlib.import_module(f'rangeguide_ros.tools.{tool}').main
    try:
        code = main(argv)
    except SystemExit as done:
        code = done.code
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and option in err, err
    assert 'runs:' not in err and not (tmp_path / 'none').exists()
    assert (tmp_path / 'taken').read_text() == 'x'


def _signal_a_thread(pid: int, sig: int) -> None:
    """Send ``sig`` to one of the DDS threads of process ``pid`` (tgkill)."""
    import ctypes
    from pathlib import Path
    tid = next(int(task.name) for task in sorted(Path(f'/proc/{pid}/task').iterdir())
               if (task / 'comm').read_text().startswith('dds.'))
    libc = ctypes.CDLL(None, use_errno=True)
    assert libc.syscall(234, pid, tid, sig) == 0, ctypes.get_errno()   # x86-64 tgkill


@pytest.mark.parametrize('to', ['the process', 'a DDS thread'])
def test_replay_says_it_waits_through_a_huge_log_time_gap_and_stops_on_sigterm(to, tmp_path):
    # a bag with a 2e8 s gap between two log times: replay slept it silently, deaf to SIGTERM;
    # then it slept it in one call, deaf to a SIGTERM the kernel gave one of the DDS threads
    # (a busy machine's suite): Python's flag was set, the main thread never woke to see it
    import platform
    import subprocess
    if to == 'a DDS thread' and platform.machine() != 'x86_64':
        pytest.skip('tgkill is called by its x86-64 number')
    from conftest import executable, isolate_dds, node_env, read_until
    from rangeguide_ros.bag.storage import BagWriter
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Range
    bag = tmp_path / 'gap'
    writer = BagWriter(bag)
    writer.add_topic('/range', 'sensor_msgs/msg/Range')
    for t in (0, 200_000_000 * 10 ** 9):
        writer.write('/range', t, serialize_message(Range(range=1.0, max_range=10.0)))
    writer.close()
    proc = subprocess.Popen([str(executable('replay')), str(bag)], env=node_env(isolate_dds(7)),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        seen = read_until(proc, proc.stdout, 'until message 2', 60)   # generous: busy
        line = next((x for x in seen.splitlines() if 'until message 2' in x), '')
        assert 'waiting; Ctrl-C or SIGTERM stops' in line, seen
        if to == 'the process':
            proc.send_signal(signal.SIGTERM)
        else:
            _signal_a_thread(proc.pid, signal.SIGTERM)
        out = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and 'Traceback' not in out, out
    assert 'stopped by a signal' in out


@pytest.mark.parametrize('stop, status', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_second_ctrl_c_ends_a_tool_and_its_workers_at_once(stop, status):
    # a double Ctrl-C on falsify / montecarlo / tune hung while the pool waited for its runs;
    # SIGTERM is a stop as Ctrl-C is (run_cli), twice too
    import contextlib
    import subprocess
    import sys
    import psutil
    code = ('import time\n'
            'from rangeguide_ros.app.cli import run_cli\n'
            'from rangeguide_ros.app.parallel import Runner\n'
            'def body():\n'
            '    with Runner(2) as runner:\n'
            '        print("started", flush=True)\n'
            '        try:\n'
            '            runner.run(time.sleep, [1000.0, 1000.0])\n'
            '        except KeyboardInterrupt:\n'
            '            print("interrupted", flush=True)\n'
            '            raise\n'
            '    return 0\n'
            'raise SystemExit(run_cli("tool", body))\n')
    from conftest import read_until
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    workers = []
    try:
        assert 'started' in read_until(proc, proc.stdout, 'started')
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        while len(parent.children()) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)              # both workers sleeping in their run
        workers = parent.children()
        assert len(workers) == 2
        proc.send_signal(stop)            # the first: the pool waits for the running runs
        # (read_until: a tool killed outright leaves its workers holding the pipe)
        assert 'interrupted' in read_until(proc, proc.stdout, 'interrupted')
        assert proc.poll() is None        # still waiting: the runs take 1000 s
        proc.send_signal(stop)            # the second: now
        _, err = proc.communicate(timeout=60)
    except BaseException:
        for worker in workers:          # a failed stop leaves no 1000-s sleepers behind
            with contextlib.suppress(psutil.NoSuchProcess):
                worker.kill()
        raise
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err.decode()
    assert proc.returncode == status and 'Traceback' not in err, err
    gone, alive = psutil.wait_procs(workers, timeout=30)
    assert not alive


def _stop_state(status: str | None = None) -> dict[str, tuple[bool, bool]]:
    """Return {signal: (blocked, ignored)} for SIGINT, SIGTERM from a /proc status file."""
    import threading
    where = status or f'/proc/self/task/{threading.get_native_id()}/status'
    fields = dict(line.split(':', 1) for line in open(where).read().splitlines())
    return {sig.name: tuple(bool(int(fields[f], 16) & 1 << (sig - 1))
                            for f in ('SigBlk', 'SigIgn'))
            for sig in (signal.SIGINT, signal.SIGTERM)}


def _pool_thread_masks(_):
    """Return (worker's stop states, each parent thread's) from a worker."""
    import os
    parent = os.getppid()
    masks = {int(task): _stop_state(f'/proc/{parent}/task/{task}/status')
             for task in os.listdir(f'/proc/{parent}/task')}
    return _stop_state(), masks


def test_ctrl_c_can_only_land_on_the_main_thread_of_a_pool_user():
    # a Ctrl-C the kernel gave to a pool thread left the main thread asleep in shutdown's
    # join: the second Ctrl-C of a double Ctrl-C did nothing about 1 time in 8 under load
    import os
    from rangeguide_ros.app.parallel import Runner
    before = {int(task) for task in os.listdir('/proc/self/task')}
    with Runner(2) as runner:
        (worker, masks), _ = runner.run(_pool_thread_masks, [0, 1])
    # the workers: Ctrl-C ignored, SIGTERM at its default (the pool ends them with it)
    assert worker == {'SIGINT': (False, True), 'SIGTERM': (False, False)}
    # the main thread, after the runs (a worker's look at it can fall inside a submit)
    assert not any(blocked for blocked, _ in _stop_state().values()), _stop_state()
    pool = {task: state for task, state in masks.items() if task not in before}
    assert len(pool) >= 2, pool                 # manager and queue threads
    assert all(s[0] for state in pool.values() for s in state.values()), pool    # blocked


@pytest.mark.parametrize('signals', [1, 2])
def test_a_stop_while_the_params_files_are_read_starts_nothing(monkeypatch, signals):
    # Ctrl-C while a large params file was read (before the handler) printed a traceback
    import os
    from rangeguide_ros.nodes import runtime
    made = []

    def slow_preflight(argv, prog):
        for _ in range(signals):
            os.kill(os.getpid(), signal.SIGINT)    # the handler runs before the next line
        return []
    monkeypatch.setattr(runtime, 'preflight', slow_preflight)
    try:
        assert runtime.run_nodes([lambda: made.append(1)], ['pursuer']) == 0
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        for sig in runtime.STOP_SIGNALS[1:]:
            signal.signal(sig, signal.SIG_DFL)
    assert made == []


def _square_dying_once(marker, x):
    """Return x * x; the run of 3 kills its worker process the first time."""
    import os
    from pathlib import Path
    if x == 3 and not Path(marker).exists():
        Path(marker).write_text('died')
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.02)
    return x * x


def _square_dying_always(x):
    """Return x * x; the run of 3 kills its worker process every time."""
    import os
    if x == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.02)
    return x * x


def test_a_worker_killed_once_is_replaced_and_the_sweep_loses_nothing(tmp_path, capsys):
    # a worker process killed (the OOM killer, a kill) ended the tool with BrokenProcessPool
    from rangeguide_ros.app.parallel import Runner
    with Runner(2) as runner:
        out = runner.run(_square_dying_once, list(range(10)), str(tmp_path / 'marker'))
        again = runner.run(_square_dying_once, list(range(10)), str(tmp_path / 'marker'))
    assert out == again == [x * x for x in range(10)]
    err = capsys.readouterr().err
    assert err.count('a worker process died') == 1 and 'starting 2 again' in err


def test_a_stop_while_a_dead_pool_is_replaced_keeps_what_finished(tmp_path, monkeypatch):
    # a kill of the tool's process group (pkill -f, a terminal, systemd) ends the workers
    # and the tool at once: the broken pool was seen first and the stop, landing while
    # it was replaced, escaped as a bare KeyboardInterrupt: the finished runs were lost
    from rangeguide_ros.app import parallel
    real = parallel.ProcessPoolExecutor
    pools = []

    def pool(*args, **kwargs):
        pools.append(1)
        if len(pools) == 2:             # the replacement: the stop lands here
            raise KeyboardInterrupt
        return real(*args, **kwargs)
    monkeypatch.setattr(parallel, 'ProcessPoolExecutor', pool)
    with parallel.Runner(2) as runner:
        with pytest.raises(parallel.Interrupted) as stop:
            runner.run(_square_dying_once, list(range(10)), str(tmp_path / 'marker'))
    assert not isinstance(stop.value, parallel.WorkersLost) and len(pools) == 2
    results = stop.value.results
    assert len(results) == 10 and results[3] is None
    assert all(r is None or r == x * x for x, r in enumerate(results))


@pytest.mark.slow
def test_montecarlo_killed_with_its_workers_writes_the_runs_that_finished(tmp_path):
    # SIGTERM to the whole process group, as `pkill -f montecarlo` sends it: exit 143, one
    # line, and rates.json with the batches that finished (whichever the tool saw first)
    import json
    import os
    import subprocess
    from conftest import executable, read_until, shortened
    given = shortened('paper_steady.yaml', tmp_path / 'given', 15.0)
    proc = subprocess.Popen([str(executable('montecarlo')), str(given), '--runs', '20000',
                             '--falsify-runs', '0', '--workers', '2', '--out-dir',
                             str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        seen = read_until(proc, proc.stderr, 'runs: ')      # a batch finished
        assert 'runs: ' in seen, seen
        os.killpg(proc.pid, signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    err = err.decode()
    assert proc.returncode == 143 and 'Traceback' not in err, err[-2000:]
    row, = json.loads((tmp_path / 'rates.json').read_text())
    assert row['interrupted'] is True and 1 <= row['runs'] < 20000
    assert 'of 20000 runs of' in err


def test_workers_that_keep_dying_stop_the_sweep_in_one_line_keeping_what_finished(capsys):
    from rangeguide_ros.app.parallel import Runner, WorkersLost
    with Runner(2) as runner:
        with pytest.raises(WorkersLost) as lost:
            runner.run(_square_dying_always, list(range(10)))
    results = lost.value.results
    assert len(results) == 10 and results[3] is None
    assert all(r is None or r == x * x for x, r in enumerate(results))
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and 'died again' in err[1] and 'runs that finished' in err[1], err


def test_falsify_goes_on_when_one_of_its_workers_is_killed(tmp_path):
    import subprocess
    import psutil
    import yaml
    from conftest import CONFIG, executable
    tree = yaml.safe_load((CONFIG / 'paper_steady.yaml').read_text())
    tree['/**/plant']['ros__parameters']['duration'] = 40.0
    params = tmp_path / 'short.yaml'
    params.write_text(yaml.safe_dump(tree))
    proc = subprocess.Popen([str(executable('falsify')), str(params), '--population', '4',
                             '--generations', '3', '--workers', '2'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 120
        while len(parent.children()) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        parent.children()[0].kill()         # one worker, while the first runs go on
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 1) and 'Traceback' not in err, err[-2000:]
    assert 'a worker process died' in err and 'worst found after 12 runs' in out, out + err


@pytest.mark.parametrize('case', ['no workers', 'killed workers'])
def test_a_dask_cluster_that_loses_its_workers_stops_the_sweep_in_one_line(
        case, capsys, monkeypatch):
    # all workers gone: the runs waited for ever; a run killing its workers: a traceback
    import threading
    import dask
    from distributed import LocalCluster
    from rangeguide_ros.app import parallel
    if case == 'no workers':      # a killed worker's restart can outlast 2 s on a busy machine
        monkeypatch.setattr(parallel, 'WORKER_WAIT', 2.0)
    fn = time.sleep if case == 'no workers' else _square_dying_always
    items = [0.3] * 20 if case == 'no workers' else list(range(6))
    with dask.config.set({'distributed.scheduler.allowed-failures': 1}):
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            with parallel.Runner(scheduler=cluster.scheduler_address) as runner:
                if case == 'no workers':
                    threading.Timer(1.0, lambda: cluster.scale(0)).start()
                with pytest.raises(parallel.WorkersLost) as lost:
                    runner.run(fn, items)
    assert lost.value.results[3] is None
    ours = [line for line in capsys.readouterr().err.splitlines()
            if 'runs that finished' in line]
    # a run that kills its worker: 'kept killing' once the scheduler gives up on it; on a
    # loaded machine the killed worker's restart can fail or outlast the 60 s, and then the
    # no-workers rule ends the sweep first (seen once on a busy clean clone): the same
    # one-line stop, for the reason the cluster gave first
    want = (('no workers for 2 s',) if case == 'no workers'
            else ('kept killing the Dask workers', 'no workers for 60 s'))
    assert len(ours) == 1 and any(w in ours[0] for w in want), ours


EARLY = [[signal.SIGINT], [signal.SIGINT, signal.SIGINT], [signal.SIGTERM], [signal.SIGHUP],
         [signal.SIGQUIT]]


@pytest.mark.parametrize('sigs', EARLY, ids=['+'.join(s.name for s in sigs) for sigs in EARLY])
def test_a_trio_stopped_as_its_recording_starts_closes_its_bag(sigs, tmp_path):
    # #43: a stop before the first step crashed the exit report and left no metadata.yaml
    import subprocess
    from conftest import CONFIG, executable, isolate_dds, node_env, read_until
    from rangeguide_ros.bag.run import read_run
    bag = tmp_path / 'early'
    proc = subprocess.Popen([str(executable('trio')), '--record', str(bag), '--ros-args',
                             '--params-file', str(CONFIG / 'noisy_uwb.yaml'),
                             '-p', 'use_sim_time:=true'], env=node_env(isolate_dds(7)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        read_until(proc, proc.stderr, 'recording ')
        for sig in sigs:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    text = err.decode(errors='replace')
    assert proc.returncode == 0 and 'Traceback' not in text, text[-2000:]
    assert (bag / 'metadata.yaml').exists(), text[-2000:]
    read_run(bag)                       # a bag every tool reads, however short
