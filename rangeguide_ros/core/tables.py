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

"""Numeric CSV files with a header row naming their columns (error traces, tool inputs)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import ConfigError

__all__ = ['read_columns']


def read_columns(path: str | Path, required: Sequence[str],
                 optional: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """
    Return the named columns of a CSV file as float arrays (an empty cell: NaN).

    Other columns are ignored, and so are blank lines.

    :raises ConfigError: one line, for a file that is missing, unreadable or malformed.
    """
    try:
        # utf-8-sig: a byte-order mark (Excel's 'CSV UTF-8') is not part of the header
        with open(path, newline='', encoding='utf-8-sig') as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ConfigError(f'cannot read {path}: {err}') from None
    if not rows:
        raise ConfigError(f'{path}: empty; expected a header row naming {", ".join(required)}')
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        also = f' (optional: {", ".join(optional)})' if optional else ''
        raise ConfigError(f'{path}: no column {", ".join(missing)} in the header {header}; '
                          f'expected {", ".join(required)}{also}')
    wanted = [c for c in (*required, *optional) if c in header]
    index = {c: header.index(c) for c in wanted}
    out: dict[str, list[float]] = {c: [] for c in wanted}
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        for c in wanted:
            cell = row[index[c]].strip() if index[c] < len(row) else ''
            try:
                out[c].append(float(cell) if cell else math.nan)
            except ValueError:
                raise ConfigError(f'{path}:{line}: column {c}: not a number: {cell!r}') from None
    return {c: np.asarray(v) for c, v in out.items()}
