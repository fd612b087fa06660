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
Files the package writes for a user: whole or not at all.

:func:`write_atomic` writes a temporary file beside the target, flushes it to disk
and renames it into place, so a full disk, a signal or a crash leaves the old file
(or nothing), never half of the new one; :func:`new_folder` does the same for a
folder of files (a bag): it is built in a temporary folder beside it and moved into
place when it is complete. A failure is one line (:class:`~rangeguide_ros.core.errors.UserError`).
"""

from __future__ import annotations

from contextlib import contextmanager
import os
from pathlib import Path
import shutil
import tempfile
from typing import Iterator

from .errors import UserError

__all__ = ['make_folder', 'new_folder', 'write_atomic']


def _why(err: OSError) -> str:
    return err.strerror or type(err).__name__


def make_folder(path: str | Path) -> Path:
    """Make the folder ``path`` and its parents (if missing); one line when it cannot be."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f'cannot make the folder {path}: {_why(err)}') from None
    return path


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """
    Replace ``path`` by ``data`` (text as UTF-8) in one step.

    :raises UserError: one line, when it cannot be written; ``path`` is then as it was.
    """
    path = Path(path)
    raw = data.encode('utf-8') if isinstance(data, str) else data
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.partial', dir=path.parent)
        with os.fdopen(fd, 'wb') as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        if path.exists():
            shutil.copymode(path, tmp)
        else:
            os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise UserError(f'cannot write {path}: {_why(err)}; it is as it was') from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def new_folder(path: str | Path) -> Iterator[Path]:
    """
    Yield where to make the folder ``path`` (same name, in a temporary folder beside it).

    The caller makes the yielded folder and fills it; on success it is renamed to
    ``path``. On any exception (a signal included) everything is removed and ``path``
    is not created.

    :raises UserError: one line, when ``path`` exists or the folder cannot be made.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f'.{path.name}.', suffix='.partial',
                                     dir=path.parent))
    except OSError as err:
        raise UserError(f'cannot make {path}: {_why(err)}') from None
    try:
        yield work / path.name
        if path.exists() or path.is_symlink():
            raise UserError(f'{path}: exists already (made while this ran); nothing written')
        os.rename(work / path.name, path)
    except OSError as err:
        raise UserError(f'cannot make {path}: {_why(err)}') from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
