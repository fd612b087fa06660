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

"""The package builds with colcon into the layout ``ros2 run`` uses, and declares its deps."""

import ast
import os
from pathlib import Path
import subprocess
import sys

from catkin_pkg.package import parse_package
from conftest import ROOT
import pytest

# Python top-level imports -> the rosdep key (checked against ros/rosdistro's
# rosdep/python.yaml and base.yaml) that provides them.
PROVIDERS = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip', 'mcap_ros2': 'mcap-ros2-support',
    'mcap': 'mcap-ros2-support',      # mcap-ros2-support requires mcap
    'catkin_pkg': 'python3-catkin-pkg-modules', 'pytest': 'python3-pytest',
    'psutil': 'python3-psutil',
    'ament_flake8': 'ament_flake8', 'ament_pep257': 'ament_pep257',
    'ament_copyright': 'ament_copyright',
    'launch': 'launch', 'launch_ros': 'launch_ros', 'mypy': 'python3-mypy',
}
# Imported, with no rosdep key in rosdistro: the README's native route pip-installs them
# (distributed only for --scheduler; it is imported only then).
UNKEYED = {'zstandard', 'distributed'}
# installed as a requirement of another package (dask of the unkeyed distributed)
WITH = {'dask': 'distributed', 'mcap': 'mcap-ros2-support'}


# runs colcon (one install space for the module, on one worker) and the installed executables
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group('package')]


def _third_party_imports(*dirs):
    names = set()
    for path in (p for d in dirs or ('rangeguide_ros',) for p in (ROOT / d).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != 'rangeguide_ros'}


def test_package_xml_declares_every_import():
    pkg = parse_package(str(ROOT / 'package.xml'))
    assert pkg.package_format == 3 and pkg.name == 'rangeguide_ros'
    assert any(e.tagname == 'build_type' and e.content == 'ament_python' for e in pkg.exports)
    declared = {d.name for d in pkg.exec_depends}
    imports = _third_party_imports('rangeguide_ros', 'launch')
    missing = {n for n in imports - UNKEYED if PROVIDERS.get(n, n) not in declared}
    assert not missing, f'imported but not in package.xml: {sorted(missing)}'
    tests = {d.name for d in pkg.test_depends} | declared
    from importlib.metadata import requires
    for name, parent in WITH.items():        # comes with its parent, as its requirement
        assert any(r.split('<')[0].split('>')[0].split('=')[0].strip() == name
                   for r in requires(parent)), (name, parent)
    local = {p.stem for p in (ROOT / 'test').rglob('*.py')}      # conftest, test data's
    test_imports = _third_party_imports('test') - local - UNKEYED - set(WITH)
    missing = {n for n in test_imports if PROVIDERS.get(n, n) not in tests}
    assert not missing, f'tests import, package.xml lacks: {sorted(missing)}'
    native = (ROOT / 'README.md').read_text().split('## Native route', 1)[1]
    assert all('pip install' in native and name in native for name in UNKEYED)


# rosdep keys that ros/rosdistro resolves to pip packages (rosdep/python.yaml), and those
# packages: on Ubuntu 24.04 (PEP 668) the native route installs them into its venv
PIP_KEYS = {'python3-rosbags-pip': 'rosbags', 'mcap-ros2-support': 'mcap-ros2-support'}


def _native_commands(text):
    block = text.split('## Native route', 1)[1].split('\n## ', 1)[0]
    return [line.strip() for line in block.splitlines() if line.startswith('    ')]


@pytest.mark.parametrize('page', ['README.md', 'docs/native.md'])
def test_the_native_route_commands_match_the_tree(page):
    text = (ROOT / page).read_text()
    lines = _native_commands(text if page == 'README.md' else '## Native route\n' + text)
    assert lines == _native_commands((ROOT / 'README.md').read_text())   # one route
    pkg = parse_package(str(ROOT / 'package.xml'))
    depends = {d.name for d in pkg.exec_depends + pkg.test_depends}
    joined = '\n'.join(lines)
    skipped = set(joined.split('--skip-keys "', 1)[1].split('"', 1)[0].split())
    assert skipped == {k for k in PIP_KEYS if k in depends} and skipped
    pins = dict(line.split('==') for line in (ROOT / 'requirements.txt').read_text().split()
                if '==' in line)
    installed = next(line for line in lines if line.startswith('pip install')).split()[2:]
    wanted = {PIP_KEYS[k] for k in skipped} | {'mcap', 'zstandard', 'distributed'}
    assert {p.split('==')[0] for p in installed} == wanted
    assert all(p.split('==')[1] == pins[p.split('==')[0]] for p in installed)
    assert f'git clone <this repository> {pkg.name}' in joined
    assert joined.count(f'--packages-select {pkg.name}') == 2
    assert 'venv --system-site-packages' in joined and 'COLCON_IGNORE' in joined
    assert 'python -m colcon build' in joined and 'python -m colcon test' in joined


@pytest.fixture(scope='session')
def install_space(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp('ws')
    colcon = Path(sys.executable).with_name('colcon')
    out = subprocess.run(
        [str(colcon), '--log-base', str(ws / 'log'), 'build', '--base-paths', str(ROOT),
         '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install')],
        cwd=ws, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return ws / 'install'


def test_colcon_install_layout(install_space):
    lib = install_space / 'rangeguide_ros' / 'lib' / 'rangeguide_ros'
    share = install_space / 'rangeguide_ros' / 'share' / 'rangeguide_ros'
    for exe in ('pursuer', 'target_sim', 'plant', 'trio', 'simulate'):
        assert os.access(lib / exe, os.X_OK), exe
    assert (share / 'package.xml').is_file()
    assert {p.name for p in (share / 'config').glob('*.yaml')} >= {
        'paper_steady.yaml', 'paper_maneuver.yaml', 'noisy_uwb.yaml'}
    marker = install_space / 'rangeguide_ros/share/ament_index/resource_index/packages'
    assert (marker / 'rangeguide_ros').is_file()


def test_installed_executable_runs(install_space):
    site = next((install_space / 'rangeguide_ros' / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site))
    share = install_space / 'rangeguide_ros' / 'share' / 'rangeguide_ros'
    exe = install_space / 'rangeguide_ros' / 'lib' / 'rangeguide_ros' / 'simulate'
    out = subprocess.run([str(exe), str(share / 'config' / 'paper_steady.yaml'), '--json'],
                         cwd=install_space, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert '"settle_time"' in out.stdout
    bad = subprocess.run([str(exe), str(share / 'nope.yaml')], env=env, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and 'Traceback' not in bad.stderr
    assert bad.stderr.count('\n') == 1
