"""The core never imports rclpy: it imports and runs with rclpy made unimportable."""

import subprocess
import sys

from conftest import ROOT

SCRIPT = r"""
import importlib.abc, sys

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == 'rclpy' or name.startswith(('rclpy.', 'rcl_', 'rosidl')):
            raise ImportError('rclpy is blocked in this test')
        return None

sys.meta_path.insert(0, Block())
import rangeguide_ros.core.estimators, rangeguide_ros.core.kinematics, rangeguide_ros.core.law
import rangeguide_ros.core.metrics, rangeguide_ros.core.sensor, rangeguide_ros.core.simulator
import rangeguide_ros.core.targets, rangeguide_ros.param_spec, rangeguide_ros.scenario
from rangeguide_ros.scenario import scenario_from_file
from rangeguide_ros.core.simulator import simulate
import dataclasses
sc = dataclasses.replace(scenario_from_file(sys.argv[1]), duration=5.0)
r = simulate(sc)
assert r.t.size > 100
assert not any(m == 'rclpy' or m.startswith('rclpy.') for m in sys.modules)
print('pure-ok')
"""


def test_core_runs_without_rclpy():
    out = subprocess.run([sys.executable, '-c', SCRIPT, str(ROOT / 'config/paper_steady.yaml')],
                         cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env={'PYTHONPATH': str(ROOT), 'PATH': '/usr/bin:/bin'})
    assert out.returncode == 0, out.stderr
    assert 'pure-ok' in out.stdout


def test_blocker_really_blocks():
    out = subprocess.run([sys.executable, '-c', SCRIPT.split('import rangeguide_ros')[0]
                          + 'import rclpy'], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and 'blocked' in out.stderr
