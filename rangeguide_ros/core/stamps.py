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

"""Time stamps as (sec, nanosec) pairs and as seconds, and series paired by stamp."""

from __future__ import annotations

import math
from typing import Mapping, Sequence, TypeVar

import numpy as np

__all__ = ['from_seconds', 'pair_by_stamp', 'to_seconds']

K = TypeVar('K', bound=float)


def from_seconds(t: float) -> tuple[int, int]:
    """Return (sec, nanosec) of t [s], t >= 0, nanosec rounded to the nearest."""
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return int(sec), nanosec


def to_seconds(sec: int, nanosec: int) -> float:
    """Return a (sec, nanosec) stamp in seconds [s]."""
    return sec + nanosec * 1e-9


def pair_by_stamp(a: Mapping[K, Sequence[float]], b: Mapping[K, Sequence[float]]
                  ) -> tuple[list[K], np.ndarray, np.ndarray]:
    """
    Pair two series keyed by stamp: the stamps both have, in order, and their values.

    :return: (sorted common stamps, a's values (n, k), b's values (n, k)).
    """
    keys = sorted(set(a) & set(b))
    width = len(next(iter(a.values()))) if a else len(next(iter(b.values()))) if b else 0
    if not keys:            # nothing in common (a run stopped before its first step)
        return keys, np.zeros((0, width)), np.zeros((0, width))
    pa = np.array([a[k] for k in keys], dtype=float).reshape(-1, width)
    pb = np.array([b[k] for k in keys], dtype=float).reshape(-1, width)
    return keys, pa, pb
