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

:func:`sin`, :func:`cos` and :func:`arctan2` are numpy's where numpy calls the C
library as ``math`` does, and ``math``'s element by element where it does not: on
a CPU with AVX-512 numpy dispatches them to its own vector code, which rounds
otherwise. Which is decided once, at import, on 4096 values of each (vector code
that rounds otherwise differs on a few per cent of them).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ['arctan2', 'cos', 'each', 'NUMPY_IS_LIBM', 'sin', 'square']


def each(fn: Callable[..., float], *arrays: np.ndarray) -> np.ndarray:
    """Return ``fn`` of every element (or of every tuple of elements) as a float array."""
    return np.fromiter(map(fn, *(a.tolist() for a in arrays)), float, arrays[0].size)


def square(v: float) -> float:
    """Return ``v ** 2`` as Python computes it (C's ``pow``)."""
    return v ** 2


def _probe() -> np.ndarray:
    """Return 4096 angles [rad] over the range the simulations see (and a few small ones)."""
    rng = np.random.default_rng(20261224)
    return np.concatenate([rng.uniform(-40.0, 40.0, 4000), rng.uniform(-1e-3, 1e-3, 96)])


def _agree() -> bool:
    x, y = _probe(), _probe()[::-1]
    return (np.array_equal(np.sin(x), each(math.sin, x))
            and np.array_equal(np.cos(x), each(math.cos, x))
            and np.array_equal(np.arctan2(y, x), each(math.atan2, y, x)))


NUMPY_IS_LIBM = _agree()     # numpy's sin, cos and arctan2 give math's bits here


def sin(a: np.ndarray) -> np.ndarray:
    """Return ``math.sin`` of each value (numpy's when it gives the same bits)."""
    return np.sin(a) if NUMPY_IS_LIBM else each(math.sin, np.asarray(a, dtype=float))


def cos(a: np.ndarray) -> np.ndarray:
    """Return ``math.cos`` of each value (numpy's when it gives the same bits)."""
    return np.cos(a) if NUMPY_IS_LIBM else each(math.cos, np.asarray(a, dtype=float))


def arctan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Return ``math.atan2`` of each pair (numpy's when it gives the same bits)."""
    if NUMPY_IS_LIBM:
        return np.arctan2(y, x)
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    return each(math.atan2, y, x)
