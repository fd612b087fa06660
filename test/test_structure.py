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
The package's structure: no tool imports another tool, no node holds a decision rule.

The pursuer's decisions (stamps, gate, estimator, law, safety rules, watchdog) live
in core/guidance/step.py, which the node, the simulator and regress share; a node
only turns messages and parameters into calls of it.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'rangeguide_ros'


def _imports(path):
    tree = ast.parse(path.read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield node.level, node.module or '', [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield 0, a.name, []


def _calls(path):
    tree = ast.parse(path.read_text(encoding='utf-8'))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            yield f.attr if isinstance(f, ast.Attribute) else getattr(f, 'id', '')


@pytest.mark.parametrize('path', sorted((PACKAGE / 'tools').glob('*.py')), ids=lambda p: p.name)
def test_no_tool_imports_another_tool(path):
    for level, module, _ in _imports(path):
        assert not (level == 1 and module), f'{path.name} imports the tool .{module}'
        assert not module.startswith('rangeguide_ros.tools'), f'{path.name} imports {module}'


def test_the_root_holds_only_the_wings_and_the_user_helper():
    loose = sorted(p.name for p in PACKAGE.glob('*.py') if p.name != '__init__.py')
    assert loose == ['testing.py']


def _attributes(path):
    tree = ast.parse(path.read_text(encoding='utf-8'))
    return {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)}


def test_the_pursuer_node_holds_no_decision_rule():
    # every decision is the machine's: the node turns messages into its events and its
    # actions into messages; it never drives the step, the controller or the safety rules
    path = PACKAGE / 'nodes' / 'pursuer.py'
    assert len(path.read_text(encoding='utf-8').splitlines()) <= 300
    calls = set(_calls(path))
    for rule in ('GuidanceController', 'SafetyMonitor', 'PursuerStep', 'make_estimator',
                 'on_range', 'on_tick', 'verdict', 'restart', 'set_estimator', 'set_noise_std',
                 'reading', 'watchdog', 'control_tick', 'odometry', 'clock_jump', 'configure',
                 'fault', 'check', 'safe_output', 'take_events'):
        assert rule not in calls, f'nodes/pursuer.py calls {rule}: a rule outside the machine'
    for state in ('step', 'safety', 'timed_out', 'rules', 'first_range', 'accepted'):
        assert state not in _attributes(path), f'nodes/pursuer.py reads the machine state {state}'
    core = {module.split('core.', 1)[1] for level, module, _ in _imports(path)
            if 'core.' in module}
    assert core <= {'errors', 'guidance.events', 'guidance.machine', 'guidance.step'}, core
    assert 'handle' in calls and 'PursuerMachine' in calls


def test_recorded_runs_are_read_in_one_place():
    # one reader of recorded runs (bag/run.py) on one storage layer (bag/storage.py):
    # nothing else opens bags with the mcap or rosbags readers
    readers = ('mcap.reader', 'mcap.stream_reader', 'rosbags.highlevel', 'rosbags.rosbag2')
    for path in sorted(PACKAGE.rglob('*.py')):
        if path.parent.name == 'bag':
            continue
        for _, module, _ in _imports(path):
            assert not module.startswith(readers), f'{path.relative_to(PACKAGE)} imports {module}'
    users = [p.relative_to(PACKAGE).as_posix() for p in sorted(PACKAGE.rglob('*.py'))
             if any(m.endswith('bag.run') or (m == 'run' and level == 1 and p.parent.name == 'bag')
                    for level, m, _ in _imports(p))]
    for tool in ('tools/bagtools.py', 'tools/regress.py', 'tools/refbags.py', 'testing.py'):
        assert tool in users, f'{tool} does not read runs through bag/run.py'


LAYERS = ('foundation', 'estimation', 'guidance', 'world', 'analysis')   # core, by concern


def _layer(path):
    rel = path.relative_to(PACKAGE / 'core')
    return LAYERS.index(rel.parts[0]) if len(rel.parts) > 1 else 0


def _core_target(path, level, module):
    """Return the core module file an import of ``path`` names (None outside core)."""
    base = path.parent
    for _ in range(level - 1):
        base = base.parent
    target = base.joinpath(*module.split('.')) if module else base
    if not target.resolve().is_relative_to((PACKAGE / 'core').resolve()):
        return None
    module_file = target.with_suffix('.py')
    return module_file if module_file.exists() else target / '__init__.py'


CORE = sorted((PACKAGE / 'core').rglob('*.py'))


@pytest.mark.parametrize('path', CORE, ids=lambda p: p.relative_to(PACKAGE).as_posix())
def test_core_imports_never_run_up_its_layers(path):
    mine = _layer(path)
    for level, module, _ in _imports(path):
        assert level or not module.startswith('rangeguide_ros'), \
            f'{path.name}: core modules import each other relatively ({module})'
        target = _core_target(path, level, module) if level else None
        if target is not None and target != PACKAGE / 'core' / '__init__.py':
            theirs = _layer(target)
            assert theirs <= mine, (f'{path.relative_to(PACKAGE)} ({LAYERS[mine]}) imports '
                                    f'{target.relative_to(PACKAGE)} ({LAYERS[theirs]})')


def test_core_has_no_import_circle():
    graph = {}
    for path in CORE:
        graph[path] = {t for level, module, _ in _imports(path) if level
                       for t in [_core_target(path, level, module)] if t is not None and t != path}
    state = {}

    def visit(node, trail):
        state[node] = 1
        for nxt in graph.get(node, ()):
            assert state.get(nxt) != 1, 'import circle: ' + ' -> '.join(
                p.relative_to(PACKAGE).as_posix() for p in trail + [nxt])
            if nxt not in state:
                visit(nxt, trail + [nxt])
        state[node] = 2
    for node in graph:
        if node not in state:
            visit(node, [node])


def test_one_module_name_means_one_thing():
    # a tool's module is named after its executable (tools/falsify.py runs core's falsify)
    names = [p.stem for p in PACKAGE.rglob('*.py')
             if p.stem != '__init__' and p.parent.name != 'tools']
    doubled = sorted({n for n in names if names.count(n) > 1})
    assert doubled == [], f'module names used twice: {doubled}'
