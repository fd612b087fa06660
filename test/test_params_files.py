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

"""Params files: the shipped ones load; broken ones give a one-line reason."""

import pytest
from rangeguide_ros.core.errors import UserError
from rangeguide_ros.params.param_spec import flatten, PURSUER_PARAMS, resolve
from rangeguide_ros.params.scenario import load_params_file, ParamsFileError, scenario_from_file


@pytest.mark.parametrize('name', ['paper_steady', 'paper_steady_fast', 'paper_maneuver',
                                  'noisy_uwb'])
def test_shipped_files_load(config_dir, name):
    params = load_params_file(config_dir / f'{name}.yaml')
    assert set(params) == {'pursuer', 'target_sim', 'plant', 'recorder', 'monitor', 'replay'}
    sc = scenario_from_file(config_dir / f'{name}.yaml')
    assert sc.law.d0 == 2.0 and sc.law.speed == 0.5 and sc.law.max_turn_rate == 1.0
    assert sc.target_start.x == -12.0 and sc.pursuer_start.theta == 0.0


def test_noisy_uwb_is_what_it_says(config_dir):
    sc = scenario_from_file(config_dir / 'noisy_uwb.yaml')
    assert sc.sensor.noise_std == 0.05 and sc.sensor.rate_hz == 20.0
    assert sc.estimator_settings['measurement_std'] == 0.05


@pytest.mark.parametrize('text,match', [
    ('', 'expected a mapping'),
    ('pursuer: [1, 2', 'not valid YAML at line'),
    ('pursuer: {gamma: 1.0}', 'no ros__parameters'),
    ('pursuer: {ros__parameters: {gamma: -0.3}}', 'gamma must be >='),
    ('pursuer: {ros__parameters: {gamma: .nan}}', 'gamma must be finite'),
    ('pursuer: {ros__parameters: {gamma: fast}}', 'gamma must be float'),
    ('pursuer: {ros__parameters: {gama: 0.3}}', 'unknown parameter.*gama'),
    ('pursuer: {ros__parameters: {estimator: magic}}', 'estimator must be one of'),
    ('plant: {ros__parameters: {seed: 1.5}}', 'seed must be int'),
])
def test_bad_files_are_refused_with_reason(tmp_path, text, match):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ParamsFileError, match=match) as info:
        load_params_file(path)
    assert '\n' not in str(info.value) and str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ParamsFileError, match='cannot read'):
        load_params_file(tmp_path / 'nope.yaml')


def test_wildcard_section_and_namespaced_keys(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    seed: 4\n'
                    '/robot1/pursuer:\n  ros__parameters:\n    d0: 3.0\n    kalman:\n'
                    '      process_noise: 0.2\n')
    params = load_params_file(path)
    assert params['plant']['seed'] == 4 and params['target_sim']['seed'] == 4
    assert params['pursuer']['d0'] == 3.0 and params['pursuer']['kalman.process_noise'] == 0.2


def test_resolve_and_flatten():
    assert flatten({'a': {'b': 1, 'c': {'d': 2}}}) == {'a.b': 1, 'a.c.d': 2}
    values = resolve(PURSUER_PARAMS, {'gamma': 1})
    assert values['gamma'] == 1.0 and isinstance(values['gamma'], float)
    with pytest.raises(UserError, match='must be bool|must be float'):
        resolve(PURSUER_PARAMS, {'gamma': True})


def test_ros_parameters_in_a_params_file_are_checked_not_refused(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**/pursuer:\n  ros__parameters:\n    use_sim_time: true\n'
                    '    qos_overrides:\n      /range:\n        subscription:\n'
                    '          reliability: best_effort\n          depth: 20\n')
    assert load_params_file(path)['pursuer']['d0'] == 2.0
    path.write_text('/**/pursuer:\n  ros__parameters:\n    qos_overrides:\n      /range:\n'
                    '        subscription:\n          reliability: sometimes\n')
    with pytest.raises(ParamsFileError, match='reliability must be one of'):
        load_params_file(path)


@pytest.mark.parametrize('text,match', [
    ('/**/pursuit:\n  ros__parameters:\n    d0: 3.0\n', "unknown section.*did you mean 'pursuer'"),
    ('/**:\n  ros__parameters:\n    gama: 0.4\n', "unknown parameter.*did you mean 'gamma'"),
    ('pursuer:\n  ros__parameters:\n    gama: 0.4\n', "unknown parameter.*did you mean 'gamma'"),
    ('pursuer:\n  ros__parameters: {}\n  extra: 1\n', 'unexpected key'),
])
def test_params_file_mistakes_name_the_closest_name(tmp_path, text, match):
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    with pytest.raises(ParamsFileError, match=match):
        load_params_file(path)


def test_the_pursuer_nodes_settings_tree_has_one_home_per_parameter():
    # the node reads its I/O settings through PursuerIO's typed fields, the decisions
    # and rules through the tree's other branches: each parameter lands in one place
    import dataclasses
    import typing
    from rangeguide_ros.params.pursuer_config import PursuerIO, PursuerSettings
    specs = {spec.name: spec for spec in PURSUER_PARAMS}
    hints = typing.get_type_hints(PursuerIO)
    for f in dataclasses.fields(PursuerIO):
        assert f.name in specs, f.name
        assert hints[f.name] is type(specs[f.name].default), f.name
    values = resolve(PURSUER_PARAMS, {'ego_motion': 'odometry', 'range_timeout': 2.0,
                                      'control_rate': 20})
    tree = PursuerSettings.from_params(values)
    assert tree.io.uses_odometry and tree.rules.safety.timeout == 2.0
    assert tree.control_rate == 20.0 and isinstance(tree.control_rate, float)
    assert all(not hasattr(tree.io, name) for name in ('range_timeout', 'control_rate',
                                                       'timeout_action', 'estimator'))
    assert not PursuerSettings.from_params(resolve(PURSUER_PARAMS, {})).io.uses_odometry
    assert PursuerSettings.from_params(values) == tree       # equal values, equal trees


def test_the_plant_nodes_typed_settings_are_its_parameters():
    import dataclasses
    import typing
    from rangeguide_ros.params.param_spec import PLANT_PARAMS
    from rangeguide_ros.params.scenario import PlantShell
    specs = {spec.name: spec for spec in PLANT_PARAMS}
    hints = typing.get_type_hints(PlantShell)
    for f in dataclasses.fields(PlantShell):
        name = f.metadata.get('parameter', f.name)
        assert name in specs and hints[f.name] is type(specs[name].default), f.name
    shell = PlantShell.from_params(resolve(PLANT_PARAMS, {'sensor.rate': 20, 'markers.d0': 3.0}))
    assert shell.sensor_rate == 20.0 and shell.markers_d0 == 3.0 and shell.lockstep
