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
One searched or drawn run as a case: a params file and its target's command table.

``falsify`` writes its worst case this way and ``montecarlo --write-case`` a drawn
run; ``simulate CASE.yaml`` then repeats the run bit for bit (the target becomes
``scripted`` with the commands the run gave it, the start poses and the sensor seed
are the candidate's, everything else is the user's file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from ..core.analysis.falsify import Candidate, case_tables, scenario_of, SearchSpace
from ..core.errors import UserError
from ..core.files import make_folder, write_atomic
from ..core.world.simulator import simulate
from ..core.world.targets import TARGET_MODELS, write_script
from ..params.safeyaml import dump_yaml, load_yaml_file

__all__ = ['write_case']


def _section(tree: dict, node: str) -> dict:
    key = next((k for k in tree if str(k).rsplit('/', 1)[-1] == node), f'/**/{node}')
    return tree.setdefault(key, {}).setdefault('ros__parameters', {})


def write_case(params_path: Path | str, space: SearchSpace, c: Candidate, out: Path, stem: str,
               what: str, sections: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """
    Write candidate ``c`` of ``params_path`` as ``out/<stem>.yaml`` and its table ``.csv``.

    ``what`` says in the file's first line where the run came from. The target
    becomes ``scripted`` with the commands the run gave, its bounds the ones the
    pursuer declares; the start poses and the sensor seed are the candidate's.
    ``sections``: the nodes' parameters to write instead of the file's (a matrix
    case has no file; ``params_path`` then names it).
    """
    make_folder(out)
    run = simulate(scenario_of(space, c))
    table = out / f'{stem}.csv'
    write_script(table, *case_tables(run))
    if sections is not None:
        tree: Any = {f'/**/{node}': {'ros__parameters': dict(values)}
                     for node, values in sections.items()}
    else:
        tree = load_yaml_file(Path(params_path)) or {}
    if not isinstance(tree, dict):
        raise UserError(f'{params_path}: not a params file')
    sc = run.scenario
    target, plant = _section(tree, 'target_sim'), _section(tree, 'plant')
    for stale in [k for k in target if str(k).split('.')[0] in TARGET_MODELS]:
        del target[stale]          # the settings of the file's own target model
    lim = space.limits
    # the table beside the case, named relative to it: the pair moves as one
    target.update({'model': 'scripted', 'scripted': {'path': table.name},
                   'max_speed': lim.max_speed, 'max_turn_rate': lim.max_turn_rate,
                   'max_accel': lim.max_accel, 'initial_x': sc.target_start.x,
                   'initial_y': sc.target_start.y, 'initial_theta': sc.target_start.theta,
                   'initial_speed': sc.target_start.v})
    plant.update({'initial_x': sc.pursuer_start.x, 'initial_y': sc.pursuer_start.y,
                  'initial_theta': sc.pursuer_start.theta, 'seed': c.seed})
    path = out / f'{stem}.yaml'
    header = (f'# {what} for {params_path}: target {c.family} within the declared bounds,\n'
              f'# replayed from {table.name}. Run: simulate {path}\n')
    write_atomic(path, header + dump_yaml(tree, sort_keys=False))
    return path
