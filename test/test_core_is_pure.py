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

"""The core (everything outside nodes/) never imports rclpy: it runs with rclpy unimportable."""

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
import importlib, pkgutil
import rangeguide_ros
# every module but the ROS shell (nodes/): core, estimation, bag, tools, configuration
names = [m.name for m in pkgutil.walk_packages(rangeguide_ros.__path__, 'rangeguide_ros.')
         if not m.name.startswith('rangeguide_ros.nodes')]
for name in names:
    importlib.import_module(name)
assert {'rangeguide_ros.core.estimation.turning', 'rangeguide_ros.core.world.robot',
        'rangeguide_ros.evaluation.matrix', 'rangeguide_ros.core.analysis.theory',
        'rangeguide_ros.tools.montecarlo', 'rangeguide_ros.bag.storage'} <= set(names), names
print(len(names), 'modules')
from rangeguide_ros.core.world.simulator import simulate
from rangeguide_ros.params.scenario import scenario_from_file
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
