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
The parameters of every node, declared once: name, default, unit, range, meaning.

The nodes declare their ROS parameters from these tables (with descriptors and
ranges), and the offline tools read the same params YAML files through
:func:`resolve`, so a setting means the same thing live and offline.
Dotted names are nested keys in YAML (``kalman.process_noise``). Frame ids
follow REP 105 and are namespace-aware: a relative name (``pursuer/base_link``)
gets the node's namespace as prefix (``robot1/pursuer/base_link``), a name
with a leading slash (``/world``) is taken as is.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Iterable, Mapping

from ..core.errors import ConfigError
from ..core.estimation import ESTIMATORS
from ..core.guidance.safety import SafetyConfig
from ..core.validate import POSITIVE
from ..core.world.simulator import DEFAULT_DURATION
from ..core.world.targets import TARGET_MODELS

__all__ = ['ESTIMATOR_PARAMS', 'NODE_PARAMS', 'PLANT_PARAMS', 'PURSUER_PARAMS', 'ParamSpec',
           'RECORDER_PARAMS', 'TARGET_SIM_PARAMS', 'flatten', 'help_text', 'resolve']

Value = bool | int | float | str | list


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its default fixes its type; numbers may carry a closed range."""

    name: str
    default: Value
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()

    def check(self, value: Any) -> Value:
        """
        Return ``value`` converted to this parameter's type.

        :raises ConfigError: with a one-line reason if it is of the wrong type,
            not finite, out of range or not one of the choices.
        """
        kind = type(self.default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if type(value) is not kind:
            raise ConfigError(f'{self.name} must be {kind.__name__}, got {value!r}')
        if isinstance(value, list) and not all(isinstance(v, str) and v for v in value):
            raise ConfigError(f'{self.name} must be a list of non-empty strings, got {value!r}')
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f'{self.name} must be finite, got {value!r}')
        if not isinstance(value, (int, float)):     # str, list: no bounds
            pass
        elif self.low is not None and value < self.low:
            raise ConfigError(f'{self.name} must be >= {self.low} {self.unit}, got {value!r}')
        elif self.high is not None and value > self.high:
            raise ConfigError(f'{self.name} must be <= {self.high} {self.unit}, got {value!r}')
        if self.choices and value not in self.choices:
            raise ConfigError(
                f'{self.name} must be one of {", ".join(self.choices)}, got {value!r}')
        return value


_P = ParamSpec
_POS = POSITIVE   # smallest accepted value of quantities that must be > 0

# every estimator's own settings, as it declares them (core.estimation): a new
# estimator's parameters appear here, in the nodes, the tools and the docs by themselves
ESTIMATOR_PARAMS: tuple[ParamSpec, ...] = tuple(
    _P(s.parameter, s.default, f'{name}: {s.description}', s.unit, s.low, s.high)
    for name, cls in ESTIMATORS.items() for s in cls.settings)

PURSUER_PARAMS: tuple[ParamSpec, ...] = (
    _P('d0', 2.0, 'desired range to the target', 'm', _POS, 1e4),
    _P('min_separation', 0.0, 'a valid reading below this is always believed and acted on, '
       'whatever the gate or a burst detector says, and reported (0: automatic, d0/4 or the '
       'turn radius speed/max_turn_rate when larger, at most d0/2); must be below d0', 'm',
       0.0, 1e4),
    _P('speed', 0.5, 'constant forward speed vmax_2', 'm/s', _POS, 100.0),
    _P('max_turn_rate', 1.0, 'turn-rate magnitude umax_2 of the sign law', 'rad/s', _POS, 100.0),
    _P('gamma', 0.3, 'slope of chi inside the band', '1/s', _POS, 100.0),
    _P('delta', 0.83, 'half-width of the linear band of chi', 'm', _POS, 1e4),
    _P('layer_integral', 0.0, 'k_i of the conditional integrator inside the boundary layer '
       '(removes its steady offset); 0: none', '1/s', 0.0, 100.0),
    _P('boundary_layer', 0.0, 'phi of sat(sigma/phi); 0 keeps the pure sign law', 'm/s',
       0.0, 100.0),
    _P('estimator', 'kalman_turn', 'range-rate estimator', choices=tuple(ESTIMATORS)),
    _P('ego_motion', 'commands', "where kalman_turn takes the pursuer's own motion: its "
       'commands (ideal base only) or the odom topic (nav_msgs/Odometry)',
       choices=('commands', 'odometry')),
    _P('range_noise_std', 0.05, 'range noise standard deviation assumed by the estimator and '
       'the outlier gate', 'm', _POS, 100.0),
    _P('range_offset', 0.0, 'calibration: constant offset of the sensor, subtracted from '
       'every valid reading before anything else (reading = range_scale * d + range_offset; '
       '`calibrate` estimates it)', 'm', -10.0, 10.0),
    _P('range_scale', 1.0, 'calibration: scale of the sensor; every valid reading minus '
       'range_offset is divided by it', '', 0.5, 2.0),
    _P('range_noise_from_variance', False, 'use sqrt(Range.variance) instead of '
       'range_noise_std when the driver fills it (> 0)'),
    *ESTIMATOR_PARAMS,
    _P('control_rate', 0.0, 'fixed control rate; 0 sends one command per accepted range '
       '(else at least 1 Hz)', 'Hz', 0.0, 1e3),
    _P('cmd_vel_stamped', False, 'publish cmd_vel as TwistStamped (diff_drive_controller)'),
    _P('autostart', True, 'configure and activate the managed (lifecycle) node at start; '
       'false: inactive, sending nothing, until a lifecycle manager or ros2 lifecycle set '
       'activates it'),
    _P('cmd_vel_stamp', 'reading', "stamp of a TwistStamped cmd_vel: the range reading's "
       "stamp, or now (node clock), so a base controller's cmd_vel_timeout measures the "
       "command's own age; guidance/command keeps the reading's stamp",
       choices=('reading', 'now')),
    _P('range_qos', 'sensor_data', 'QoS of the range subscription',
       choices=('sensor_data', 'reliable')),
    _P('frame_id', 'base_link', 'frame of the published command and estimate (a relative '
       'name gets the namespace, /name is taken as is)'),
    _P('expected_frame_id', '', 'frame_id the range must carry; others are used but warned '
       'about once (empty: any)'),
    _P('range_timeout', SafetyConfig().timeout, 'no accepted range for this long (steady '
       'clock; in simulated time also the simulated clock): safe behaviour', 's', 0.1, 60.0),
    _P('range_publishers', 1, 'publishers expected on range; more: safe behaviour (spoofing)',
       '', 1, 100),
    _P('timeout_action', 'stop', 'safe behaviour on timeout: stop, or circle (speed, +umax)',
       choices=('stop', 'circle')),
    _P('max_future', 1.0, 'stamps further ahead of the node clock are refused', 's',
       0.0, 1e6),
    _P('gate.enabled', True, 'refuse range jumps the speed bounds cannot explain'),
    _P('gate.recover_after', 3, 'consistent jumps taken as real (the estimator restarts, '
       'or kalman_turn judges them)', '', 1, 1000),
    _P('target.max_speed', 0.15, 'known bound vmax_1 of the target speed', 'm/s', 0.0, 100.0),
    _P('target.max_turn_rate', 0.5, 'known bound umax_1 of the target turn rate', 'rad/s',
       0.0, 100.0),
    _P('target.max_accel', 0.0, 'known bound amax_1 of the target acceleration', 'm/s^2',
       0.0, 1e4),
)

TARGET_SIM_PARAMS: tuple[ParamSpec, ...] = (
    _P('model', 'stationary', 'target motion model', choices=tuple(TARGET_MODELS)),
    _P('max_speed', 0.15, 'target speed bound vmax_1', 'm/s', 0.0, 100.0),
    _P('max_turn_rate', 0.5, 'target turn-rate bound umax_1', 'rad/s', 0.0, 100.0),
    _P('max_accel', 0.0, 'target acceleration bound amax_1; 0 keeps the initial speed', 'm/s^2',
       0.0, 1e4),
    _P('initial_x', -12.0, 'initial x', 'm', -1e6, 1e6),
    _P('initial_y', 0.0, 'initial y', 'm', -1e6, 1e6),
    _P('initial_theta', math.pi, 'initial heading', 'rad', -2 * math.pi, 2 * math.pi),
    _P('initial_speed', 0.0, 'initial speed (clipped to max_speed)', 'm/s', 0.0, 100.0),
    _P('seed', 1, 'seed of the random model', '', 0, 2 ** 31 - 1),
    _P('straight.speed_fraction', 1.0, 'straight: speed as a fraction of vmax_1', '', 0.0, 1.0),
    _P('constant_turn.turn_fraction', 1.0, 'constant_turn: turn rate / umax_1', '', -1.0, 1.0),
    _P('sinusoidal.period', 30.0, 'sinusoidal: period of the turn rate', 's', _POS, 1e6),
    _P('sinusoidal.amplitude_fraction', 1.0, 'sinusoidal: amplitude / umax_1', '', 0.0, 1.0),
    _P('sinusoidal.phase', 0.0, 'sinusoidal: phase', 'rad', -2 * math.pi, 2 * math.pi),
    _P('random.min_hold', 2.0, 'random: shortest hold of a command', 's', _POS, 1e6),
    _P('random.max_hold', 10.0, 'random: longest hold of a command', 's', _POS, 1e6),
    _P('random.min_speed_fraction', 0.0, 'random: lowest speed / vmax_1', '', 0.0, 1.0),
    _P('evasive.gain', 5.0, 'evasive: heading-error gain', '1/s', _POS, 1e4),
    _P('mimic.gain', 5.0, 'mimic: heading-error gain (copies the pursuer heading)', '1/s',
       _POS, 1e4),
    _P('cut_inside.gain', 5.0, 'cut_inside: heading-error gain (turns towards the pursuer)',
       '1/s', _POS, 1e4),
    _P('scripted.path', '', 'scripted: command table (CSV t,speed,turn_rate, as falsify '
       'writes it); a relative path is relative to the params file that names it (nodes: '
       'the first --params-file folder that holds it, else the working directory)'),
    _P('publish_rate', 50.0, 'odometry rate in real-time mode', 'Hz', _POS, 1e4),
    _P('lockstep', True, 'with use_sim_time: step when the plant publishes pursuer/odom'),
    _P('world_frame', '/world', 'frame of the ground truth (shared by both robots)'),
    _P('odom_frame', 'target/odom', "the target's own odometry frame (origin: its start)"),
    _P('base_frame', 'target/base_link', "the target's body frame"),
    _P('truth_frame', 'target/base_link_truth', 'child frame of the ground truth (world -> '
       'it): not base_frame, which the own odometry parents, so no frame has two parents'),
)

PLANT_PARAMS: tuple[ParamSpec, ...] = (
    _P('initial_x', 0.0, 'pursuer initial x', 'm', -1e6, 1e6),
    _P('initial_y', 0.0, 'pursuer initial y', 'm', -1e6, 1e6),
    _P('initial_theta', 0.0, 'pursuer initial heading', 'rad', -2 * math.pi, 2 * math.pi),
    _P('max_speed', 0.5, 'pursuer speed bound; commands are saturated to it', 'm/s', 0.0, 100.0),
    _P('max_turn_rate', 1.0, 'pursuer turn-rate bound; commands are saturated', 'rad/s',
       0.0, 100.0),
    _P('duration', DEFAULT_DURATION, 'simulated run length; 0 runs until stopped', 's', 0.0, 1e7),
    _P('seed', 0, 'seed of the sensor model', '', 0, 2 ** 31 - 1),
    _P('sensor.rate', 50.0, 'range sample rate', 'Hz', _POS, 1e4),
    _P('sensor.noise_std', 0.0, 'Gaussian range noise sigma', 'm', 0.0, 100.0),
    _P('sensor.bias', 0.0, 'constant offset of every reading (reading = sensor.scale * d + '
       'sensor.bias + noise; a UWB antenna delay)', 'm', -10.0, 10.0),
    _P('sensor.scale', 1.0, 'scale of the reported range (a UWB clock or propagation-speed '
       'error)', '', 0.5, 2.0),
    _P('sensor.correlated_std', 0.0, 'standard deviation of a Gauss-Markov error over the '
       'distance both ends travel (UWB multipath; 0: none)', 'm', 0.0, 100.0),
    _P('sensor.correlation_length', 0.7, 'its correlation length in distance travelled',
       'm', 1e-3, 1e4),
    _P('sensor.spike_probability', 0.0, 'chance a reading is an upward spike', '', 0.0, 1.0),
    _P('sensor.spike_max', 3.0, 'largest spike (each uniform from 0.2 m to it)', 'm', 0.2,
       1e3),
    _P('sensor.trace', '', 'CSV of a recorded error sequence (header t or travel, and error) '
       'added to the true range in place of the synthetic noise, wrapping at its end; '
       "relative to the params file's folder; empty: none"),
    _P('sensor.trace_index', 'time', 'what sensor.trace is indexed by: time [s] or distance '
       'both ends travelled [m]', choices=('time', 'travel')),
    _P('sensor.dropout_probability', 0.0, 'chance a sample is not sent', '', 0.0, 1.0),
    _P('sensor.outlier_probability', 0.0, 'chance a sample is an outlier', '', 0.0, 1.0),
    _P('sensor.outlier_size', 0.0, 'size of an outlier', 'm', 0.0, 1e4),
    _P('sensor.invalid_probability', 0.0, 'chance a sample is NaN', '', 0.0, 1.0),
    _P('sensor.min_range', 0.05, 'smallest reportable range (below: -Inf)', 'm', 0.0, 1e4),
    _P('sensor.max_range', 100.0, 'largest reportable range (beyond: +Inf)', 'm', _POS, 1e6),
    _P('sensor.field_of_view', 6.283185307179586, 'Range.field_of_view', 'rad', 0.0, 6.3),
    _P('sensor.noise_dof', 0.0, 'Student-t degrees of freedom of the noise (heavy tails, '
       'same sigma); 0 keeps it Gaussian', '', 0.0, 1e6),
    _P('sensor.nlos_rate', 0.0, 'non-line-of-sight bursts per second (a positive bias)',
       '1/s', 0.0, 100.0),
    _P('sensor.nlos_bias', 0.3, 'mean bias of a non-line-of-sight burst', 'm', 0.0, 100.0),
    _P('sensor.nlos_duration', 1.0, 'mean length of a non-line-of-sight burst', 's',
       0.0, 600.0),
    _P('actuator.speed_lag', 0.0, 'first-order time constant of the speed (0: instant)', 's',
       0.0, 10.0),
    _P('actuator.turn_lag', 0.0, 'first-order time constant of the turn rate (0: instant)',
       's', 0.0, 10.0),
    _P('actuator.max_accel', 0.0, 'bound on the rate of change of speed (0: none)', 'm/s^2',
       0.0, 1e4),
    _P('actuator.max_turn_accel', 0.0, 'bound on the rate of change of the turn rate '
       '(0: none)', 'rad/s^2', 0.0, 1e4),
    _P('odometry.rate', 50.0, 'rate of pursuer/wheel_odom (at most one per sensor sample '
       'in lockstep)', 'Hz', _POS, 1e4),
    _P('odometry.scale_error', 0.0, 'relative error of the odometry speed (0.03: 3 % fast)', '',
       -0.49, 0.49),
    _P('odometry.gyro_bias', 0.0, 'constant error of the odometry turn rate', 'rad/s',
       -10.0, 10.0),
    _P('odometry.speed_noise', 0.0, 'white noise of the odometry speed per sample', 'm/s',
       0.0, 100.0),
    _P('odometry.turn_noise', 0.0, 'white noise of the odometry turn rate per sample', 'rad/s',
       0.0, 100.0),
    _P('faults.latency', 0.0, 'readings arrive this late (stamp = measurement time)', 's',
       0.0, 60.0),
    _P('faults.burst_probability', 0.0, 'chance per sample that a silence burst starts', '',
       0.0, 1.0),
    _P('faults.burst_duration', 0.0, 'length of a silence burst', 's', 0.0, 600.0),
    _P('faults.duplicate_probability', 0.0, 'chance a reading is sent twice', '', 0.0, 1.0),
    _P('faults.reorder_probability', 0.0, 'chance a reading is sent after the next', '',
       0.0, 1.0),
    _P('faults.clock_jump_at', 0.0, 'when the simulated clock jumps (with '
       'faults.clock_jump_by)', 's', 0.0, 1e6),
    _P('faults.clock_jump_by', 0.0, 'the world runs this long without /clock, readings or '
       'odometry: the ROS clock jumps forward by it (0: no jump; lockstep and simulate)', 's',
       0.0, 3600.0),
    _P('lockstep', True, 'with use_sim_time: be the clock master and step in lockstep'),
    _P('min_range_subscribers', 1, 'lockstep starts once range has this many subscribers',
       '', 1, 100),
    _P('wait_for_recorder', False, 'lockstep starts once the recorder has subscribed every '
       'topic it records (it then advertises recorder/ready)'),
    _P('min_odom_subscribers', 1, 'lockstep starts once pursuer/odom has this many subscribers',
       '', 1, 100),
    _P('cmd_vel_stamped', False, 'expect cmd_vel as TwistStamped'),
    _P('range_qos', 'sensor_data', 'QoS of the range publisher',
       choices=('sensor_data', 'reliable')),
    _P('world_frame', '/world', 'frame of the ground truth, the truth and the markers'),
    _P('odom_frame', 'pursuer/odom', "the pursuer's own odometry frame (origin: its start)"),
    _P('base_frame', 'pursuer/base_link', "the pursuer's body frame"),
    _P('truth_frame', 'pursuer/base_link_truth', 'child frame of the ground truth (world -> '
       'it): not base_frame, which the own odometry parents, so no frame has two parents'),
    _P('sensor_frame_id', 'pursuer/range_sensor', 'frame_id of the range messages'),
    _P('markers.d0', 2.0, 'radius of the d0 circle drawn around the true target (0: none)', 'm',
       0.0, 1e4),
    _P('markers.period', 0.2, 'time between marker messages (node clock)', 's', 0.0, 60.0),
)


RECORDER_PARAMS: tuple[ParamSpec, ...] = (
    _P('path', 'bag', 'bag directory to create (must not exist)'),
    _P('topics', ['range', 'cmd_vel', 'pursuer/odom', 'target/odom', 'guidance/state',
                  'guidance/command', 'guidance/events', '/diagnostics', '/clock'],
       'topics to record (relative names resolve in the node namespace)'),
    _P('flush_period', 1.0, 'steady (wall) time between chunk flushes + fsync', 's',
       0.05, 60.0),
    _P('message_indexes', True, 'write MCAP message indexes (16 bytes a message); off halves '
       'a bag, readers then scan its chunks'),
)


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Flatten nested YAML mappings to dotted parameter names."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def resolve(specs: Iterable[ParamSpec], overrides: Mapping[str, Any]) -> dict[str, Value]:
    """
    Return every parameter's value: its default, replaced by a checked override.

    :raises ConfigError: on an unknown name or a value :meth:`ParamSpec.check` refuses.
    """
    table = {spec.name: spec for spec in specs}
    unknown = sorted(set(overrides) - set(table))
    if unknown:
        raise ConfigError(f'unknown parameter(s): {", ".join(unknown)}')
    values = {name: spec.default for name, spec in table.items()}
    for name, value in overrides.items():
        values[name] = table[name].check(value)
    return values


# every node's parameters, by node name (docs/parameters.md and ``--help`` list them)
NODE_PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    'pursuer': PURSUER_PARAMS, 'target_sim': TARGET_SIM_PARAMS, 'plant': PLANT_PARAMS,
    'recorder': RECORDER_PARAMS}


def help_text(node: str, summary: str) -> str:
    """Return a node executable's ``--help``: usage, ``summary``, its parameters."""
    rows = [f'  {s.name} ({s.default!r}{" " + s.unit if s.unit else ""}): {s.description}'
            for s in NODE_PARAMS.get(node, ())]
    return '\n'.join([f'usage: {node} [--ros-args [-p NAME:=VALUE] [--params-file FILE] '
                      '[-r FROM:=TO] ...]', '', summary, '',
                      'parameters (default; docs/parameters.md has their ranges):', *rows, ''])
