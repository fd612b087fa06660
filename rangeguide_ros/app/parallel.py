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
Where a sweep's independent runs execute: this process, worker processes, or a Dask cluster.

:class:`Runner` maps a top-level function over a batch of items and returns the
results in the batch's order, so a sweep's result does not depend on where it
ran. ``workers`` > 1 uses a :class:`concurrent.futures.ProcessPoolExecutor`;
``scheduler`` (an address such as ``tcp://host:8786``) uses a
``dask.distributed`` client, imported only then. Each finished run advances an
optional :class:`~rangeguide_ros.app.progress.Progress`. The worker processes start
with the first batch, at most as many as it has runs and four per core (a note
on standard error says so when that is fewer than asked). Ctrl-C cancels what has not
started and raises :class:`Interrupted` (a :class:`KeyboardInterrupt`) carrying
the results that finished, so the caller keeps what it has.
"""

from __future__ import annotations

from concurrent.futures import as_completed, ProcessPoolExecutor
import functools
import os
import signal
import sys
from typing import Any, Callable, Sequence

from .progress import Progress
from ..core.errors import UserError

__all__ = ['CONNECT_TIMEOUT', 'Interrupted', 'Runner', 'add_arguments']

CONNECT_TIMEOUT = 10.0      # [s] to reach a Dask scheduler


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during :meth:`Runner.run`: ``results`` holds what finished (None: not run)."""

    def __init__(self, results: list[Any]) -> None:
        """Keep the finished results."""
        super().__init__()
        self.results = results


class Runner:
    """
    Run batches of independent calls; results in input order.

    :param workers: processes on this machine (1: this process).
    :param scheduler: address of a Dask distributed scheduler (overrides ``workers``).
    """

    def __init__(self, workers: int = 1, scheduler: str | None = None) -> None:
        """Start the pool or connect to the scheduler."""
        if workers < 1:
            raise UserError(f'--workers must be >= 1, got {workers}')
        self.workers, self.scheduler = workers, scheduler
        self._pool: ProcessPoolExecutor | None = None
        self._client: Any = None
        if scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise UserError('--scheduler needs dask.distributed: pip install '
                                'distributed') from None
            try:
                self._client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as err:
                raise UserError(f'cannot reach the Dask scheduler at {scheduler}: '
                                f'{err}') from None
            except (ValueError, TypeError) as err:      # a malformed address
                raise UserError(f'--scheduler {scheduler!r}: not a scheduler address '
                                f'(e.g. tcp://host:8786): {err}') from None

    def _start_pool(self, runs: int) -> None:
        """Start the worker processes: as asked, but no more than the runs and 4 per core."""
        if self._pool is not None or self.workers <= 1 or self._client is not None:
            return
        useful = max(1, min(self.workers, runs, 4 * (os.cpu_count() or 1)))
        if useful < self.workers:
            print(f'--workers {self.workers}: {useful} started (at most the {runs} runs and '
                  f'4 per core)', file=sys.stderr)
            self.workers = useful
        if useful > 1:
            self._pool = ProcessPoolExecutor(max_workers=useful, initializer=_ignore_sigint)

    def __enter__(self) -> 'Runner':
        """Use as a context manager: the pool or client closes at exit."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the pool or client."""
        self.close()

    @property
    def where(self) -> str:
        """Say where the runs execute."""
        if self._client is not None:
            return f'Dask scheduler {self.scheduler}'
        return f'{self.workers} worker processes' if self.workers > 1 else 'this process'

    def run(self, fn: Callable[..., Any], items: Sequence[Any], *args: Any,
            progress: Progress | None = None) -> list[Any]:
        """Return ``[fn(*args, item) for item in items]``, computed where configured."""
        call = functools.partial(fn, *args) if args else fn
        self._start_pool(len(items))
        if self._pool is None and self._client is None:
            out: list[Any] = []
            try:
                for item in items:
                    out.append(call(item))
                    if progress is not None:
                        progress.step()
            except KeyboardInterrupt:
                raise Interrupted(out + [None] * (len(items) - len(out))) from None
            return out
        if self._client is not None:
            futures = self._client.map(call, list(items), pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            from distributed import as_completed as dask_completed
            done_iter = dask_completed(futures)
        else:
            futures = [self._pool.submit(call, item) for item in items]
            index = {id(f): i for i, f in enumerate(futures)}
            done_iter = as_completed(futures)
        results: list[Any] = [None] * len(futures)
        try:
            for f in done_iter:
                key = f.key if self._client is not None else id(f)
                results[index[key]] = f.result()
                if progress is not None:
                    progress.step()
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            raise Interrupted(results) from None
        return results

    def close(self) -> None:
        """
        Shut the pool down (cancelling what has not started) or close the client.

        The runs in progress are waited for; a second Ctrl-C while waiting ends the
        worker processes at once (and is raised on).
        """
        if self._pool is not None:
            pool, self._pool = self._pool, None
            try:
                pool.shutdown(wait=True, cancel_futures=True)
            except KeyboardInterrupt:
                for proc in list((getattr(pool, '_processes', None) or {}).values()):
                    proc.terminate()
                pool.shutdown(wait=False, cancel_futures=True)
                raise
        if self._client is not None:
            self._client.close()
            self._client = None


def _ignore_sigint() -> None:
    """Leave Ctrl-C to the parent: it cancels the pool and prints what it has."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def add_arguments(parser: Any) -> None:
    """Add ``--workers`` and ``--scheduler`` to a command-line parser."""
    parser.add_argument('--workers', type=int, default=1,
                        help='worker processes on this machine (default 1: this process)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='Dask distributed scheduler to run on, e.g. tcp://host:8786')
