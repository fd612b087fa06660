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

"""Bad files and arguments: one clear line and exit code 2, never a traceback."""

import signal
import subprocess
import time

from conftest import executable, isolate_dds, node_env, read_until
import pytest

pytestmark = pytest.mark.slow  # runs the installed executables

DOMAIN = isolate_dds(4)


def _run(*args, timeout=60):
    return subprocess.run([str(executable(args[0])), *map(str, args[1:])],
                          env=node_env(DOMAIN),
                          capture_output=True, text=True, timeout=timeout)


BAD_YAML = {
    'empty': '',
    'malformed': 'pursuer: {ros__parameters: [1, 2\n',
    'wrong type': 'pursuer:\n  ros__parameters:\n    gamma: fast\n',
    'negative': 'pursuer:\n  ros__parameters:\n    speed: -0.5\n',
    'unknown key': 'plant:\n  ros__parameters:\n    sensor:\n      rat: 20.0\n',
    'not a mapping': '- 1\n- 2\n',
}


@pytest.mark.parametrize('tool', ['check', 'tune', 'simulate'])
@pytest.mark.parametrize('case', sorted(BAD_YAML))
def test_yaml_tools_refuse_bad_params_files(tmp_path, tool, case):
    path = tmp_path / 'p.yaml'
    path.write_text(BAD_YAML[case])
    out = _run(tool, path)
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr and out.stderr.count('\n') == 1, out.stderr


@pytest.mark.parametrize('tool', ['check', 'tune', 'simulate'])
def test_yaml_tools_refuse_a_missing_file(tmp_path, tool):
    out = _run(tool, tmp_path / 'none.yaml')
    assert out.returncode == 2 and out.stderr.count('\n') == 1


@pytest.mark.parametrize('exe,args', [
    ('plant', ['-p', 'sensor.rate:=-5.0']),
    ('plant', ['-p', 'faults.latency:=-1.0']),
    ('target_sim', ['-p', 'model:=teleport']),
    ('pursuer', ['-p', 'gamma:=-0.3']),
    ('pursuer', ['-p', 'estimator:=magic']),
    ('pursuer', ['-p', 'gamma:=.nan']),
])
def test_nodes_refuse_bad_start_up_parameters_in_one_line(exe, args):
    out = _run(exe, '--ros-args', *args, timeout=30)
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr and out.stderr.strip().count('\n') == 0, out.stderr


@pytest.mark.parametrize('args', [['-r', 'range:=cmd_vel'], ['-r', 'range:=/diagnostics'],
                                  ['-p', 'ego_motion:=odometry', '-r', 'odom:=guidance/command']])
def test_the_pursuer_refuses_an_input_remapped_onto_its_own_output(args):
    # it ended in an RCLError traceback (a Range subscription on the Twist topic it publishes)
    out = _run('pursuer', '--ros-args', *args, timeout=30)
    assert out.returncode == 2, out.stderr
    assert 'Traceback' not in out.stderr and out.stderr.strip().count('\n') == 0, out.stderr
    assert 'remap' in out.stderr and 'the topic the pursuer publishes' in out.stderr


# A params file with a typo and integers where floats are declared, for every node.
MISTAKES = """
/**/pursuer:
  ros__parameters:
    gama: 0.4
    d0: 3
/**/target_sim:
  ros__parameters:
    max_sped: 0.1
    initial_x: -12
/**/plant:
  ros__parameters:
    duraton: 10.0
    duration: 300
/**/recorder:
  ros__parameters:
    flush_perod: 1.0
    flush_period: 2
"""
TYPOS = {'pursuer': ('gama', 'gamma'), 'target_sim': ('max_sped', 'max_speed'),
         'plant': ('duraton', 'duration'), 'recorder': ('flush_perod', 'flush_period')}


def _start_and_stop(exe, args, marker):
    """
    Start ``exe``, wait for a stderr line with ``marker``, stop it with SIGINT.

    Waits for what it checks, not a fixed time (a loaded machine may take many seconds
    to import rclpy; a SIGINT before the node is up would test its start-up instead):
    until the line, the process's end or a generous deadline. Return (alive when the
    line came, its exit code, stderr).
    """
    proc = subprocess.Popen([str(executable(exe)), *args], env=node_env(DOMAIN),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        seen = read_until(proc, proc.stderr, marker)
        alive = proc.poll() is None
        proc.send_signal(signal.SIGINT)
        rest = proc.communicate(timeout=60)[1]
        return alive, proc.returncode, seen + rest
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize('exe', sorted(TYPOS))
def test_nodes_name_the_closest_parameter_and_take_integers_for_floats(tmp_path, exe):
    path = tmp_path / 'mistakes.yaml'
    path.write_text(MISTAKES)
    typo, known = TYPOS[exe]
    args = ['--ros-args', '--params-file', str(path)]
    if exe == 'recorder':
        args += ['-p', f'path:={tmp_path / "bag"}']
    alive, _, err = _start_and_stop(exe, args, typo)
    assert alive, err[-2000:]                     # the integers were taken as floats
    lines = [line for line in err.splitlines() if typo in line]
    assert len(lines) == 1 and f"did you mean '{known}'" in lines[0], err[-2000:]
    assert 'Traceback' not in err


def test_arguments_without_ros_args_are_reported():
    alive, _, err = _start_and_stop('pursuer', ['gama:=0.4'], 'ignoring argument')
    assert alive
    lines = [line for line in err.splitlines() if 'ignoring argument' in line]
    assert len(lines) == 1 and 'gama:=0.4' in lines[0] and '--ros-args' in lines[0]


@pytest.mark.parametrize('exe', ['pursuer', 'target_sim', 'plant', 'recorder', 'trio'])
@pytest.mark.parametrize('case', ['missing', 'malformed', 'alias bomb', '90000 names'])
def test_every_node_refuses_an_unusable_params_file_in_one_line(tmp_path, exe, case):
    path = tmp_path / 'p.yaml'
    if case == '90000 names':          # #43: rcl and PyYAML took 42 s before the first line
        path.write_text(f'/**/{exe}:\n  ros__parameters:\n    junk: {{'
                        + ', '.join(f'k{i:x}: 1' for i in range(90_000)) + '}\n')
    elif case == 'malformed':
        path.write_text('pursuer: {ros__parameters: [1, 2\n')
    elif case == 'alias bomb':
        lines = ['a0: &a0 [x, x, x, x, x, x, x, x, x, x]']
        lines += [f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 10) + ']' for i in range(1, 9)]
        path.write_text('\n'.join(lines) + '\n')
    started = time.monotonic()
    out = _run(exe, '--ros-args', '--params-file', path, timeout=30)
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().count('\n') == 0 and 'params file' in out.stderr, out.stderr
    assert len(out.stderr) < 300 and 'Traceback' not in out.stderr
    assert time.monotonic() - started < 20       # no hang (a loose bound: start-up included)


@pytest.mark.parametrize('exe', ['pursuer', 'trio'])
def test_an_unknown_executor_is_refused_in_one_line(exe):
    out = subprocess.run([str(executable(exe))], env=dict(node_env(DOMAIN),
                                                          RANGEGUIDE_EXECUTOR='multi'),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.count('\n') == 1, out.stderr[-2000:]
    assert "RANGEGUIDE_EXECUTOR='multi': choose one of events, single" in out.stderr


@pytest.mark.parametrize('tool', ['check', 'tune', 'simulate'])
def test_tools_refuse_an_unknown_section(tmp_path, tool):
    path = tmp_path / 'p.yaml'
    path.write_text('/**/pursuit:\n  ros__parameters:\n    d0: 3.0\n')
    out = _run(tool, path)
    assert out.returncode == 2 and "unknown section '/**/pursuit'" in out.stderr
    assert "did you mean 'pursuer'" in out.stderr and out.stderr.count('\n') == 1


def test_recorder_refuses_an_existing_bag_in_one_line(tmp_path):
    out = _run('recorder', '--ros-args', '-p', f'path:={tmp_path}', timeout=30)
    assert out.returncode == 2 and 'exists already' in out.stderr
    assert 'Traceback' not in out.stderr


def test_thousands_of_unknown_names_give_a_few_warnings_and_a_count(tmp_path):
    # 90 000 keys under one unknown name printed 9842 warnings in 60 s before the node started
    path = tmp_path / 'many.yaml'
    path.write_text('/**/pursuer:\n  ros__parameters:\n    gamma: 0.4\n    junk:\n'
                    + ''.join(f'      k{i}: {i}\n' for i in range(3000)))
    # reading 3000 keys is slow when busy: the helper waits up to 180 s for the count
    _, code, err = _start_and_stop('pursuer', ['--ros-args', '--params-file', str(path)],
                                   'names pursuer has no parameter for')
    assert code == 0 and 'Traceback' not in err, err[-2000:]
    named = [line for line in err.splitlines() if "has no parameter '" in line]
    assert len(named) == 10, err[-2000:]
    assert any('3000 names pursuer has no parameter for' in line for line in err.splitlines())
