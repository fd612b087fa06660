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
The pursuer's configuration, built once from its parameters and handed on.

:class:`PursuerConfig` is the single mapping from the pursuer's parameter
values (see :data:`~rangeguide_ros.params.param_spec.PURSUER_PARAMS`) to core objects:
the guidance law, the estimator (name, settings and a factory), the outlier
gate, the range noise, and the theory's :class:`~rangeguide_ros.core.analysis.theory.Bounds`.
The pursuer node, the offline simulator (:mod:`rangeguide_ros.params.scenario`),
``check`` and ``tune`` all build it with :meth:`PursuerConfig.from_params`, so a
setting is checked in one place and means the same thing everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

from ..core.analysis.theory import Bounds
from ..core.errors import ConfigError
from ..core.estimation import ESTIMATORS, make_estimator, RangeRateEstimator
from ..core.guidance.controller import OutlierGate
from ..core.guidance.law import GuidanceLaw
from ..core.kinematics import UnicycleLimits

__all__ = ['MIN_CONTROL_RATE', 'PursuerConfig', 'PursuerShell']

MIN_CONTROL_RATE = 1.0     # [Hz] a fixed control rate below this leaves the robot uncommanded


def _estimator_settings(p: Mapping[str, Any], noise_std: float) -> dict[str, Any]:
    """Return the chosen estimator's keyword settings: what it declares it takes."""
    cls = ESTIMATORS[p['estimator']]
    given = {'measurement_std': noise_std,     # the range-rate bound from the told speeds
             'max_range_rate': p['speed'] + p['target.max_speed']}
    return {**{key: given[key] for key in cls.given},
            **{s.keyword: p[s.parameter] for s in cls.settings}}


@dataclass(frozen=True)
class PursuerConfig:
    """
    Everything the pursuer's decisions depend on, checked once.

    :param law: the guidance law (2)-(3).
    :param estimator: name in :data:`~rangeguide_ros.core.estimation.ESTIMATORS`.
    :param estimator_settings: its keyword settings (the range noise included).
    :param gate: the outlier gate, or None when disabled.
    :param target: the target bounds the pursuer is told (vmax_1, umax_1, amax_1).
    :param noise_std: range noise standard deviation [m] assumed by estimator and gate.
    :param params: the parameter values it was built from (for rebuilding with changes).
    """

    law: GuidanceLaw
    estimator: str
    estimator_settings: Mapping[str, Any]
    gate: OutlierGate | None
    target: UnicycleLimits
    noise_std: float
    params: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @classmethod
    def from_params(cls, p: Mapping[str, Any], *,
                    noise_std: float | None = None) -> PursuerConfig:
        """
        Build the configuration from resolved pursuer parameter values.

        :param noise_std: range noise [m] to use instead of ``range_noise_std`` (the
            driver's ``Range.variance`` when ``range_noise_from_variance`` is set).
        :raises ConfigError: for values the law, the estimator or the gate refuse.
        """
        rate = p.get('control_rate', 0.0)
        if rate and not MIN_CONTROL_RATE <= rate:
            raise ConfigError(f'control_rate must be 0 (one command per range) or at least '
                              f'{MIN_CONTROL_RATE:g} Hz, got {rate:g}')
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
        return cls(law, p['estimator'], settings, gate, target, std, dict(p))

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
        return replace(self, law=replace(self.law, gamma=gamma, delta=delta),
                       params={**self.params, 'gamma': gamma, 'delta': delta})

    def with_noise_std(self, std: float) -> PursuerConfig:
        """Return this configuration assuming range noise ``std`` [m]."""
        return PursuerConfig.from_params(self.params, noise_std=std)


@dataclass(frozen=True)
class PursuerShell:
    """
    The pursuer node's own settings, typed: what its ROS shell does with topics and time.

    The decisions' settings are :class:`PursuerConfig` and
    :class:`~rangeguide_ros.core.guidance.step.StepRules`; these are the rest the node
    reads (each field is the pursuer parameter of the same name).
    """

    cmd_vel_stamped: bool           # publish cmd_vel as TwistStamped
    cmd_vel_stamp: str              # 'reading' or 'now'
    range_qos: str                  # 'sensor_data' or 'reliable'
    ego_motion: str                 # 'commands' or 'odometry'
    control_rate: float             # [Hz] 0: one command per accepted range
    range_timeout: float            # [s] no accepted range this long: safe behaviour
    range_noise_from_variance: bool  # take the noise from Range.variance
    timeout_action: str             # 'stop' or 'circle'
    estimator: str                  # the estimator's name (for the start-up line)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> PursuerShell:
        """Return the shell settings of resolved pursuer parameter values."""
        return cls(**{f.name: p[f.name] for f in fields(cls)})

    @property
    def uses_odometry(self) -> bool:
        """Tell whether the pursuer's own motion comes from the odom topic."""
        return self.ego_motion == 'odometry'
