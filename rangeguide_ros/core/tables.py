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
Numeric CSV files with a header row naming their columns (error traces, tool inputs).

Read as a stream with limits (:func:`read_columns`): a regular file of at most
:data:`MAX_BYTES` bytes (``/dev/zero``, a FIFO or a directory is refused by its type
before it is opened, a larger or sparse file by its size), lines of at most
:data:`MAX_LINE` characters; a UTF-8 byte-order mark (Excel's "CSV UTF-8") and CRLF
line ends are accepted. The columns are kept as arrays of doubles, never as rows of
strings: 10^7 rows of three columns need 240 MB.
"""

from __future__ import annotations

from array import array
import csv
import math
import os
from pathlib import Path
import stat
from typing import IO, Iterator, Sequence

import numpy as np

from .errors import ConfigError

__all__ = ['MAX_BYTES', 'MAX_LINE', 'read_columns', 'table_file_problem']

MAX_BYTES = 2 * 1024 ** 3     # 2 GiB: a CSV larger than this is refused, not read
MAX_LINE = 65_536             # characters of one line, at most


def table_file_problem(path: str | Path, max_bytes: int = MAX_BYTES) -> str:
    """Return why ``path`` cannot be read as a table ('' when it can), without opening it."""
    try:
        info = os.stat(path)
    except OSError as err:
        return f'cannot read {path}: {err.strerror or err}'
    if stat.S_ISDIR(info.st_mode):
        return f'{path} is a directory, not a CSV file'
    if not stat.S_ISREG(info.st_mode):
        kind = ('a FIFO' if stat.S_ISFIFO(info.st_mode) else
                'a device' if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else
                'a socket' if stat.S_ISSOCK(info.st_mode) else 'not a regular file')
        return f'{path} is {kind}, not a CSV file'
    if info.st_size > max_bytes:
        return (f'{path}: {info.st_size / 1024 ** 2:.0f} MiB, larger than the '
                f'{max_bytes / 1024 ** 2:.0f} MiB a table may have')
    if info.st_size and hasattr(info, 'st_blocks') and info.st_blocks * 512 < info.st_size // 64:
        return f'{path}: a sparse file ({info.st_size} bytes, almost none stored), not a CSV file'
    return ''


def _lines(f: IO[str], path: str | Path) -> Iterator[str]:
    """Yield the lines of ``f``, refusing one longer than :data:`MAX_LINE`."""
    number = 0
    while True:
        line = f.readline(MAX_LINE + 1)
        if not line:
            return
        number += 1
        if len(line) > MAX_LINE and not line.endswith('\n'):
            raise ConfigError(f'{path}:{number}: a line longer than {MAX_LINE} characters; '
                              'not a CSV table')
        if '\0' in line:
            raise ConfigError(f'{path}:{number}: a NUL byte; not a text CSV file')
        yield line


def read_columns(path: str | Path, required: Sequence[str],
                 optional: Sequence[str] = (), *,
                 max_bytes: int = MAX_BYTES) -> dict[str, np.ndarray]:
    """
    Return the named columns of a CSV file as float arrays (an empty cell: NaN).

    Other columns are ignored, and so are blank lines.

    :raises ConfigError: one line, for a file that is missing, unreadable, of the
        wrong type or size, or malformed.
    """
    problem = table_file_problem(path, max_bytes)
    if problem:
        raise ConfigError(problem)
    try:
        # utf-8-sig: a byte-order mark (Excel's 'CSV UTF-8') is not part of the header
        with open(path, newline='', encoding='utf-8-sig') as f:
            return _parse(csv.reader(_lines(f, path)), path, required, optional)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise ConfigError(f'cannot read {path}: {err}') from None
    except MemoryError:
        raise ConfigError(f'{path}: too large to read in the memory this process may use') \
            from None


def _parse(rows: Iterator[list[str]], path: str | Path, required: Sequence[str],
           optional: Sequence[str]) -> dict[str, np.ndarray]:
    first = next(rows, None)
    if first is None:
        raise ConfigError(f'{path}: empty; expected a header row naming {", ".join(required)}')
    header = [h.strip() for h in first]
    missing = [c for c in required if c not in header]
    if missing:
        also = f' (optional: {", ".join(optional)})' if optional else ''
        raise ConfigError(f'{path}: no column {", ".join(missing)} in the header {header}; '
                          f'expected {", ".join(required)}{also}')
    wanted = [c for c in (*required, *optional) if c in header]
    index = [(c, header.index(c)) for c in wanted]
    out: dict[str, array] = {c: array('d') for c in wanted}
    for line, row in enumerate(rows, start=2):
        if not any(cell.strip() for cell in row):
            continue
        for c, i in index:
            cell = row[i].strip() if i < len(row) else ''
            try:
                out[c].append(float(cell) if cell else math.nan)
            except ValueError:
                raise ConfigError(f'{path}:{line}: column {c}: not a number: {cell!r}') from None
    return {c: np.frombuffer(v, dtype=float).copy() if len(v) else np.empty(0)
            for c, v in out.items()}
