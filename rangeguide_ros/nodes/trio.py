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
``trio``: pursuer, target_sim and plant in one process on one executor.

For users without ``ros2 launch``: the same params file configures all three::

    trio [--record BAG] [--metrics-json FILE] --ros-args --params-file P -p use_sim_time:=true

In lockstep simulated time the process exits when the plant has simulated
its ``duration``, printing the closed-loop metrics (ground truth, by stamp)
and the real-time factor. ``--record`` adds a recorder node writing BAG.
"""

from __future__ import annotations

import json
from pathlib import Path
import sys
import time
from typing import Callable

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args

from .monitor import MonitorNode
from .plant import PlantNode
from .pursuer import PursuerNode
from .recorder import RecorderNode
from .runtime import preflight, run_nodes
from .target_sim import TargetSimNode
from ..app.cli import output_file_problem, Parser
from ..core.files import write_atomic

__all__ = ['main']

ODOM_REMAP = 'odom:=pursuer/wheel_odom'


def _report(nodes: dict[str, Node], wall: float, metrics_json: Path | None) -> None:
    plant, pursuer, monitor = nodes['plant'], nodes['pursuer'], nodes['monitor']
    m = monitor.metrics(pursuer.get_parameter('d0').value, band=0.05)
    log = plant.get_logger()
    if m is None:
        log.warning('no samples: nothing to report')
        return
    log.info(f'closed loop: settle(+-{m.band} m) = {m.settle_time:.2f} s, steady RMS = '
             f'{m.steady_rms:.4f} m, max = {m.steady_max:.4f} m (last {m.window:.0f} s), '
             f'mean |psi_dot| = {m.mean_abs_psi_dot:.4f} rad/s, '
             f'{m.switches_per_second:.1f} switches/s')
    if plant.lockstep:
        log.info(f'simulated {m.duration:.1f} s in {wall:.1f} s of wall time: '
                 f'real-time factor {m.duration / wall:.1f}')
    if metrics_json is not None:
        write_atomic(metrics_json, json.dumps(m.as_json_dict(), indent=2) + '\n')


def main(args: list[str] | None = None) -> int:
    """Run the three nodes (a monitor, optionally a recorder) together."""
    argv = sys.argv if args is None else args
    preflight(argv, 'trio')
    parser = Parser(prog='trio', description='pursuer + target_sim + plant in one process')
    parser.add_argument('--record', type=Path, help='also record to this bag directory')
    parser.add_argument('--topics', help='comma-separated topics to record (default: all)')
    parser.add_argument('--metrics-json', type=Path, help='write the final metrics here')
    options = parser.parse_args(remove_ros_args(argv)[1:])
    if options.metrics_json is not None and (
            problem := output_file_problem('--metrics-json', options.metrics_json)):
        parser.error(problem)
    if options.record is not None and (options.record.exists() or options.record.is_symlink()):
        parser.error(f'--record {options.record}: exists already; choose a new bag directory')
    nodes: dict[str, Node] = {}

    def make(name: str, cls: type, overrides: list[Parameter] | None = None,
             remaps: tuple[str, ...] = ()) -> Callable:
        def factory() -> Node:
            cli = ['--ros-args', *(a for r in remaps for a in ('-r', r))] if remaps else None
            nodes[name] = cls(parameter_overrides=overrides or [], cli_args=cli)
            return nodes[name]
        return factory

    # the pursuer's own odometry (ego_motion: odometry) is the plant's wheel odometry
    factories = [make('pursuer', PursuerNode, remaps=(ODOM_REMAP,)),
                 make('target_sim', TargetSimNode),
                 # the monitor pairs messages by stamp and never reads its clock: it need
                 # not receive /clock (one message fewer per simulated step)
                 make('monitor', MonitorNode, [Parameter('use_sim_time', value=False)])]
    plant_overrides = []
    if options.record is not None:
        overrides = [Parameter('path', value=str(options.record))]
        if options.topics:
            overrides.append(Parameter('topics', value=options.topics.split(',')))
        factories.append(make('recorder', RecorderNode, overrides))
        plant_overrides.append(Parameter('wait_for_recorder', value=True))
    factories.append(make('plant', PlantNode, plant_overrides))
    start = time.monotonic()  # wall time of the run, only for the real-time factor
    return run_nodes(
        factories, argv, until=lambda: 'plant' in nodes and nodes['plant'].finished,
        before_exit=lambda: _report(nodes, time.monotonic() - start, options.metrics_json)
        if 'plant' in nodes else None, own_args=True)
