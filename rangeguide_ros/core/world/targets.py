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
Target motion models. Each returns (speed command [m/s], turn-rate command [rad/s]).

Every model is driven through :func:`rangeguide_ros.core.kinematics.step`, which
saturates the commands to the target's bounds (vmax_1, umax_1, amax_1), so no
model can exceed them. Random models draw from their own seeded generator.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
import bisect
import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..errors import ConfigError
from ..factory import build
from ..files import write_atomic
from ..kinematics import UnicycleLimits, UnicycleState, wrap_angle
from ..validate import fraction

__all__ = [
    'ADVERSARIES', 'SCRIPT_HEADER', 'TARGET_MODELS', 'ConstantTurn', 'CutInside', 'Evasive',
    'Mimic', 'RandomManeuver', 'Scripted', 'Sinusoidal', 'Stationary', 'StraightLine',
    'TargetModel', 'make_target_model', 'read_script', 'run_length', 'write_script',
]

SCRIPT_HEADER = 't,speed,turn_rate'
# the closed-loop adversaries: they react to the pursuer's pose
ADVERSARIES = ('mimic', 'evasive', 'cut_inside')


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


class _Steering(TargetModel):
    """
    A closed-loop adversary: turn at ``gain`` times the error to a heading set by the pursuer.

    :param gain: turn-rate gain on the heading error [1/s] (the command saturates at umax_1).
    :param offset: added to the model's heading [rad] (the falsifier searches it).
    :param speed_fraction: speed as a fraction of vmax_1, in [0, 1].
    """

    def __init__(self, limits: UnicycleLimits, *, gain: float = 5.0, offset: float = 0.0,
                 speed_fraction: float = 1.0) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        if not (math.isfinite(gain) and gain > 0.0):
            raise ConfigError(f'gain must be > 0, got {gain!r}')
        if not math.isfinite(offset):
            raise ConfigError(f'offset must be finite, got {offset!r}')
        self.gain, self.offset = gain, offset
        self.speed = fraction('speed_fraction', speed_fraction) * limits.max_speed

    @abstractmethod
    def _heading(self, target: UnicycleState, pursuer: UnicycleState) -> float:
        """Return the heading the model steers to [rad]."""

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Steer towards the model's heading (plus ``offset``)."""
        heading = self._heading(target, pursuer) + self.offset
        return self.speed, self.gain * wrap_angle(heading - target.theta)


class Evasive(_Steering):
    """
    Flee: full speed, turning at up to umax_1 towards the heading away from the pursuer.

    :param gain: turn-rate gain on the heading error [1/s]; the command saturates at umax_1.
    """

    name = 'evasive'

    def _heading(self, target: UnicycleState, pursuer: UnicycleState) -> float:
        return math.atan2(target.y - pursuer.y, target.x - pursuer.x)


class Mimic(_Steering):
    """
    Heading mimic: full speed, turning to copy the pursuer's heading.

    Against a circling pursuer this keeps the relative velocity small and slowly
    varying: the case where a sampled loop holds a steady offset.

    :param gain: turn-rate gain on the heading error [1/s]; the command saturates at umax_1.
    """

    name = 'mimic'

    def _heading(self, target: UnicycleState, pursuer: UnicycleState) -> float:
        return pursuer.theta


class CutInside(_Steering):
    """
    Cut inside: full speed, turning towards the pursuer (into the d0 circle).

    :param gain: turn-rate gain on the heading error [1/s]; the command saturates at umax_1.
    """

    name = 'cut_inside'

    def _heading(self, target: UnicycleState, pursuer: UnicycleState) -> float:
        return math.atan2(pursuer.y - target.y, pursuer.x - target.x)


class Scripted(TargetModel):
    """
    Replay a command table: from ``times[i]`` hold ``speeds[i]`` and ``turn_rates[i]``.

    ``falsify`` writes its worst cases this way, so ``simulate`` and the live trio
    drive the target exactly as the search did. Before ``times[0]`` the first pair holds.

    :param times: segment start times [s], strictly increasing.
    :param speeds: speed commands [m/s], one per segment.
    :param turn_rates: turn-rate commands [rad/s], one per segment.
    """

    name = 'scripted'
    TOLERANCE = 1e-6     # [s]: a node's stamp within this of a segment start is in it

    def __init__(self, limits: UnicycleLimits, *, times: Sequence[float] = (0.0,),
                 speeds: Sequence[float] = (0.0,), turn_rates: Sequence[float] = (0.0,)) -> None:
        """Create the model; see the class docstring."""
        super().__init__(limits)
        self.times = [float(x) for x in times]
        self.speeds = [float(x) for x in speeds]
        self.turn_rates = [float(x) for x in turn_rates]
        n = len(self.times)
        if n == 0 or len(self.speeds) != n or len(self.turn_rates) != n:
            raise ConfigError(f'scripted: times, speeds and turn_rates need the same length '
                              f'>= 1, got {n}, {len(self.speeds)}, {len(self.turn_rates)}')
        values = self.times + self.speeds + self.turn_rates
        if not all(math.isfinite(x) for x in values):
            raise ConfigError('scripted: every time and command must be finite')
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ConfigError('scripted: times must be strictly increasing')

    def command(self, t: float, target: UnicycleState,
                pursuer: UnicycleState) -> tuple[float, float]:
        """Return the pair of the segment that holds at t."""
        i = max(bisect.bisect_right(self.times, t + self.TOLERANCE) - 1, 0)
        return self.speeds[i], self.turn_rates[i]


def read_script(path: str | Path) -> dict[str, list[float]]:
    """
    Read a command table written by :func:`write_script` (CSV: t, speed, turn_rate).

    :raises ConfigError: one line, for a missing or malformed file.
    """
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise ConfigError(f'scripted: cannot read {path}: {err.strerror or err}') from None
    if not lines or lines[0].strip() != SCRIPT_HEADER:
        raise ConfigError(f'scripted: {path} must start with the line {SCRIPT_HEADER!r}')
    table: dict[str, list[float]] = {'times': [], 'speeds': [], 'turn_rates': []}
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        try:
            t, v, u = (float(x) for x in line.split(','))
        except ValueError:
            raise ConfigError(f'scripted: {path}:{number}: expected three numbers '
                              f't,speed,turn_rate, got {line[:60]!r}') from None
        table['times'].append(t)
        table['speeds'].append(v)
        table['turn_rates'].append(u)
    return table


def write_script(path: str | Path, times: Sequence[float], speeds: Sequence[float],
                 turn_rates: Sequence[float]) -> None:
    """Write a command table that :func:`read_script` reads back bit for bit (repr floats)."""
    rows = [SCRIPT_HEADER] + [f'{t!r},{v!r},{u!r}' for t, v, u in zip(times, speeds, turn_rates)]
    write_atomic(path, '\n'.join(rows) + '\n')


def run_length(times: Sequence[float], speeds: Sequence[float],
               turn_rates: Sequence[float]) -> tuple[list[float], list[float], list[float]]:
    """Drop the rows that repeat the previous command (the table means the same)."""
    out: tuple[list[float], list[float], list[float]] = ([], [], [])
    for t, v, u in zip(times, speeds, turn_rates):
        if not out[0] or (v, u) != (out[1][-1], out[2][-1]):
            out[0].append(float(t))
            out[1].append(float(v))
            out[2].append(float(u))
    return out


TARGET_MODELS: dict[str, Callable[..., TargetModel]] = {
    cls.name: cls
    for cls in (Stationary, StraightLine, ConstantTurn, Sinusoidal, RandomManeuver, Evasive,
                Mimic, CutInside, Scripted)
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
