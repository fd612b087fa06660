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
``layout``: the Foxglove / Lichtblick layouts, for a simulation's bag or a robot's.

The two shipped files are generated here (``make docs``; ``test/test_docs.py``
fails when they differ from :func:`render`): ``foxglove/layout.json`` for the
simulation's bags (the 3D panel draws both robots' poses at the step rate and
the d0 circle; plots of the true d, d - d0 and d' beside the pursuer's beliefs)
and ``foxglove/robot_layout.json`` for a robot's own bag (no truth, no target
pose: the measured and believed range, d'_hat with its sigma, the command).

``layout --robot --namespace robot1 --out-file robot1.json`` writes the robot
layout for a pursuer run under a namespace (every topic under ``/robot1``);
without ``--out-file`` it prints the layout. Exit 0; 2 for a bad flag (one line).
"""

from __future__ import annotations

import json
from pathlib import Path
import sys
from typing import Any, Sequence

from ..app.cli import output_file_problem, Parser, run_cli
from ..core.errors import UserError
from ..core.files import write_atomic

__all__ = ['main', 'render', 'robot_layout', 'simulation_layout']

Series = tuple[str, str, str]      # (topic without its namespace, field path, label)


def _plot(title: str, series: Sequence[Series], ns: str,
          limits: tuple[float, float] | None = None) -> dict[str, Any]:
    config: dict[str, Any] = {
        'paths': [{'value': f'{ns}{topic}.{path}', 'enabled': True,
                   'timestampMethod': 'headerStamp', 'label': label}
                  for topic, path, label in series]}
    if limits is not None:
        config['minYValue'], config['maxYValue'] = limits
    # Foxglove reads a panel's title from foxglovePanelTitle, Lichtblick from its own key
    config.update(showLegend=True, isSynced=True, foxglovePanelTitle=title,
                  lichtblickPanelTitle=title)
    return config


def _scene(title: str) -> dict[str, Any]:
    """Return the 3D panel: both robots' poses (arrows) and the markers, seen from above."""
    grid = {'visible': True, 'frameLocked': True, 'label': 'Grid', 'instanceId': 'grid',
            'layerId': 'foxglove.Grid', 'size': 40, 'divisions': 40, 'lineWidth': 1,
            'color': '#248eff', 'position': [0, 0, 0], 'rotation': [0, 0, 0]}
    camera = {'distance': 30, 'perspective': False, 'phi': 0, 'thetaOffset': 90,
              'target': [-6, 0, 0], 'targetOffset': [0, 0, 0], 'fovy': 45, 'near': 0.5,
              'far': 5000}
    pose = {'visible': True, 'type': 'arrow', 'arrowScale': [0.6, 0.15, 0.15]}
    topics = {'/markers': {'visible': True},
              '/pursuer/pose': {**pose, 'color': '#1a4dffff'},
              '/target/pose': {**pose, 'color': '#ff3319ff'}}
    return {'followTf': 'world', 'followMode': 'follow-none', 'scene': {'enableStats': False},
            'cameraState': camera, 'topics': topics, 'layers': {'grid': grid},
            'foxglovePanelTitle': title, 'lichtblickPanelTitle': title}


def _document(panels: dict[str, dict[str, Any]], tree: dict[str, Any]) -> dict[str, Any]:
    return {'configById': panels, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1}, 'layout': tree}


def _column(first: Any, second: Any) -> dict[str, Any]:
    return {'direction': 'column', 'first': first, 'second': second}


def simulation_layout() -> dict[str, Any]:
    """Return the layout of a simulation's bag (truth, both robots, the beliefs)."""
    panels = {
        '3D!scene': _scene('world: both robots (arrows, at the step rate) and the d0 circle'),
        'Plot!range': _plot('range: true d, measured, believed',
                            [('/truth', 'vector.x', 'd (truth)'),
                             ('/range', 'range', 'measured'),
                             ('/guidance/state', 'vector.x', 'd_hat')], ''),
        'Plot!error': _plot('d - d0 (the band: +-0.05 m ideal, +-0.10 m noisy)',
                            [('/truth', 'vector.z', 'd - d0')], '', (-0.2, 0.2)),
        'Plot!rate': _plot("range rate: d'_hat against the true d'",
                           [('/truth', 'vector.y', "d' (truth)"),
                            ('/guidance/state', 'vector.y', "d'_hat")], ''),
        'Plot!command': _plot('turn-rate command u',
                              [('/guidance/command', 'twist.angular.z', 'u [rad/s]')], ''),
    }
    tree = {'direction': 'row', 'first': '3D!scene',
            'second': _column(_column('Plot!range', 'Plot!error'),
                              _column('Plot!rate', 'Plot!command')),
            'splitPercentage': 45}
    return _document(panels, tree)


def robot_layout(namespace: str = '') -> dict[str, Any]:
    """Return the layout of a robot's own bag: the pursuer's topics under ``namespace``."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    panels = {
        'Plot!range': _plot(f'{ns or "/"}: range measured and believed',
                            [('/range', 'range', 'measured'),
                             ('/guidance/state', 'vector.x', 'd_hat')], ns),
        'Plot!rate': _plot("range rate d'_hat and its sigma",
                           [('/guidance/state', 'vector.y', "d'_hat"),
                            ('/guidance/state', 'vector.z', 'sigma')], ns),
        'Plot!command': _plot('turn-rate command u',
                              [('/guidance/command', 'twist.angular.z', 'u [rad/s]')], ns),
    }
    return _document(panels, _column('Plot!range', _column('Plot!rate', 'Plot!command')))


def render(layout: dict[str, Any]) -> str:
    """Return a layout as the JSON text the shipped files hold."""
    return json.dumps(layout, indent=2) + '\n'


def _namespace(text: str) -> str:
    parts = text.strip('/').split('/') if text.strip('/') else []
    if any(not p or not (p[0].isalpha() or p[0] == '_')
           or not all(c.isalnum() or c == '_' for c in p) for p in parts):
        raise UserError(f'--namespace {text!r}: not a ROS namespace (letters, digits, _ and /)')
    return '/'.join(parts)


def main(argv: Sequence[str] | None = None) -> int:
    """Print or write a layout (``--robot``: a robot's bag; ``--out-file``: write it)."""
    parser = Parser(prog='layout', description='Write a Foxglove / Lichtblick layout.')
    parser.add_argument('--robot', action='store_true',
                        help="a robot's own bag (no truth) instead of a simulation's")
    parser.add_argument('--namespace', default='', metavar='NS',
                        help="the robot's namespace (its topics under /NS); with --robot")
    parser.add_argument('--out-file', type=Path, metavar='FILE',
                        help='write the layout to this file (default: print it)')
    args = parser.parse_args(argv)

    def body() -> int:
        if args.namespace and not args.robot:
            raise UserError('--namespace: only with --robot (the simulation is not namespaced)')
        layout = robot_layout(_namespace(args.namespace)) if args.robot else simulation_layout()
        if args.out_file is None:
            sys.stdout.write(render(layout))
            return 0
        problem = output_file_problem('--out-file', args.out_file)
        if problem:
            raise UserError(problem)
        write_atomic(args.out_file, render(layout).encode())
        print(f'written: {args.out_file}')
        return 0

    return run_cli('layout', body)


if __name__ == '__main__':
    sys.exit(main())
