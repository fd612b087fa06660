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
Rate-limited log lines: one line per cause and window, then its count.

A cause is a line's text with its numbers taken out (``ROS clock jumped by +5.000 s``
and ``... by -4.998 s`` are one cause), unless the caller names one. The first line of
a cause goes out at once; the same cause within :data:`WINDOW` seconds of steady time
is counted, not logged, and when the window ends the count goes out as one line
(``... (x102 more in the last 10 s)``) with the newest text. Time is the events'
steady time, so a replay limits as the node did.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import re

__all__ = ['LogLimiter', 'WINDOW', 'cause_of']

WINDOW = 10.0          # [s] of steady time between two lines of one cause

_NUMBER = re.compile(r'[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?')


def cause_of(text: str) -> str:
    """Return the cause of a log line: its text with every number replaced by '#'."""
    return _NUMBER.sub('#', text)


@dataclass
class _Held:
    since: float          # when the last line of this cause went out [s]
    count: int = 0        # lines of it held back since then
    level: int = 0
    text: str = ''        # the newest held line


class LogLimiter:
    """
    Let the first line of a cause through, count the rest for :data:`WINDOW` seconds.

    :param window: [s] of steady time between two lines of one cause.
    """

    def __init__(self, window: float = WINDOW) -> None:
        """Start with no cause seen."""
        self.window = window
        self._held: dict[str, _Held] = {}
        self.suppressed = 0           # lines held back in all, for diagnostics
        self._next_due = math.inf     # the earliest end of a window with lines held back

    def admit(self, level: int, text: str, now: float, cause: str = '') -> bool:
        """Tell whether a line goes out now; else count it under its cause."""
        key = cause or cause_of(text)
        held = self._held.get(key)
        if held is None or (held.count == 0 and now - held.since >= self.window):
            self._held[key] = _Held(now)
            return True
        held.count += 1
        held.level, held.text = max(held.level, level), text
        self.suppressed += 1
        self._next_due = min(self._next_due, held.since + self.window)
        return False

    def due(self, now: float) -> list[tuple[int, str]]:
        """Return the count lines of the causes whose window ended by ``now`` [s]."""
        if now < self._next_due:      # every event asks: nothing to do until a window ends
            return []
        out = []
        for held in self._held.values():
            if held.count and now - held.since >= self.window:
                out.append((held.level, f'{held.text} (x{held.count} more in the last '
                                        f'{now - held.since:.0f} s)'))
                held.since, held.count = now, 0
        self._next_due = min((h.since + self.window for h in self._held.values() if h.count),
                             default=math.inf)
        return out
