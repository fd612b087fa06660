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
Build core objects from node parameters, and a whole :class:`Scenario` from a params file.

The nodes call the same builders with their live parameter values, so an
offline run of a params file and a live run of it configure the law, the
estimator, the target and the sensor identically.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import math
from pathlib import Path
from typing import Any, Mapping

from .param_spec import PLANT_PARAMS, PURSUER_PARAMS, RECORDER_PARAMS, resolve, TARGET_SIM_PARAMS
from .params_file import (check_ros_parameter, closest, is_ros_parameter, ParamsFileError,
                          read_sections, section_node)
from .pursuer_config import PursuerConfig, PursuerSettings, step_rules_of
from ..core.analysis.theory import Bounds
from ..core.errors import ConfigError, UserError
from ..core.kinematics import UnicycleLimits, UnicycleState
from ..core.world.robot import ActuatorConfig, OdometryConfig
from ..core.world.sensor import FaultConfig, RangeSensorConfig, read_trace
from ..core.world.simulator import DEFAULT_DURATION, Scenario
from ..core.world.targets import make_target_model, read_script, TargetModel

__all__ = [
    'NODE_SPECS', 'PlantShell', 'bounds_from_params', 'ParamsFileError', 'actuator_from_params',
    'faults_from_params',
    'odometry_from_params', 'load_params_file',
    'pursuer_config_of', 'pursuer_settings_of', 'scenario_from_file', 'scenario_from_params',
    'settling_band', 'settling_band_of',
    'sensor_from_params',
    'target_limits_from_params', 'target_model_from_params', 'target_settings',
    'target_start_from_params',
]

# every node of the package that takes parameters (monitor and replay take none)
NODE_SPECS = {'pursuer': PURSUER_PARAMS, 'target_sim': TARGET_SIM_PARAMS, 'plant': PLANT_PARAMS,
              'recorder': RECORDER_PARAMS, 'monitor': (), 'replay': ()}


def _read_from(parameter: str) -> dict[str, str]:
    """Return a field's metadata: it is read from the dotted parameter ``parameter``."""
    return {'parameter': parameter}


@dataclass(frozen=True)
class PlantShell:
    """
    The plant node's own settings, typed: its topics, pace and markers.

    The simulated world itself (sensor, faults, actuator, odometry) is built by the
    ``*_from_params`` functions below; each field here is the plant parameter of the
    same name, or the dotted one it names.
    """

    initial_x: float                 # [m] pursuer start
    initial_y: float                 # [m]
    initial_theta: float             # [rad]
    max_speed: float                 # [m/s] commands saturated to it
    max_turn_rate: float             # [rad/s]
    seed: int                        # of the sensor model and the odometry errors
    duration: float                  # [s] simulated run length (0: until stopped)
    sensor_rate: float = field(metadata=_read_from('sensor.rate'))  # [Hz]
    field_of_view: float = field(metadata=_read_from('sensor.field_of_view'))  # [rad]
    range_qos: str                   # 'sensor_data' or 'reliable'
    cmd_vel_stamped: bool            # expect cmd_vel as TwistStamped
    lockstep: bool                   # with use_sim_time: clock master, lockstep
    min_range_subscribers: int       # lockstep starts once range has these
    min_odom_subscribers: int        # and pursuer/odom these
    wait_for_recorder: bool          # and the recorder is ready
    markers_d0: float = field(metadata=_read_from('markers.d0'))  # [m] 0: no circle
    markers_period: float = field(metadata=_read_from('markers.period'))  # [s]

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> PlantShell:
        """Return the shell settings of resolved plant parameter values."""
        return cls(**{f.name: p[f.metadata.get('parameter', f.name)] for f in fields(cls)})


def target_limits_from_params(p: Mapping[str, Any]) -> UnicycleLimits:
    """Return the target's bounds from target_sim parameters."""
    return UnicycleLimits(p['max_speed'], p['max_turn_rate'], p['max_accel'])


def target_start_from_params(p: Mapping[str, Any]) -> UnicycleState:
    """Return the target's initial state from target_sim parameters."""
    return UnicycleState(p['initial_x'], p['initial_y'], p['initial_theta'],
                         min(p['initial_speed'], p['max_speed']))


def target_settings(p: Mapping[str, Any]) -> dict[str, Any]:
    """
    Return the keyword settings of the chosen target model from target_sim parameters.

    ``scripted`` reads its command table from ``scripted.path`` here.

    :raises ConfigError: for a scripted model without a readable table.
    """
    prefix = p['model'] + '.'
    settings = {name[len(prefix):]: value for name, value in p.items()
                if name.startswith(prefix)}
    if p['model'] == 'scripted':
        path = settings.pop('path')
        if not path:
            raise ConfigError('target model scripted needs scripted.path (a command table '
                              'written by falsify)')
        settings.update(read_script(path))
    return settings


def target_model_from_params(p: Mapping[str, Any]) -> TargetModel:
    """Return a fresh target model configured by target_sim parameters."""
    return make_target_model(p['model'], target_limits_from_params(p), seed=p['seed'],
                             **target_settings(p))


def sensor_from_params(p: Mapping[str, Any]) -> RangeSensorConfig:
    """Return the range sensor settings from plant parameters."""
    return RangeSensorConfig(
        rate_hz=p['sensor.rate'], noise_std=p['sensor.noise_std'],
        dropout_probability=p['sensor.dropout_probability'],
        outlier_probability=p['sensor.outlier_probability'],
        outlier_size=p['sensor.outlier_size'],
        invalid_probability=p['sensor.invalid_probability'],
        min_range=p['sensor.min_range'], max_range=p['sensor.max_range'],
        noise_dof=p['sensor.noise_dof'] or math.inf, nlos_rate=p['sensor.nlos_rate'],
        nlos_bias=p['sensor.nlos_bias'], nlos_duration=p['sensor.nlos_duration'],
        bias=p['sensor.bias'], scale=p['sensor.scale'],
        correlated_std=p['sensor.correlated_std'],
        correlation_length=p['sensor.correlation_length'],
        spike_probability=p['sensor.spike_probability'], spike_max=p['sensor.spike_max'],
        trace=read_trace(p['sensor.trace'], p['sensor.trace_index']) if p['sensor.trace']
        else None, trace_index=p['sensor.trace_index'])


def actuator_from_params(p: Mapping[str, Any]) -> ActuatorConfig:
    """Return how the pursuer's drives follow commands, from plant parameters."""
    return ActuatorConfig(speed_lag=p['actuator.speed_lag'], turn_lag=p['actuator.turn_lag'],
                          max_accel=p['actuator.max_accel'] or math.inf,
                          max_turn_accel=p['actuator.max_turn_accel'] or math.inf)


def odometry_from_params(p: Mapping[str, Any], enabled: bool = True) -> OdometryConfig:
    """Return the pursuer's odometry model, from plant parameters."""
    return OdometryConfig(enabled=enabled, rate_hz=p['odometry.rate'],
                          scale_error=p['odometry.scale_error'],
                          gyro_bias=p['odometry.gyro_bias'],
                          speed_noise=p['odometry.speed_noise'],
                          turn_noise=p['odometry.turn_noise'])


def faults_from_params(p: Mapping[str, Any]) -> FaultConfig:
    """Return the transport faults from plant parameters."""
    return FaultConfig(latency=p['faults.latency'],
                       burst_probability=p['faults.burst_probability'],
                       burst_duration=p['faults.burst_duration'],
                       duplicate_probability=p['faults.duplicate_probability'],
                       reorder_probability=p['faults.reorder_probability'],
                       clock_jump_at=p['faults.clock_jump_at'],
                       clock_jump_by=p['faults.clock_jump_by'])


# parameters that name a file: a relative name is relative to the params file that gives it
PATH_PARAMETERS = ('scripted.path', 'sensor.trace')


def _resolve_paths(sections: dict[str, dict[str, Any]], base: Path) -> None:
    """Make the relative file names of ``PATH_PARAMETERS`` relative to ``base`` (in place)."""
    for params in sections.values():
        for name in PATH_PARAMETERS:
            value = params.get(name)
            if isinstance(value, str) and value and not Path(value).is_absolute():
                params[name] = str(base / value)


def load_params_file(path: str | Path, overrides: Mapping[str, Mapping[str, Any]] | None = None
                     ) -> dict[str, dict[str, Any]]:
    """
    Read a ROS 2 params file and return each node's resolved parameters.

    Sections are matched by node name (``pursuer``, ``/pursuer``, ``/**/pursuer``);
    a ``/**`` section applies to every node. Missing sections take the defaults.
    ``overrides`` (``{node: {name: value}}``) replace values of the file, as
    ``-p name:=value`` after ``--params-file`` would. A relative file name in a
    parameter that names a file (``scripted.path``) is relative to the params
    file's folder, wherever the tool runs. rclpy's own parameters
    (``use_sim_time``, ``qos_overrides.*``) are checked and left out.

    :raises ParamsFileError: one line naming the file and the problem: unreadable,
        malformed or hostile YAML, a section for a node this package does not
        have, an unknown parameter name or a value its table refuses.
    """
    path = Path(path)
    sections: dict[str, dict[str, Any]] = {}
    for key, params in read_sections(path).items():
        node = section_node(key)
        if node != '**' and node not in NODE_SPECS:
            raise ParamsFileError(f'{path}: unknown section {key!r}: the nodes of this package '
                                  f'are {", ".join(NODE_SPECS)}{closest(node, NODE_SPECS)}')
        for name, value in params.items():
            if is_ros_parameter(name):
                try:
                    check_ros_parameter(name, value)
                except ParamsFileError as err:
                    raise ParamsFileError(f'{path}: {key}: {err}') from None
        sections.setdefault(node, {}).update(
            {k: v for k, v in params.items() if not is_ros_parameter(k)})
    _resolve_paths(sections, path.parent)
    common = sections.pop('**', {})
    known = {spec.name for specs in NODE_SPECS.values() for spec in specs}
    stray = sorted(set(common) - known)
    if stray:
        raise ParamsFileError(f'{path}: /**: unknown parameter(s) {", ".join(stray)}'
                              f'{closest(stray[0], known)}')
    result: dict[str, dict[str, Any]] = {}
    for node, specs in NODE_SPECS.items():
        names = {spec.name for spec in specs}
        merged = {k: v for k, v in common.items() if k in names}
        merged.update(sections.get(node, {}))
        merged.update((overrides or {}).get(node, {}))
        unknown = sorted(set(merged) - names)
        if unknown:
            raise ParamsFileError(f'{path}: {node}: unknown parameter(s) {", ".join(unknown)}'
                                  f'{closest(unknown[0], names)}')
        try:
            result[node] = resolve(specs, merged)
        except UserError as err:
            raise ParamsFileError(f'{path}: {node}: {err}') from err
    return result


def pursuer_settings_of(params: Mapping[str, Mapping[str, Any]]) -> PursuerSettings:
    """
    Return the pursuer's settings tree as the live trio would build it.

    With ``range_noise_from_variance`` the pursuer takes the noise from the plant's
    ``Range.variance`` (sensor.noise_std squared) when it is > 0.
    """
    pursuer, plant = params['pursuer'], params.get('plant')
    noise = None
    if pursuer['range_noise_from_variance'] and plant is not None \
            and plant['sensor.noise_std'] > 0.0:
        noise = plant['sensor.noise_std']
    return PursuerSettings.from_params(pursuer, noise_std=noise)


def pursuer_config_of(params: Mapping[str, Mapping[str, Any]]) -> PursuerConfig:
    """Return the decisions of :func:`pursuer_settings_of` (law, estimator, gate, noise)."""
    return pursuer_settings_of(params).decisions


def scenario_from_params(params: Mapping[str, Mapping[str, Any]]) -> Scenario:
    """
    Return the offline :class:`Scenario` that the node trio runs for these parameters.

    :raises ConfigError: for settings the core refuses.
    """
    pursuer, target, plant = params['pursuer'], params['target_sim'], params['plant']
    config = pursuer_config_of(params)
    rate = pursuer['control_rate']
    duration = plant['duration'] if plant['duration'] > 0.0 else DEFAULT_DURATION
    return Scenario(
        law=config.law,
        pursuer_start=UnicycleState(plant['initial_x'], plant['initial_y'],
                                    plant['initial_theta']),
        target_start=target_start_from_params(target),
        target_limits=target_limits_from_params(target),
        target_model=target['model'],
        target_settings=target_settings(target),
        estimator=config.estimator,
        estimator_settings=config.estimator_settings,
        sensor=sensor_from_params(plant),
        control_rate_hz=rate if rate > 0.0 else None,
        duration=duration,
        sensor_seed=plant['seed'],
        target_seed=target['seed'],
        pursuer_bounds=UnicycleLimits(plant['max_speed'], plant['max_turn_rate']),
        faults=faults_from_params(plant),
        gate=config.gate,
        actuator=actuator_from_params(plant),
        odometry=odometry_from_params(plant, enabled=pursuer['ego_motion'] == 'odometry'),
        rules=step_rules_of(pursuer),
    )


def scenario_from_file(path: str | Path,
                       overrides: Mapping[str, Mapping[str, Any]] | None = None) -> Scenario:
    """
    Read a params file (with ``overrides``, see :func:`load_params_file`); return its scenario.

    :raises ParamsFileError: for an unusable file or settings the core refuses.
    """
    params = load_params_file(path, overrides)
    try:
        return scenario_from_params(params)
    except UserError as err:
        raise ParamsFileError(f'{path}: {err}') from err


def settling_band(noise_std: float) -> float:
    """Return a run's tolerance on |d - d0| [m]: 0.05 with an ideal sensor, 0.10 with noise."""
    return 0.05 if noise_std == 0.0 else 0.10


def settling_band_of(params: Mapping[str, Mapping[str, Any]]) -> float:
    """Return :func:`settling_band` of a params file's simulated sensor."""
    return settling_band(params.get('plant', {}).get('sensor.noise_std', 0.0))


def bounds_from_params(params: Mapping[str, Mapping[str, Any]],
                       d_init: float | None = None) -> Bounds:
    """Return the theory inputs of resolved node parameters (see :func:`load_params_file`)."""
    if d_init is None and 'plant' in params and 'target_sim' in params:
        pl, tg = params['plant'], params['target_sim']
        d_init = math.hypot(pl['initial_x'] - tg['initial_x'], pl['initial_y'] - tg['initial_y'])
    return pursuer_config_of(params).bounds(d_init)
