"""
Target motion models. Each returns (speed command [m/s], turn-rate command [rad/s]).

Every model is driven through :func:`rangeguide_ros.core.kinematics.step`, which
saturates the commands to the target's bounds (vmax_1, umax_1, amax_1), so no
model can exceed them. Random models draw from their own seeded generator.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
import math
from typing import Any, Callable

import numpy as np

from .checks import fraction
from .errors import ConfigError
from .factory import build
from .kinematics import UnicycleLimits, UnicycleState, wrap_angle

__all__ = [
    'TARGET_MODELS', 'ConstantTurn', 'Evasive', 'RandomManeuver', 'Sinusoidal', 'Stationary',
    'StraightLine', 'TargetModel', 'make_target_model',
]


class TargetModel(ABC):
    """A rule for the target's commands; bounds come from ``limits``."""

    name: str = ''

    def __init__(self, limits: UnicycleLimits) -> None:
        """Keep the target's bounds."""
        self.limits = limits

    @abstractmethod
    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Return (speed [m/s], turn rate [rad/s]) to hold from time t [s]."""


class Stationary(TargetModel):
    """A steady target: v_1 = 0, u_1 = 0."""

    name = 'stationary'

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Stand still."""
        return 0.0, 0.0


class StraightLine(TargetModel):
    """
    Drive straight at a fraction of vmax_1.

    :param speed_fraction: speed as a fraction of vmax_1, in [0, 1].
    """

    name = 'straight'

    def __init__(self, limits: UnicycleLimits, *, speed_fraction: float = 1.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        self.speed = fraction('speed_fraction', speed_fraction) * limits.max_speed

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Full speed, no turn."""
        return self.speed, 0.0


class ConstantTurn(TargetModel):
    """
    Circle at vmax_1 with a constant turn rate.

    :param turn_fraction: turn rate as a signed fraction of umax_1, in [-1, 1].
    """

    name = 'constant_turn'

    def __init__(self, limits: UnicycleLimits, *, turn_fraction: float = 1.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        if not (math.isfinite(turn_fraction) and abs(turn_fraction) <= 1.0):
            raise ConfigError(f'turn_fraction must lie in [-1, 1], got {turn_fraction!r}')
        self.turn = turn_fraction * limits.max_turn_rate

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Full speed, constant turn."""
        return self.limits.max_speed, self.turn


class Sinusoidal(TargetModel):
    """
    Full speed with a sinusoidal turn rate u_1 = a umax_1 sin(2 pi t / T + phase).

    :param period: T [s], > 0.
    :param amplitude_fraction: a, in [0, 1].
    :param phase: [rad].
    """

    name = 'sinusoidal'

    def __init__(self, limits: UnicycleLimits, *, period: float = 30.0,
                 amplitude_fraction: float = 1.0, phase: float = 0.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        if not (math.isfinite(period) and period > 0.0):
            raise ConfigError(f'period must be > 0, got {period!r}')
        self.period = period
        self.amplitude = fraction('amplitude_fraction', amplitude_fraction) * limits.max_turn_rate
        self.phase = float(phase)

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Full speed, sinusoidal turn."""
        return (self.limits.max_speed,
                self.amplitude * math.sin(2.0 * math.pi * t / self.period + self.phase))


class RandomManeuver(TargetModel):
    """
    Piecewise-constant random commands, re-drawn after random hold times.

    Speed is uniform in [min_speed_fraction, 1] * vmax_1 and turn rate uniform in
    [-umax_1, umax_1]; each pair is held for a time uniform in [min_hold, max_hold].

    :param seed: seed of the model's own generator.
    :param min_hold: shortest hold [s], > 0.
    :param max_hold: longest hold [s], >= min_hold.
    :param min_speed_fraction: in [0, 1].
    """

    name = 'random'

    def __init__(self, limits: UnicycleLimits, *, seed: int = 0, min_hold: float = 2.0,
                 max_hold: float = 10.0, min_speed_fraction: float = 0.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        if not (0.0 < min_hold <= max_hold < math.inf):
            raise ConfigError(f'need 0 < min_hold <= max_hold, got {min_hold!r}, {max_hold!r}')
        self.min_hold, self.max_hold = min_hold, max_hold
        self.min_speed = fraction('min_speed_fraction', min_speed_fraction)
        self._rng = np.random.default_rng(seed)
        self._until = -math.inf
        self._cmd = (0.0, 0.0)

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Hold the current random pair; draw a new one when its time is up."""
        while t >= self._until:
            speed = self._rng.uniform(self.min_speed, 1.0) * self.limits.max_speed
            turn = self._rng.uniform(-1.0, 1.0) * self.limits.max_turn_rate
            hold = self._rng.uniform(self.min_hold, self.max_hold)
            self._until = max(self._until, t) + hold
            self._cmd = (speed, turn)
        return self._cmd


class Evasive(TargetModel):
    """
    Flee: full speed, turning at up to umax_1 towards the heading away from the pursuer.

    :param gain: turn-rate gain on the heading error [1/s]; the command saturates at umax_1.
    """

    name = 'evasive'

    def __init__(self, limits: UnicycleLimits, *, gain: float = 5.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        if not (math.isfinite(gain) and gain > 0.0):
            raise ConfigError(f'gain must be > 0, got {gain!r}')
        self.gain = gain

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Steer to the bearing that points from the pursuer through the target."""
        away = math.atan2(target.y - pursuer.y, target.x - pursuer.x)
        return self.limits.max_speed, self.gain * wrap_angle(away - target.theta)


TARGET_MODELS: dict[str, Callable[..., TargetModel]] = {
    cls.name: cls
    for cls in (Stationary, StraightLine, ConstantTurn, Sinusoidal, RandomManeuver, Evasive)
}


def make_target_model(name: str, limits: UnicycleLimits, *, seed: int = 0,
                      **settings: Any) -> TargetModel:
    """
    Build a target model by name; ``seed`` goes to the models that draw random numbers.

    :raises ConfigError: for an unknown name or a setting the model does not take.
    """
    if TARGET_MODELS.get(name) is RandomManeuver:
        settings = {'seed': seed, **settings}
    return build(TARGET_MODELS, 'target model', name, limits, **settings)
