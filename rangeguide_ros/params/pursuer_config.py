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
The pursuer's settings tree, built once from its parameters and handed on.

:class:`PursuerSettings` is the single mapping from the pursuer's parameter
values (see :data:`~rangeguide_ros.params.param_spec.PURSUER_PARAMS`) to typed
core objects, one home per field:

* ``decisions`` (:class:`PursuerConfig`): the guidance law, the estimator (name,
  settings and a factory), the outlier gate, the range noise, the target bounds
  told (and the theory's :class:`~rangeguide_ros.core.analysis.theory.Bounds`);
* ``rules`` (:class:`~rangeguide_ros.core.guidance.step.StepRules`): stamps,
  safety limits (``range_timeout`` is ``rules.safety.timeout``), calibration,
  the safe behaviour, the control rate;
* ``io`` (:class:`PursuerIO`): what the node's ROS shell does with topics.

The pursuer node, the offline simulator (:mod:`rangeguide_ros.params.scenario`),
``regress``, ``check`` and ``tune`` all build it with
:meth:`PursuerSettings.from_params`, so a setting is checked in one place and
means the same thing everywhere. Nothing here keeps the raw parameter dict.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from functools import lru_cache
from typing import Any, Mapping

from ..core.analysis.theory import Bounds, check, Report
from ..core.errors import ConfigError
from ..core.estimation import ESTIMATORS, make_estimator, RangeRateEstimator
from ..core.guidance.controller import OutlierGate
from ..core.guidance.law import GuidanceLaw
from ..core.guidance.machine import MachineSettings
from ..core.guidance.safety import SafetyConfig
from ..core.guidance.step import StepConfig, StepRules
from ..core.kinematics import UnicycleLimits

__all__ = ['PursuerConfig', 'PursuerIO', 'PursuerSettings', 'convergence', 'min_separation_of',
           'step_rules_of']


def _estimator_settings(p: Mapping[str, Any], noise_std: float) -> dict[str, Any]:
    """Return the chosen estimator's keyword settings: what it declares it takes."""
    cls = ESTIMATORS[p['estimator']]
    given = {'measurement_std': noise_std,     # the range-rate bound from the told speeds
             'max_range_rate': p['speed'] + p['target.max_speed']}
    return {**{key: given[key] for key in cls.given},
            **{s.keyword: p[s.parameter] for s in cls.settings}}


def min_separation_of(p: Mapping[str, Any]) -> float:
    """
    Return the minimum separation [m] of pursuer parameters (``min_separation``, or automatic).

    Automatic (0): d0/4, or the pursuer's turn radius speed/max_turn_rate when that is
    larger (at constant speed, the distance a full-rate turn needs to head away), at
    most d0/2.

    :raises ConfigError: if it is not below d0.
    """
    d0, given = float(p['d0']), float(p['min_separation'])
    if given == 0.0:
        return min(0.5 * d0, max(0.25 * d0, float(p['speed']) / float(p['max_turn_rate'])))
    if not given < d0:
        raise ConfigError(f'min_separation ({given:g} m) must be below d0 ({d0:g} m): the '
                          'pursuer would refuse to follow at the distance it is asked to keep')
    return given


def step_rules_of(p: Mapping[str, Any]) -> StepRules:
    """
    Return the step rules of resolved pursuer parameters.

    :raises ConfigError: for a ``min_separation`` not below ``d0``, a control rate
        below 1 Hz, and the other rules :class:`StepRules` refuses.
    """
    return StepRules(SafetyConfig(timeout=float(p['range_timeout']),
                                  max_publishers=int(p['range_publishers'])),
                     timeout_action=str(p['timeout_action']),
                     max_future=float(p['max_future']),
                     noise_from_variance=bool(p['range_noise_from_variance']),
                     min_separation=min_separation_of(p),
                     range_offset=float(p['range_offset']),
                     range_scale=float(p['range_scale']),
                     control_rate=float(p.get('control_rate', 0.0)))


@dataclass(frozen=True)
class PursuerConfig:
    """
    Everything the pursuer's estimate and law depend on, checked once.

    :param law: the guidance law (2)-(3).
    :param estimator: name in :data:`~rangeguide_ros.core.estimation.ESTIMATORS`.
    :param estimator_settings: its keyword settings (the range noise included).
    :param gate: the outlier gate, or None when disabled.
    :param target: the target bounds the pursuer is told (vmax_1, umax_1, amax_1).
    :param noise_std: range noise standard deviation [m] assumed by estimator and gate.
    """

    law: GuidanceLaw
    estimator: str
    estimator_settings: Mapping[str, Any]
    gate: OutlierGate | None
    target: UnicycleLimits
    noise_std: float

    @classmethod
    def from_params(cls, p: Mapping[str, Any], *,
                    noise_std: float | None = None) -> PursuerConfig:
        """
        Build the configuration from resolved pursuer parameter values.

        :param noise_std: range noise [m] to use instead of ``range_noise_std`` (the
            driver's ``Range.variance`` when ``range_noise_from_variance`` is set).
        :raises ConfigError: for values the law, the estimator or the gate refuse.
        """
        std = p['range_noise_std'] if noise_std is None else noise_std
        law = GuidanceLaw(d0=p['d0'], speed=p['speed'], max_turn_rate=p['max_turn_rate'],
                          gamma=p['gamma'], delta=p['delta'],
                          boundary_layer=p['boundary_layer'],
                          layer_integral=p['layer_integral'])
        settings = _estimator_settings(p, std)
        make_estimator(p['estimator'], **settings)       # refuse bad settings now
        gate = (OutlierGate(max_range_rate=p['speed'] + p['target.max_speed'], noise_std=std,
                            recover_after=p['gate.recover_after'])
                if p['gate.enabled'] else None)
        target = UnicycleLimits(p['target.max_speed'], p['target.max_turn_rate'],
                                p['target.max_accel'])
        return cls(law, p['estimator'], settings, gate, target, std)

    def make_estimator(self) -> RangeRateEstimator:
        """Return a fresh estimator of this configuration."""
        return make_estimator(self.estimator, **dict(self.estimator_settings))

    def bounds(self, d_init: float | None = None) -> Bounds:
        """Return the theory inputs, with the initial distance d(0) [m] if known."""
        law, t = self.law, self.target
        return Bounds(vmax2=law.speed, umax2=law.max_turn_rate, vmax1=t.max_speed,
                      umax1=t.max_turn_rate, amax1=t.max_accel, gamma=law.gamma,
                      delta=law.delta, d0=law.d0, d_init=d_init)

    def with_gains(self, gamma: float, delta: float) -> PursuerConfig:
        """Return this configuration with other gains gamma [1/s] and delta [m]."""
        return replace(self, law=replace(self.law, gamma=gamma, delta=delta))

    def with_noise_std(self, std: float) -> PursuerConfig:
        """Return this configuration assuming range noise ``std`` [m] (estimator and gate)."""
        settings = dict(self.estimator_settings)
        if 'measurement_std' in settings:
            settings['measurement_std'] = std
        gate = None if self.gate is None else replace(self.gate, noise_std=std)
        return replace(self, estimator_settings=settings, gate=gate, noise_std=std)


@dataclass(frozen=True)
class PursuerIO:
    """
    The pursuer node's own settings: what its ROS shell does with topics and frames.

    Each field is the pursuer parameter of the same name; they change no decision.
    """

    cmd_vel_stamped: bool           # publish cmd_vel as TwistStamped
    cmd_vel_stamp: str              # 'reading' or 'now'
    range_qos: str                  # 'sensor_data' or 'reliable'
    ego_motion: str                 # 'commands' or 'odometry'
    frame_id: str                   # of the stamped commands and beliefs
    expected_frame_id: str          # readings in another frame are counted ('' none)
    autostart: bool                 # configure and activate the managed node at start

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> PursuerIO:
        """Return the shell settings of resolved pursuer parameter values."""
        return cls(**{f.name: p[f.name] for f in fields(cls)})

    @property
    def uses_odometry(self) -> bool:
        """Tell whether the pursuer's own motion comes from the odom topic."""
        return self.ego_motion == 'odometry'


@dataclass(frozen=True)
class PursuerSettings:
    """
    The pursuer's settings tree (see the module docstring): decisions, rules, I/O.

    :meth:`from_params` is the one way from parameter values to it; equal values give
    equal trees.
    """

    decisions: PursuerConfig
    rules: StepRules
    io: PursuerIO

    @classmethod
    def from_params(cls, p: Mapping[str, Any], *,
                    noise_std: float | None = None) -> PursuerSettings:
        """
        Build the tree from resolved pursuer parameter values.

        :param noise_std: range noise [m] instead of ``range_noise_std``.
        :raises ConfigError: one line, for values that mean no settings.
        """
        return cls(PursuerConfig.from_params(p, noise_std=noise_std), step_rules_of(p),
                   PursuerIO.from_params(p))

    @property
    def control_rate(self) -> float:
        """Return the fixed control rate [Hz] (0: one command per callback of readings)."""
        return self.rules.control_rate

    def with_noise_std(self, std: float) -> PursuerSettings:
        """Return this tree assuming range noise ``std`` [m]."""
        return replace(self, decisions=self.decisions.with_noise_std(std))


def convergence(settings: PursuerSettings, d_init: float | None) -> Report:
    """
    Return the paper's conditions for ``settings`` and d(0) (the machine's check).

    Checked once per distinct set of bounds: a client alternating two settings at 300 Hz
    costs two checks, not one per set.
    """
    return _checked(settings.decisions.bounds(d_init))


@lru_cache(maxsize=256)
def _checked(bounds: Bounds) -> Report:
    return check(bounds)


def _typed(config: PursuerConfig, settings: PursuerSettings) -> tuple[StepConfig,
                                                                      MachineSettings]:
    """Let the type checker prove the tree is what the core's machine takes."""
    return config, settings
