"""The package builds with colcon into the layout ``ros2 run`` uses, and declares its deps."""

import ast
import os
from pathlib import Path
import subprocess
import sys

from catkin_pkg.package import parse_package
from conftest import ROOT
import pytest

# Python top-level imports of the package -> the package.xml key that provides them.
PROVIDERS = {
    'rclpy': 'rclpy', 'builtin_interfaces': 'builtin_interfaces', 'std_msgs': 'std_msgs',
    'sensor_msgs': 'sensor_msgs', 'geometry_msgs': 'geometry_msgs', 'nav_msgs': 'nav_msgs',
    'diagnostic_msgs': 'diagnostic_msgs', 'rosgraph_msgs': 'rosgraph_msgs',
    'rcl_interfaces': 'rcl_interfaces', 'numpy': 'python3-numpy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'mcap': 'python3-mcap', 'rosbags': 'python3-rosbags',
    'mcap_ros2': 'python3-mcap', 'zstandard': 'python3-zstandard',
}


pytestmark = pytest.mark.slow  # runs colcon and the installed executables


def _third_party_imports():
    names = set()
    for path in (ROOT / 'rangeguide_ros').rglob('*.py'):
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
    missing = {n for n in _third_party_imports() if PROVIDERS.get(n, n) not in declared}
    assert not missing, f'imported but not in package.xml: {sorted(missing)}'
    assert {'ament_flake8', 'ament_pep257', 'python3-pytest'} <= {d.name
                                                                  for d in pkg.test_depends}


@pytest.fixture(scope='module')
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
