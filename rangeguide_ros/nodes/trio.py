"""
``trio``: pursuer, target_sim and plant in one process on one executor.

For users without ``ros2 launch``: the same params file configures all three
(``--ros-args --params-file config/paper_maneuver.yaml -p use_sim_time:=true``).
In lockstep simulated time the process exits when the plant has simulated
its ``duration``.
"""

from __future__ import annotations

import time

from .monitor import MonitorNode
from .plant import PlantNode
from .pursuer import PursuerNode
from .runtime import run_nodes
from .target_sim import TargetSimNode

__all__ = ['main']


def _report(nodes: dict, wall: float) -> None:
    plant, pursuer, monitor = nodes['plant'], nodes['pursuer'], nodes['monitor']
    d0 = pursuer.get_parameter('d0').value
    m = monitor.metrics(d0, band=0.05)
    log = plant.get_logger()
    if m is None:
        log.warning('no samples: nothing to report')
        return
    simulated = m.duration
    log.info(f'closed loop: settle(+-{m.band} m) = {m.settle_time:.2f} s, steady RMS = '
             f'{m.steady_rms:.4f} m, max = {m.steady_max:.4f} m (last {m.window:.0f} s), '
             f'mean |psi_dot| = {m.mean_abs_psi_dot:.4f} rad/s, '
             f'{m.switches_per_second:.1f} switches/s')
    if plant.lockstep:
        log.info(f'simulated {simulated:.1f} s in {wall:.1f} s of wall time: '
                 f'real-time factor {simulated / wall:.1f}')


def main(args: list[str] | None = None) -> int:
    """Run the three nodes (and a monitor) together; report the metrics at the end."""
    nodes: dict = {}

    def make(cls: type, name: str):
        def factory():
            nodes[name] = cls()
            return nodes[name]
        return factory

    start = time.monotonic()  # wall time of the whole run, for the real-time factor only
    factories = [make(PursuerNode, 'pursuer'), make(TargetSimNode, 'target_sim'),
                 make(MonitorNode, 'monitor'), make(PlantNode, 'plant')]
    code = run_nodes(factories, args, until=lambda: 'plant' in nodes and nodes['plant'].finished,
                     before_exit=lambda: _report(nodes, time.monotonic() - start)
                     if len(nodes) == 4 else None)
    return code
