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
                      'guidance/events',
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


def _module_value(tree, name):
    """Return the literal a module-level ``name = ...`` assigns."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', None) == name
                                                for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f'{name} is not assigned at module level')


@pytest.mark.parametrize('path', LAUNCH, ids=lambda p: p.name)
def test_no_launch_argument_is_evaluated_as_code(path):
    tree = ast.parse(path.read_text())
    names = {getattr(n, 'id', getattr(n, 'attr', None)) for n in ast.walk(tree)
             if isinstance(n, (ast.Name, ast.Attribute))}
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                for a in n.names}
    assert not (names | imported) & {'PythonExpression', 'eval', 'exec', 'compile'}


@pytest.mark.parametrize('path', LAUNCH, ids=lambda p: p.name)
def test_every_argument_has_a_description_and_bool_ones_their_choices(path):
    tree = ast.parse(path.read_text())
    for call in _calls(tree, 'DeclareLaunchArgument'):
        name = ast.literal_eval(call.args[0])
        assert _kw(call, 'description') is not None, name
        default = _kw(call, 'default_value')
        if isinstance(default, ast.Constant) and default.value in ('true', 'false'):
            choices = _kw(call, 'choices')
            assert choices is not None, f'{name}: a bool argument without choices'
            value = (_module_value(tree, choices.id) if isinstance(choices, ast.Name)
                     else ast.literal_eval(choices))
            assert sorted(value) == ['false', 'true'], name
        assert f'``{name}``' in ast.get_docstring(tree), f'{name} not in the docstring'


def test_the_simulation_launch_records_like_make_bags_and_ends_with_the_plant():
    tree = ast.parse((ROOT / 'launch' / 'sim.launch.py').read_text())
    nodes = {ast.literal_eval(_kw(n, 'executable')): n for n in _calls(tree, 'Node')}
    recorder, plant = nodes['recorder'], nodes['plant']
    # the recorder reads the params file (its recorder section: topics, flush period)
    assert 'params' in {getattr(e, 'id', None) for e in _kw(recorder, 'parameters').elts}
    assert ast.unparse(_kw(recorder, 'condition')) == 'IfCondition(recording)'
    # the plant waits for it exactly when there is one
    waits = [d for d in _kw(plant, 'parameters').elts if isinstance(d, ast.Dict)]
    assert [ast.unparse(v) for d in waits for k, v in zip(d.keys, d.values)
            if ast.literal_eval(k) == 'wait_for_recorder'] == \
        ['ParameterValue(recording, value_type=bool)']
    assert ast.unparse(next(a.value for a in ast.walk(tree) if isinstance(a, ast.Assign)
                            and getattr(a.targets[0], 'id', None) == 'recording')) \
        == "NotEqualsSubstitution(record, '')"
    # the launch ends when any node's process exits: the plant's 0 ends the run, any other
    # exit fails it (test_launch_system.py runs both under the real launch)
    handler, = _calls(tree, 'OnProcessExit')
    assert ast.unparse(_kw(handler, 'target_action')) == 'node'
    assert ast.unparse(_kw(handler, 'on_exit')) == '_ended(name)'
    ended = next(f for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)
                 and f.name == '_ended')
    assert "if name == 'plant' and event.returncode == 0" in ast.unparse(ended)
    assert 'EmitEvent(event=Shutdown(' in ast.unparse(ended)
    # make bags records what the launch records: each reference params file's section
    makefile = (ROOT / 'Makefile').read_text()
    bags = makefile.split('\nbags:', 1)[1].split('\n\n', 1)[0]
    assert '--topics' not in bags and '--params-file config/$$n.yaml' in bags
    for name in makefile.split('REF_BAGS := ', 1)[1].split('\n', 1)[0].split():
        section = load_params_file(ROOT / 'config' / f'{name}.yaml').get('recorder', {})
        assert {'range', 'truth', 'markers', 'guidance/command'} <= set(section['topics'])
