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

Workers that die are not the end of a sweep: when a worker process dies (the
out-of-memory killer, a ``kill``), the pool is started again once for the runs
that had not finished, with a note; a second death, a Dask run that keeps killing
its workers, a cluster left without workers for :data:`WORKER_WAIT` seconds, or a
scheduler that goes away raise :class:`WorkersLost` (an :class:`Interrupted`)
after one line on standard error, so the caller keeps what finished, as after
Ctrl-C.
"""

from __future__ import annotations

from concurrent.futures import as_completed, CancelledError, ProcessPoolExecutor
from concurrent.futures import process as process_module
from concurrent.futures.process import BrokenProcessPool
import contextlib
import functools
import math
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Sequence

from .progress import Progress
from ..core.errors import UserError

__all__ = ['CONNECT_TIMEOUT', 'Interrupted', 'Runner', 'WORKER_WAIT', 'WorkersLost',
           'add_arguments']

CONNECT_TIMEOUT = 10.0      # [s] to reach a Dask scheduler
WORKER_WAIT = 60.0          # [s] a Dask cluster may have no workers before the runs stop
POLL = 1.0                  # [s] between looks at a Dask cluster's workers
END_WAIT = 10.0             # [s] for the pool's manager thread after its workers are ended
STOPS = {signal.SIGINT, signal.SIGTERM}     # what the pool's threads and workers block


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during :meth:`Runner.run`: ``results`` holds what finished (None: not run)."""

    def __init__(self, results: list[Any]) -> None:
        """Keep the finished results."""
        super().__init__()
        self.results = results


class WorkersLost(Interrupted):
    """The runs cannot go on where they were sent: ``results`` holds what finished."""

    def __init__(self, results: list[Any], reason: str) -> None:
        """Keep the finished results and say why the rest did not run."""
        super().__init__(results)
        self.reason = reason

    def __str__(self) -> str:
        """Return the reason, with how many runs finished."""
        done = sum(r is not None for r in self.results)
        return f'{self.reason}; stopping with the {done} of {len(self.results)} runs that finished'


def _connect(client: Callable[..., Any], scheduler: str) -> Any:
    """
    Connect to a Dask scheduler within :data:`CONNECT_TIMEOUT` (and a grace of 5 s).

    Dask's own timeout covers reaching the address, not a listener that accepts and
    never answers: the connection is made in a daemon thread and given up on.
    """
    done: list[Any] = []
    failed: list[BaseException] = []

    def attempt() -> None:
        try:
            done.append(client(scheduler, timeout=CONNECT_TIMEOUT))
        except BaseException as err:  # noqa: B902 - handed to the caller
            failed.append(err)
    thread = threading.Thread(target=attempt, name='dask-connect', daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT + 5.0)
    if failed:
        raise failed[0]
    if not done:
        raise TimeoutError(f'no answer within {CONNECT_TIMEOUT + 5.0:.0f} s (is it a Dask '
                           'scheduler?)')
    return done[0]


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
        self._sigint: Any = None        # the Ctrl-C handler to put back after a first Ctrl-C
        self._sigterm: Any = None       # and the SIGTERM one (run_cli's)
        self._silenced: threading.Thread | None = None      # the ended pool's manager
        if scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise UserError('--scheduler needs dask.distributed: pip install '
                                'distributed') from None
            try:
                self._client = _connect(Client, scheduler)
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
            self._pool = ProcessPoolExecutor(max_workers=useful,
                                             initializer=_leave_stops_to_parent)

    def _submit(self, call: Callable[[Any], Any], item: Any) -> Any:
        """
        Submit one run, the pool's threads and processes started with the stops blocked.

        A thread inherits the signal mask of the thread that starts it: with Ctrl-C
        blocked in the pool's manager and queue threads the kernel gives every Ctrl-C
        to the main thread, so a wait of the main thread (``shutdown``'s join) is
        interrupted and the handler runs. A Ctrl-C taken by a pool thread set Python's
        flag but left the main thread asleep in that join: a second Ctrl-C did nothing
        about 1 time in 8 beside load. SIGTERM, a stop too (:func:`~.cli.run_cli`), is
        blocked with it.
        """
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, STOPS)
        try:
            return self._pool.submit(call, item)
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)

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
            progress: Progress | None = None,
            weights: Sequence[int] | None = None) -> list[Any]:
        """
        Return ``[fn(*args, item) for item in items]``, computed where configured.

        ``progress`` is stepped as each item ends, by its ``weights`` entry (1 each
        by default: a batch of runs counts its runs).
        """
        call = functools.partial(fn, *args) if args else fn
        self._start_pool(len(items))
        tick = None if progress is None else functools.partial(_tick, progress, weights)
        if self._pool is None and self._client is None:
            out: list[Any] = []
            try:
                for i, item in enumerate(items):
                    out.append(call(item))
                    if tick is not None:
                        tick(i)
            except KeyboardInterrupt:
                raise Interrupted(out + [None] * (len(items) - len(out))) from None
            return out
        results: list[Any] = [None] * len(items)
        try:
            if self._client is not None:
                self._run_dask(call, items, results, tick)
            else:
                self._run_pool(call, items, results, tick)
        except WorkersLost as lost:
            print(f'{lost}', file=sys.stderr)
            raise
        return results

    def chunk_size(self, n: int, most: int = 1000) -> int:
        """Return the items of one chunk of :meth:`run_batched`: a chunk a worker, <= ``most``."""
        return max(1, min(most, math.ceil(n / max(self.workers, 1))))

    def run_batched(self, fn: Callable[..., list[Any]], items: Sequence[Any], *args: Any,
                    progress: Progress | None = None, most: int = 1000) -> list[Any]:
        """
        Return ``fn(*args, chunk)`` over chunks of ``items``, joined: one result an item.

        ``fn`` takes a list of items and returns a list as long (a batch of runs
        advanced together); the items are cut into one chunk a worker (at most
        ``most`` each), so the workers split batches, not single runs. On Ctrl-C the
        :class:`Interrupted` holds one entry an item (None for those not finished).
        """
        size = self.chunk_size(len(items), most)
        chunks = [list(items[i:i + size]) for i in range(0, len(items), size)]
        try:
            parts = self.run(fn, chunks, *args, progress=progress,
                             weights=[len(c) for c in chunks])
        except Interrupted as stop:
            flat = [r for part, c in zip(stop.results, chunks)
                    for r in (part if part is not None else [None] * len(c))]
            if isinstance(stop, WorkersLost):
                raise WorkersLost(flat, stop.reason) from None
            raise Interrupted(flat) from None
        return [r for part in parts for r in part]

    def _run_pool(self, call: Callable[[Any], Any], items: Sequence[Any], results: list[Any],
                  tick: Callable[[int], None] | None) -> None:
        """
        Run on the worker processes; start them again once if one dies.

        A stop is an :class:`Interrupted` holding what finished wherever it lands, also
        while a dead pool is replaced: a ``kill`` of the tool's process group ends the
        workers and the tool at once, and the broken pool is often seen first.
        """
        todo = list(range(len(items)))
        for attempt in (1, 2):
            futures: dict[Any, int] = {}
            try:
                try:
                    for i in todo:      # a pool whose worker died while idle refuses here
                        futures[self._submit(call, items[i])] = i
                    for f in as_completed(futures):
                        results[futures[f]] = f.result()
                        todo.remove(futures[f])
                        if tick is not None:
                            tick(futures[f])
                    return
                except BrokenProcessPool:
                    self._replace_pool(results, len(todo), attempt)
            except Interrupted:
                raise                   # WorkersLost: said once, by run()
            except KeyboardInterrupt:
                self._arm_second_interrupt()
                self._quiet_pool()
                for f in futures:
                    f.cancel()
                raise Interrupted(results) from None

    def _quiet_pool(self) -> None:
        """
        After a stop: the pool's manager errors unprinted, its queue not waited for at exit.

        A stop sent to the whole process group (``pkill -f``, a terminal, systemd) kills
        the workers too. CPython 3.11's manager thread then marks the runs failed, meets
        one already cancelled here and dies of it (``InvalidStateError``) before it
        closes its queue, whose feeder thread stays blocked on a pipe nobody reads: the
        interpreter waited for it at exit for ever. The runs still queued are not
        wanted after a stop.
        """
        pool = self._pool
        if pool is None:
            return
        manager = getattr(pool, '_executor_manager_thread', None)
        if manager is not None and manager is not self._silenced:
            _silence(manager)
            self._silenced = manager
        queue = getattr(pool, '_call_queue', None)
        if queue is not None:
            queue.cancel_join_thread()

    def _replace_pool(self, results: list[Any], left: int, attempt: int) -> None:
        """Shut the broken pool down; start another on the first death, else give up."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        if attempt == 2:
            raise WorkersLost(results, 'a worker process died again (killed? out of '
                              'memory?)') from None
        print(f'a worker process died (killed? out of memory?): starting '
              f'{self.workers} again for the {left} runs left', file=sys.stderr)
        self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                         initializer=_leave_stops_to_parent)

    def _run_dask(self, call: Callable[[Any], Any], items: Sequence[Any], results: list[Any],
                  tick: Callable[[int], None] | None) -> None:
        """Run on the Dask cluster; stop when it has had no workers for WORKER_WAIT s."""
        from distributed import KilledWorker, wait
        futures = self._client.map(call, list(items), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        pending, alone_since = set(futures), None
        try:
            while pending:
                try:
                    done = wait(list(pending), timeout=POLL, return_when='FIRST_COMPLETED').done
                except TimeoutError:
                    done = set()
                taken = 0
                for f in done:
                    # a run lost with its worker can be among the done, and a finished
                    # run's result can be lost with the worker that holds it: result()
                    # then waits for ever (seen with the cluster scaled to no workers).
                    # A failed or cancelled run raises at once; a finished one is fetched
                    # with a time limit, else it stays pending (the scheduler runs it
                    # again, or the no-workers rule ends the sweep)
                    if f.status not in ('finished', 'error', 'cancelled'):
                        continue
                    try:
                        results[index[f.key]] = f.result(
                            timeout=POLL if f.status == 'finished' else None)
                    except TimeoutError:
                        continue
                    pending.discard(f)
                    taken += 1
                    if tick is not None:
                        tick(index[f.key])
                if done and not taken:
                    time.sleep(POLL)                # wait() returns at once for those
                if taken or not pending:
                    alone_since = None
                    continue
                if self._client.nthreads():
                    alone_since = None
                elif alone_since is None:
                    alone_since = time.monotonic()
                elif time.monotonic() - alone_since >= WORKER_WAIT:
                    raise WorkersLost(results, f'the Dask scheduler {self.scheduler} has had '
                                      f'no workers for {WORKER_WAIT:g} s')
        except WorkersLost:
            self._client.cancel(futures)
            raise
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            raise Interrupted(results) from None
        except KilledWorker as err:
            self._client.cancel(futures)
            first = str(err).split('. ')[0]
            raise WorkersLost(results, f'a run kept killing the Dask workers ({first})') from None
        except (CancelledError, OSError) as err:
            raise WorkersLost(results, f'lost the Dask scheduler {self.scheduler} '
                              f'({type(err).__name__})') from None

    def close(self) -> None:
        """
        Shut the pool down (cancelling what has not started) or close the client.

        The runs in progress are waited for; a second Ctrl-C while waiting ends the
        worker processes at once (and is raised on).
        """
        try:
            if self._pool is not None:
                pool = self._pool
                try:
                    pool.shutdown(wait=True, cancel_futures=True)
                except KeyboardInterrupt:
                    self._end_workers()
                    raise
                finally:
                    self._pool = None
            if self._client is not None:
                self._client.close()
                self._client = None
        finally:
            if self._sigint is not None:
                signal.signal(signal.SIGINT, self._sigint)
                self._sigint = None
            if self._sigterm is not None:
                signal.signal(signal.SIGTERM, self._sigterm)
                self._sigterm = None

    def _arm_second_interrupt(self) -> None:
        """
        After a first stop, make the next one end the worker processes at once.

        The handler does it wherever the next Ctrl-C (or SIGTERM, when
        :func:`~.cli.run_cli` takes it) lands, not only inside :meth:`close`, so
        the interpreter never waits at exit for runs in progress.
        """
        if self._sigint is not None:
            return

        def end_now(signum: int, frame: Any) -> None:
            self._end_workers(shutdown=False)   # the pool's own lock may be held here
            raise KeyboardInterrupt

        try:
            self._sigint = signal.signal(signal.SIGINT, end_now)
            if callable(signal.getsignal(signal.SIGTERM)):      # a stop, not the default
                self._sigterm = signal.signal(signal.SIGTERM, end_now)
        except ValueError:              # not the main thread: close() still handles it
            self._sigint = None

    def _end_workers(self, shutdown: bool = True) -> None:
        """
        Terminate the worker processes (and shut the pool down without waiting for runs).

        The pool's manager thread then tears the broken pool down, and in CPython 3.11
        that races its queue's feeder thread now and then (both close one pipe: "Bad
        file descriptor", 8 in 800 second stops beside load): its errors about the pool
        ended here are not printed (:func:`_silence`). With ``shutdown`` that thread is
        waited for (at most :data:`END_WAIT` s; it ends as soon as it sees its workers
        gone), so the interpreter does not exit under it.
        """
        pool = self._pool
        if pool is None:
            return
        manager = getattr(pool, '_executor_manager_thread', None)
        self._quiet_pool()
        for proc in list((getattr(pool, '_processes', None) or {}).values()):
            proc.terminate()
        if shutdown:
            pool.shutdown(wait=False, cancel_futures=True)
            if manager is not None:
                deadline = time.monotonic() + END_WAIT
                while manager.is_alive() and time.monotonic() < deadline:
                    with contextlib.suppress(KeyboardInterrupt):    # a third stop: still ending
                        manager.join(max(0.0, deadline - time.monotonic()))
                # the interpreter's exit hook wakes every pool's manager through a pipe,
                # unlocked: for a pool ended here it met a closed pipe now and then
                # ("Bad file descriptor" at exit, 6 in 400 second stops): not this one
                with contextlib.suppress(AttributeError, KeyError, TypeError):
                    del process_module._threads_wakeups[manager]


def _tick(progress: Progress, weights: Sequence[int] | None, i: int) -> None:
    """Count item i as done: its weight (a batch: its runs), else one."""
    progress.step(1 if weights is None else weights[i])


def _silence(thread: threading.Thread) -> None:
    """Leave uncaught errors of ``thread`` (a pool's manager, its workers ended) unprinted."""
    previous = threading.excepthook

    def hook(args: Any) -> None:
        if args.thread is not thread:
            previous(args)
    threading.excepthook = hook


def _leave_stops_to_parent() -> None:
    """
    Leave the stops to the parent: it cancels the pool and prints what it has.

    A worker ignores Ctrl-C and takes SIGTERM at its default (the parent ends it with
    one); both were blocked when it started (:meth:`Runner._submit`).
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)      # not run_cli's handler, inherited
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOPS)


def add_arguments(parser: Any) -> None:
    """Add ``--workers`` and ``--scheduler`` to a command-line parser."""
    parser.add_argument('--workers', type=int, default=1,
                        help='worker processes on this machine (default 1: this process)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='Dask distributed scheduler to run on, e.g. tcp://host:8786')
