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
Start-up and shutdown shared by every node's ``main``.

rclpy's own signal handler shuts the context down before ``finally`` runs,
which would make the pursuer's last zero command impossible. So SIGINT,
SIGTERM, SIGHUP (a closed terminal or SSH session) and SIGQUIT only *ask* the
loop to stop: the executor is spun in steps of at most 0.1 s of wall time (so
the request is seen also when the simulated clock is stopped), and each node
gets an ``on_exit`` hook that runs before it is destroyed. Nothing is raised
inside a callback, so a signal that lands while one runs prints no FATAL line
and no traceback; a second signal ends the loop at once (KeyboardInterrupt).

The executor is rclpy's ``EventsExecutor`` (event-driven, in C++: the
lockstep trio ran 2.65x faster on it than on the ``SingleThreadedExecutor``
in the committed ``make bench`` run, and each range message cost the pursuer
less CPU; the bench measures both). ``RANGEGUIDE_EXECUTOR=single`` selects the
``SingleThreadedExecutor`` instead.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import sys
from typing import Any, Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time
from rclpy.utilities import remove_ros_args

from ..core.errors import UserError
from ..params.param_spec import help_text
from ..params.params_file import closest, params_files_in, read_sections, section_node

__all__ = ['EXECUTORS', 'LockstepClock', 'fault_text', 'guard', 'make_executor', 'preflight',
           'run_nodes', 'WAKE_PERIOD', 'warn_unknown_parameters']

WAKE_PERIOD = 0.1  # [s] of wall time between guaranteed returns to Python
EXECUTORS: dict[str, Callable[[], Executor]] = {'events': EventsExecutor,
                                                'single': SingleThreadedExecutor}
EXECUTOR_VARIABLE = 'RANGEGUIDE_EXECUTOR'


def executor_name() -> str:
    """Return the executor ``RANGEGUIDE_EXECUTOR`` selects (``events`` unless set)."""
    name = os.environ.get(EXECUTOR_VARIABLE, '') or 'events'
    if name not in EXECUTORS:
        raise UserError(f'{EXECUTOR_VARIABLE}={name!r}: choose one of {", ".join(EXECUTORS)}')
    return name


def make_executor(name: str | None = None) -> Executor:
    """Create executor ``name`` (default: what ``RANGEGUIDE_EXECUTOR`` selects), after init."""
    return EXECUTORS[executor_name() if name is None else name]()


def fault_text(err: BaseException) -> str:
    """Return an exception's first line, at most 200 characters ('' if it has none)."""
    return str(err).splitlines()[0][:200] if str(err) else ''


def guard(name: str, callback: Callable[..., None],
          fault: Callable[[str, Exception], None]) -> Callable[..., None]:
    """
    Return ``callback`` made fail-safe: nothing it raises ends the node.

    An exception goes to ``fault(name, err)`` (the node's safe reaction: the pursuer
    stops the robot and counts it) and the next call runs as usual. Should the
    reaction itself raise, that is logged to stderr once more and dropped.
    """
    def call(*args: Any) -> None:
        try:
            callback(*args)
        except Exception as err:  # noqa: B902 - a callback must never end the node
            try:
                fault(name, err)
            except Exception as again:  # noqa: B902 - the reaction is best effort
                print(f'{name}: fault while handling a fault: {type(again).__name__}: '
                      f'{fault_text(again)}', file=sys.stderr)
    return call


class LockstepClock:
    """
    The ROS clock of a node that the lockstep steps (plant, target_sim): set, not heard.

    With ``use_sim_time`` rclpy subscribes every node to ``/clock``. The plant
    publishes that clock and target_sim steps on the plant's stamps, so for
    them each ``/clock`` message is one more delivery per step and nothing else.
    This drops that subscription and
    sets the node's clock to each step's time instead, so ``get_clock()``
    still tells the simulated time.
    """

    def __init__(self, node: Node) -> None:
        """Destroy the ``/clock`` subscription rclpy created for ``node``."""
        self._clock = node.get_clock()
        for sub in list(node.subscriptions):
            if sub.topic_name == '/clock':
                node.destroy_subscription(sub)

    def step_to(self, sec: int, nanosec: int) -> None:
        """Set the node's clock to the step's time (a stamp's fields)."""
        self._clock.set_ros_time_override(Time(seconds=sec, nanoseconds=nanosec,
                                               clock_type=ClockType.ROS_TIME))


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)


class _StopRequest:
    """The signal handler: the first signal asks the loop to stop, a second one interrupts."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum

    def install(self) -> None:
        for sig in STOP_SIGNALS:
            signal.signal(sig, self)

    @staticmethod
    def ignore() -> None:
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


Sections = list[tuple[str, dict[str, dict]]]


def preflight(argv: Sequence[str], prog: str) -> Sections:
    """
    Read the ``--params-file`` files of ``argv`` with limits, before rclpy does.

    :raises SystemExit: code 2 after one line on stderr, for a file rcl could not
        open or parse (or a hostile one), or ROS arguments rcl refuses.
    """
    try:
        sections = [(path, read_sections(path)) for path in params_files_in(argv)]
        remove_ros_args(list(argv))
    except UserError as err:
        print(f'{prog}: error: params file {err}', file=sys.stderr)
        raise SystemExit(2) from None
    except RCLError as err:
        print(f'{prog}: error: {str(err).splitlines()[0]}', file=sys.stderr)
        raise SystemExit(2) from None
    return sections


MAX_UNKNOWN_WARNINGS = 10   # names warned about one by one per section; the rest are counted


def warn_unknown_parameters(node: Node, sections: Sections) -> None:
    """
    Warn once per name a params file sets for ``node`` that ``node`` does not declare.

    rclpy ignores such names silently (a typo like ``gama: 0.4`` would leave the
    default running); this names the closest declared parameter instead.
    """
    known = set(node.list_parameters([], 0).names)
    for path, by_key in sections:
        for key, params in by_key.items():
            if section_node(key) != node.get_name():
                continue
            unknown = sorted(set(params) - known)
            for name in unknown[:MAX_UNKNOWN_WARNINGS]:
                node.get_logger().warning(
                    f'params file {path}: section {key!r}: {node.get_name()} has no parameter '
                    f'{name!r}{closest(name, known)} (ignored)')
            if len(unknown) > MAX_UNKNOWN_WARNINGS:
                node.get_logger().warning(
                    f'params file {path}: section {key!r}: {len(unknown)} names '
                    f'{node.get_name()} has no parameter for, the first '
                    f'{MAX_UNKNOWN_WARNINGS} named above (all ignored)')


def _report(before_exit: Callable[[], None], prog: str) -> int:
    """Run the exit report; a failure is one line and exit 1, and the nodes still close."""
    try:
        before_exit()
    except Exception as err:  # noqa: B902 - the bag's metadata must still be written
        print(f'{prog}: error: the exit report failed ({fault_text(err)}); the nodes close '
              'anyway', file=sys.stderr)
        return 1
    return 0


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None,
              until: Callable[[], bool] | None = None,
              before_exit: Callable[[], None] | None = None, *, own_args: bool = False) -> int:
    """
    Create nodes, spin them on one executor until a signal (or ``until()``), shut down.

    Params files given with ``--params-file`` are read first (with limits): an
    unreadable or malformed one ends the process with one line and exit code 2
    before rclpy sees it; names a node does not declare are warned about.

    :param factories: callables that build the nodes (after ``rclpy.init``).
    :param args: command-line arguments (default ``sys.argv``), ROS ones after ``--ros-args``.
    :param until: optional predicate; spinning stops once it returns True.
    :param before_exit: optional callable run after spinning, before the nodes go.
    :param own_args: the caller parses the non-ROS arguments itself (else they are
        reported as ignored).
    :return: process exit code: 0, or 2 for unusable start-up input.
    """
    prog = Path(sys.argv[0]).name
    argv = list(sys.argv if args is None else args)
    if not own_args and {'-h', '--help'} & set(argv[1:argv.index('--ros-args')]
                                               if '--ros-args' in argv else argv[1:]):
        summary = (getattr(factories[0], '__doc__', None) or prog).strip().splitlines()[0]
        print(help_text(prog, summary))        # and nothing else: no node, no file
        return 0
    stop = _StopRequest()
    stop.install()          # before the params files are read: a stop there is no traceback
    try:
        sections = preflight(argv, prog)
    except SystemExit as done:
        return int(done.code)
    except KeyboardInterrupt:          # a second stop signal while the files were read
        return 0
    if stop.signal is not None:        # stopped while the files were read: nothing started
        return 0
    try:
        name = executor_name()
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except (RCLError, UserError) as err:
        print(f'{prog}: error: {str(err).splitlines()[0]}', file=sys.stderr)
        return 2
    nodes: list[Node] = []
    executor = make_executor(name)
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        for node in nodes:
            warn_unknown_parameters(node, sections)
        ignored = remove_ros_args(argv)[1:]
        if ignored and not own_args and nodes:
            nodes[0].get_logger().warning(
                f'ignoring argument(s) {" ".join(ignored)}: node settings go after --ros-args '
                f'(for example: {prog} --ros-args -p name:=value)')
        for node in nodes:
            executor.add_node(node)
        while stop.signal is None and (until is None or not until()):
            executor.spin_once(timeout_sec=WAKE_PERIOD)
        if stop.signal is None:
            for _ in range(20):  # deliver what is still in flight (last commands, logs)
                executor.spin_once(timeout_sec=0.01)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (UserError, ParameterException) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        code = 2
    finally:
        _StopRequest.ignore()
        if before_exit is not None and code == 0:
            code = _report(before_exit, prog)
        for node in reversed(nodes):
            on_exit = getattr(node, 'on_exit', None)
            if on_exit is not None:
                on_exit()
            code = max(code, getattr(node, 'exit_code', 0))   # a node that failed its job
            executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
