"""
The package's error types: a user mistake is a :class:`UserError`, never a ValueError.

Command-line tools and nodes turn a :class:`UserError` into one line and exit
code 2. Because it does not derive from ``ValueError`` or ``TypeError``, a real
bug (a ValueError from numpy, a TypeError from a wrong call) is never mistaken
for a user mistake: it still ends in a traceback that points at the bug.
"""

from __future__ import annotations

__all__ = ['ConfigError', 'UserError']


class UserError(Exception):
    """Input a user can fix (a setting, a file, a path); the message is one line."""


class ConfigError(UserError):
    """A setting without physical meaning or outside what a model accepts."""
