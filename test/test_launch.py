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
The launch files, checked statically: launch and launch_ros are not on PyPI.

They parse; they are installed; every executable, params file, parameter name,
launch argument and remapped topic they name exists (in the install space, in
``param_spec``, in the node). On a native Jazzy install they run with ``ros2
launch``; that is not tested here.
"""

import ast

from conftest import package_prefix, ROOT
import pytest
from rangeguide_ros.params.params_file import is_ros_parameter
from rangeguide_ros.params.scenario import load_params_file, NODE_SPECS

LAUNCH = sorted((ROOT / 'launch').glob('*.launch.py'))
SHARE = package_prefix() / 'share' / 'rangeguide_ros'
LIB = package_prefix() / 'lib' / 'rangeguide_ros'
# the topics each node subscribes or publishes by a relative name (what a remap can rename)
TOPICS = {'pursuer': {'range', 'cmd_vel', 'odom', 'guidance/state', 'guidance/command',
                      'guidance/target_estimate'},
          'plant': {'range', 'cmd_vel', 'target/odom', 'lockstep/target_next', 'pursuer/odom',
                    'pursuer/wheel_odom', 'truth', 'markers'},
          'target_sim': {'pursuer/odom', 'target/odom', 'lockstep/target_next',
                         'target/wheel_odom'},
          'recorder': set()}


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, 'id', getattr(n.func, 'attr', None)) == name]


def _kw(call, name):
    return next((k.value for k in call.keywords if k.arg == name), None)


def test_both_launch_files_exist_and_are_installed():
    assert [p.name for p in LAUNCH] == ['follow.launch.py', 'sim.launch.py']
    for path in LAUNCH:
        assert (SHARE / 'launch' / path.name).read_text() == path.read_text()


@pytest.mark.parametrize('path', LAUNCH, ids=lambda p: p.name)
def test_everything_a_launch_file_names_exists(path):
    tree = ast.parse(path.read_text())
    assert any(isinstance(n, ast.FunctionDef) and n.name == 'generate_launch_description'
               for n in tree.body)
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'DeclareLaunchArgument')}
    used = {ast.literal_eval(c.args[0]) for c in _calls(tree, 'LaunchConfiguration')}
    assert used <= declared, f'undeclared launch arguments: {used - declared}'
    for join in _calls(tree, 'PathJoinSubstitution'):
        parts = [ast.literal_eval(e) for e in join.args[0].elts[1:]]
        installed = SHARE.joinpath(*parts)
        assert installed.exists(), installed
        load_params_file(installed)            # a params file the tools accept
    nodes = _calls(tree, 'Node')
    assert nodes
    for node in nodes:
        assert ast.literal_eval(_kw(node, 'package')) == 'rangeguide_ros'
        exe = ast.literal_eval(_kw(node, 'executable'))
        assert (LIB / exe).exists(), exe
        assert ast.literal_eval(_kw(node, 'name')) == exe
        known = {s.name for s in NODE_SPECS[exe]}
        for item in getattr(_kw(node, 'parameters'), 'elts', []):
            if isinstance(item, ast.Dict):
                for key in item.keys:
                    name = ast.literal_eval(key)
                    assert name in known or is_ros_parameter(name), (exe, name)
            elif isinstance(item, ast.Name):
                assert item.id in {'params', 'sim_time'}, item.id
        for pair in getattr(_kw(node, 'remappings'), 'elts', []):
            assert ast.literal_eval(pair.elts[0]) in TOPICS[exe], (exe, ast.dump(pair))


def test_the_sim_launch_file_names_every_node_of_the_trio():
    tree = ast.parse((ROOT / 'launch' / 'sim.launch.py').read_text())
    exes = {ast.literal_eval(_kw(n, 'executable')) for n in _calls(tree, 'Node')}
    assert exes == {'pursuer', 'target_sim', 'plant', 'recorder'}
