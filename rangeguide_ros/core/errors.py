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
