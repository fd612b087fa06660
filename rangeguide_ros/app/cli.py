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

"""Shared command-line plumbing: one-line errors, exit code 2 for unusable input."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import sys
import threading
from typing import Any, Callable, NoReturn, Sequence

from ..core.errors import UserError

__all__ = ['Parser', 'add_out_dir', 'output_dir_problem', 'output_file_problem', 'run_cli']


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print one line and exit 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')


def add_out_dir(parser: argparse.ArgumentParser, what: str, *, old: str = '--out',
                default: Path | None = None) -> None:
    """
    Add ``--out-dir DIR``: the folder a tool writes ``what`` into (``args.out``).

    The convention of every tool: a flag that names a file writes that file
    (``--write``, ``--figure``, ``--junit``, ``--metrics-json``), a flag that names a
    folder says so (``--out-dir``). ``old`` is the spelling it had, still taken.
    """
    parser.add_argument('--out-dir', dest='out', type=Path, default=default, metavar='DIR',
                        help=f'folder to write {what} into (made if missing)'
                        + (f'; default {default}' if default is not None else ''))
    parser.add_argument(old, dest='out', type=Path, default=default, help=argparse.SUPPRESS)


def output_file_problem(option: str, path: Path, inputs: Sequence[Path] = ()) -> str:
    """
    Return why ``path`` cannot take a file the tool writes at the end ('' when it can).

    Checked before the work starts, so a bad path costs one line, not the result; an
    output that is one of the tool's ``inputs`` (the same file by any name) is refused:
    writing it would replace the user's data.
    """
    folder = path.parent            # Path('x').parent is Path('.')
    for given in inputs:
        try:
            same = (os.path.samefile(path, given) if path.exists() and given.exists()
                    else path.resolve() == given.resolve())
        except (OSError, RuntimeError):      # RuntimeError: a symlink loop (Python < 3.13)
            same = False
        if same:
            return f'{option} {path}: is the input {given}; name another file'
    if path.is_dir():
        return f'{option} {path}: is a folder; name a file'
    if not folder.is_dir():
        return f'{option} {path}: the folder {folder} does not exist'
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        return f'{option} {path}: not writable'
    return ''


def output_dir_problem(option: str, path: Path) -> str:
    """Return why ``path`` cannot be (or be made) the folder a tool writes to ('' if it can)."""
    if path.exists() and not path.is_dir():
        return f'{option} {path}: exists and is not a folder'
    # the nearest part that exists (a relative path's last parent is '.'), made into folders
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        return f'{option} {path}: {existing} is not a folder'
    if not os.access(existing, os.W_OK):
        return f'{option} {path}: {existing} is not writable'
    return ''


def run_cli(prog: str, body: Callable[[], int]) -> int:
    """
    Run ``body``; turn a :class:`~rangeguide_ros.core.errors.UserError` into one line, exit 2.

    Only user mistakes (a bad file, value or path) take this path: any other
    exception is a bug and keeps its traceback. SIGTERM, left at its default, stops
    the tool as Ctrl-C does (a ``KeyboardInterrupt``): what finished is kept, and the
    exit code is 143 instead of 130. A tool started in the
    background by a shell ignores Ctrl-C; ``kill`` still stops it keeping its results.
    """
    terms: list[int] = []           # the SIGTERMs taken: a stop ends 143, not 130

    def terminate(signum: int, frame: Any) -> None:
        terms.append(signum)
        raise KeyboardInterrupt

    taken = (threading.current_thread() is threading.main_thread()
             and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
    if taken:
        signal.signal(signal.SIGTERM, terminate)
    try:
        code = body()
        return 143 if code == 130 and terms else code     # the tool took the stop itself
    except UserError as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 143 if terms else 130
    except BrokenPipeError:
        # the reader went away (``| head``): stop quietly, and keep Python from
        # complaining about the closed pipe when it flushes stdout at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if taken:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
