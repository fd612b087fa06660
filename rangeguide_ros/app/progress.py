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

"""Progress lines for long command-line runs: done of total, rate, ETA (to stderr)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ['Progress']


class Progress:
    """
    Print ``label: k/N runs, R/s, ETA S s`` at most every ``every`` seconds, and at the end.

    :param total: how many steps the run has.
    :param label: what is counted.
    :param every: shortest wall time between two lines [s].
    """

    def __init__(self, total: int, label: str, *, every: float = 3.0,
                 stream: TextIO | None = None) -> None:
        """Start counting now."""
        self.total, self.label, self.every = max(int(total), 1), label, every
        self.done = 0
        self._stream = stream if stream is not None else sys.stderr
        self._start = self._last = time.monotonic()

    def step(self, n: int = 1) -> None:
        """Count ``n`` more steps; print a line when it is time (or at the end)."""
        self.done += n
        now = time.monotonic()
        if now - self._last >= self.every or self.done >= self.total:
            self._last = now
            elapsed = max(now - self._start, 1e-9)
            rate = self.done / elapsed
            eta = (self.total - self.done) / rate if rate > 0 else float('inf')
            print(f'{self.label}: {self.done}/{self.total} ({rate:.2f}/s, '
                  f'{"done" if self.done >= self.total else f"ETA {eta:.0f} s"}, '
                  f'{elapsed:.0f} s so far)', file=self._stream, flush=True)
