"""Bad files and arguments: one clear line and exit code 2, never a traceback; a fuzz loop."""

import random
import subprocess
import time

from conftest import executable, node_env, ROOT
import pytest
from rangeguide_ros.bag.repair import repair_bag
from rangeguide_ros.bag.series import load_run
from rangeguide_ros.bag.storage import BagError, deserialize, read_bag

pytestmark = pytest.mark.slow  # runs the installed executables

DOMAIN = '96'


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


def test_recorder_refuses_an_existing_bag_in_one_line(tmp_path):
    out = _run('recorder', '--ros-args', '-p', f'path:={tmp_path}', timeout=30)
    assert out.returncode == 2 and 'exists already' in out.stderr
    assert 'Traceback' not in out.stderr


def test_fuzz_truncated_and_byte_flipped_reference_bags(tmp_path):
    """Readers either read or raise BagError, nothing else, for damaged copies (20 s cap)."""
    rng = random.Random(1)
    sources = [next((ROOT / 'bags' / n).glob('*.mcap')).read_bytes()
               for n in ('noisy_uwb', 'paper_steady')]
    deadline = time.monotonic() + 20.0
    tried = 0
    while time.monotonic() < deadline and tried < 40:
        data = bytearray(rng.choice(sources))
        if tried % 2:
            data = data[:rng.randrange(len(data))]
        else:
            for _ in range(rng.randrange(1, 50)):
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        bag = tmp_path / f'fuzz{tried}'
        bag.mkdir()
        (bag / f'fuzz{tried}_0.mcap').write_bytes(bytes(data))
        for reader in (lambda b: [deserialize(d, t) for _, t, _, d in read_bag(b)],
                       load_run, repair_bag):
            try:
                reader(bag)
            except BagError:
                pass
        tried += 1
    assert tried >= 10
