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

"""Build an object by name from a registry, with one-line errors for parameter files."""

from __future__ import annotations

import inspect
from typing import Any, Callable, Mapping, TypeVar

from .errors import ConfigError

__all__ = ['build']

T = TypeVar('T')


def build(registry: Mapping[str, Callable[..., T]], kind: str, name: str, *args: Any,
          **settings: Any) -> T:
    """
    Call ``registry[name](*args, **settings)``.

    :raises ConfigError: for an unknown name (listing the choices) or a setting the
        factory does not take (checked against its signature before the call, so a
        TypeError raised inside the factory is a bug and propagates).
    """
    try:
        factory = registry[name]
    except KeyError:
        raise ConfigError(
            f'unknown {kind} {name!r}; choose one of {", ".join(sorted(registry))}') from None
    try:
        inspect.signature(factory).bind(*args, **settings)
    except TypeError as err:
        raise ConfigError(f'bad settings for {kind} {name!r}: {err}') from None
    return factory(*args, **settings)
