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
A scalar function over arrays, element by element, with the scalar code's own bits.

The batch forms (``*_batch.py``, ``world/batch_loop.py``) must reproduce the scalar
simulator to the bit; where numpy's own function rounds otherwise (``np.hypot``
against ``math.hypot`` on 0.6 % of pairs, numpy's square against C's ``pow`` on
0.1 % of values), :func:`each` applies the Python one to every element.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ['each', 'square']


def each(fn: Callable[..., float], *arrays: np.ndarray) -> np.ndarray:
    """Return ``fn`` of every element (or of every tuple of elements) as a float array."""
    return np.fromiter(map(fn, *(a.tolist() for a in arrays)), float, arrays[0].size)


def square(v: float) -> float:
    """Return ``v ** 2`` as Python computes it (C's ``pow``)."""
    return v ** 2
