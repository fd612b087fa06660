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

"""Argument checks shared by the core: one-line ConfigErrors naming the argument."""

from __future__ import annotations

import math
from typing import Any

from .errors import ConfigError

__all__ = ['POSITIVE', 'fraction', 'nonnegative', 'positive']

POSITIVE = 1e-6   # the smallest value a parameter that must be > 0 accepts


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{name} must be a number, got {value!r}')
    return float(value)


def positive(name: str, value: Any) -> float:
    """Return ``value`` as a float if it is finite and > 0, else raise ConfigError."""
    v = _number(name, value)
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f'{name} must be a finite number > 0, got {value!r}')
    return v


def nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float if it is finite and >= 0, else raise ConfigError."""
    v = _number(name, value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ConfigError(f'{name} must be a finite number >= 0, got {value!r}')
    return v


def fraction(name: str, value: Any) -> float:
    """Return ``value`` as a float if it lies in [0, 1], else raise ConfigError."""
    v = _number(name, value)
    if not (math.isfinite(v) and 0.0 <= v <= 1.0):
        raise ConfigError(f'{name} must lie in [0, 1], got {value!r}')
    return v
