"""
Start-up and shutdown shared by every node's ``main``.

rclpy's own signal handler shuts the context down before ``finally`` runs,
which would make the pursuer's last zero command impossible. So SIGINT and
SIGTERM raise KeyboardInterrupt in Python instead, a steady-clock wake-up
timer makes the executor return to Python at least every 0.1 s (also when the
simulated clock is stopped), and each node gets an ``on_exit`` hook that runs
before it is destroyed.
"""

from __future__ import annotations

import signal
import sys
from typing import Any, Callable, Sequence

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..core.errors import UserError

__all__ = ['run_nodes', 'WAKE_PERIOD']

WAKE_PERIOD = 0.1  # [s] of steady time between guaranteed returns to Python


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None,
              until: Callable[[], bool] | None = None,
              before_exit: Callable[[], None] | None = None) -> int:
    """
    Create nodes, spin them on one executor until a signal (or ``until()``), shut down.

    :param factories: callables that build the nodes (after ``rclpy.init``).
    :param args: command-line arguments for rclpy (``--ros-args ...``).
    :param until: optional predicate; spinning stops once it returns True.
    :param before_exit: optional callable run after spinning, before the nodes go.
    :return: process exit code: 0, or 2 when a node refused its start-up parameters.
    """
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    executor = SingleThreadedExecutor()
    code = 0
    try:
        for factory in factories:
            nodes.append(factory())
        for node in nodes:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            node.create_timer(WAKE_PERIOD, lambda: None, clock=steady)
            executor.add_node(node)
        if until is None:
            executor.spin()
        else:
            while not until():
                executor.spin_once(timeout_sec=WAKE_PERIOD)
            for _ in range(20):  # deliver what is still in flight (last commands, logs)
                executor.spin_once(timeout_sec=0.01)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (UserError, ParameterException) as err:
        print(f'{sys.argv[0].rsplit("/", 1)[-1]}: error: {err}', file=sys.stderr)
        code = 2
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if before_exit is not None and code == 0:
            before_exit()
        for node in reversed(nodes):
            on_exit = getattr(node, 'on_exit', None)
            if on_exit is not None:
                on_exit()
            executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
