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
ROS 2 params files, read with limits, as sections of flat parameter names.

Shared by the offline tools (:func:`rangeguide_ros.params.scenario.load_params_file`
resolves the sections against the parameter tables) and by the nodes (which
warn about names they do not declare). A params file maps node names to
``ros__parameters``; ``/**`` applies to every node, ``/**/pursuer`` and
``/ns/pursuer`` to the node called ``pursuer``.
"""

from __future__ import annotations

import difflib
from pathlib import Path
import re
from typing import Any, Iterable, Mapping

from .param_spec import flatten
from .safeyaml import load_yaml_file, YamlError
from ..core.errors import UserError

__all__ = ['ParamsFileError', 'beside_params_file', 'check_ros_parameter', 'closest',
           'is_ros_parameter', 'lockstep_planned', 'lockstep_rate_problem', 'params_files_in',
           'read_sections',
           'section_node']

# The parameters rclpy itself declares on every node, beside a node's own.
_ROS_BOOL = ('use_sim_time', 'start_type_description_service')
_QOS = re.compile(r'qos_overrides\.(/[^.]*)\.(publisher|subscription)\.'
                  r'(history|depth|reliability|durability)$')
_QOS_VALUES = {'history': ('keep_last', 'keep_all', 'system_default'),
               'reliability': ('reliable', 'best_effort', 'system_default'),
               'durability': ('volatile', 'transient_local', 'system_default')}

MAX_ENTRIES = 10_000     # keys and list items of one params file, at most (safeyaml)


class ParamsFileError(UserError):
    """A params file that cannot be used; the message is one line for the user."""


def is_ros_parameter(name: str) -> bool:
    """Tell whether ``name`` is a parameter rclpy declares (sim time, QoS overrides)."""
    return name in _ROS_BOOL or _QOS.match(name) is not None


def check_ros_parameter(name: str, value: Any) -> None:
    """
    Refuse a value rclpy would refuse for one of its own parameters.

    :raises ParamsFileError: one line.
    """
    if name in _ROS_BOOL:
        if not isinstance(value, bool):
            raise ParamsFileError(f'{name} must be bool, got {value!r}')
        return
    match = _QOS.match(name)
    if match is None:       # pragma: no cover - called only for names _QOS matched
        raise ParamsFileError(f'{name} is not a QoS override')
    policy = match.group(3)
    if policy == 'depth':
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ParamsFileError(f'{name} must be an integer >= 0, got {value!r}')
    elif value not in _QOS_VALUES[policy]:
        raise ParamsFileError(f'{name} must be one of {", ".join(_QOS_VALUES[policy])}, '
                              f'got {value!r}')


def section_node(key: Any) -> str:
    """Return the node name a section key addresses (``**`` for every node)."""
    return str(key).rstrip('/').rsplit('/', 1)[-1] or '**'


def read_sections(path: str | Path) -> dict[str, dict[str, Any]]:
    """
    Read a params file: ``{section key: {flat name: value}}``, keys as written.

    :raises ParamsFileError: one line for an unreadable, malformed or hostile file.
    """
    path = Path(path)
    try:
        tree = load_yaml_file(path, max_entries=MAX_ENTRIES)
    except YamlError as err:
        raise ParamsFileError(str(err)) from None
    if not isinstance(tree, Mapping):
        raise ParamsFileError(f'{path}: expected a mapping of node names to ros__parameters')
    sections: dict[str, dict[str, Any]] = {}
    for key, body in tree.items():
        if not isinstance(body, Mapping) or not isinstance(body.get('ros__parameters'), Mapping):
            raise ParamsFileError(f'{path}: section {key!r} has no ros__parameters mapping')
        extra = sorted(str(k) for k in body if k != 'ros__parameters')
        if extra:
            raise ParamsFileError(f'{path}: section {key!r}: unexpected key(s) '
                                  f'{", ".join(extra)} beside ros__parameters')
        sections.setdefault(str(key), {}).update(flatten(body['ros__parameters']))
    return sections


def closest(name: str, known: Iterable[str]) -> str:
    """Return ``; did you mean X?`` for the closest known name, or ''."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f'; did you mean {match[0]!r}?' if match else ''


def beside_params_file(path: str, params_files: Iterable[str]) -> str:
    """
    Return a relative file name a params file gives, made relative to that file.

    A node does not know which of its ``--params-file`` files set a value: the
    first file whose folder holds ``path`` wins; an absolute ``path``, or one
    found in none of them, is returned as it is (the working directory).
    """
    if not path or Path(path).is_absolute():
        return path
    for f in params_files:
        candidate = Path(f).parent / path
        if candidate.exists():
            return str(candidate)
    return path


def params_files_in(args: Iterable[str]) -> list[str]:
    """Return the paths given with ``--params-file`` after ``--ros-args``."""
    args = list(args)
    files, ros = [], False
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            ros = True
        elif arg == '--':
            ros = False
        elif ros and arg == '--params-file' and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def lockstep_rate_problem(control_rate: float, use_sim_time: bool,
                          args: Iterable[str]) -> str:
    """
    Return why a pursuer with ``control_rate`` cannot run here ('' if it can).

    The lockstep plant (a ``plant`` section of a params file in ``args``, under
    ``use_sim_time``) steps the simulated clock only when each range is answered: a
    pursuer commanding at a fixed rate instead would hold it for ever.
    """
    if control_rate > 0.0 and use_sim_time and lockstep_planned(args):
        return ('control_rate > 0 in lockstep simulated time: the plant steps the clock on '
                'each answered range and the control timer waits for that clock; set '
                'control_rate: 0 for simulated time, or drop use_sim_time')
    return ''


def lockstep_planned(args: Iterable[str]) -> bool:
    """Tell whether a params file of ``args`` starts a lockstep plant (a ``plant`` section)."""
    for path in params_files_in(args):
        try:
            sections = read_sections(path)
        except ParamsFileError:
            continue              # said by the reader that refused it
        for key, params in sections.items():
            if section_node(key) == 'plant' and params.get('lockstep', True) is not False:
                return True
    return False
