"""Build an object by name from a registry, with one-line errors for parameter files."""

from __future__ import annotations

from typing import Any, Callable, Mapping, TypeVar

__all__ = ['build']

T = TypeVar('T')


def build(registry: Mapping[str, Callable[..., T]], kind: str, name: str, *args: Any,
          **settings: Any) -> T:
    """
    Call ``registry[name](*args, **settings)``.

    :raises ValueError: for an unknown name (listing the choices) or a setting the
        factory does not take.
    """
    try:
        factory = registry[name]
    except KeyError:
        raise ValueError(
            f'unknown {kind} {name!r}; choose one of {", ".join(sorted(registry))}') from None
    try:
        return factory(*args, **settings)
    except TypeError as err:
        raise ValueError(f'bad settings for {kind} {name!r}: {err}') from err
