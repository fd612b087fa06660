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
Write ``docs/parameters.md`` from :mod:`rangeguide_ros.params.param_spec` (``make docs``).

The page is generated, never edited by hand: ``test/test_docs.py`` fails when
it differs from what :func:`render` gives for the current parameter tables.
"""

from __future__ import annotations

from pathlib import Path
import sys
from typing import Iterable, Sequence

from ..params.param_spec import NODE_PARAMS, ParamSpec

__all__ = ['main', 'render']

NODES = tuple(NODE_PARAMS.items())


def _range(spec: ParamSpec) -> str:
    if spec.choices:
        return ', '.join(f'`{c}`' for c in spec.choices)
    if spec.low is None and spec.high is None:
        return ''
    return f'[{spec.low:g}, {spec.high:g}]'


def _table(specs: Iterable[ParamSpec]) -> list[str]:
    rows = ['| name | default | unit | range / choices | meaning |', '|---|---|---|---|---|']
    for s in specs:
        default = s.default if not isinstance(s.default, list) else ', '.join(s.default)
        rows.append(f'| `{s.name}` | `{default}` | {s.unit} | {_range(s)} | '
                    f'{s.description} |')
    return rows


def render() -> str:
    """Return the Markdown page of every node's parameters."""
    lines = ['# Parameters', '',
             'Generated from `rangeguide_ros/params/param_spec.py` by `make docs`; do not edit.',
             'Dotted names are nested keys in a params file (`kalman.process_noise` is',
             '`kalman: {process_noise: ...}`). Ranges are declared in the ROS parameter',
             'descriptors, so rclpy refuses a value outside them; the offline tools refuse',
             'the same values with one line.', '']
    for name, specs in NODES:
        lines += [f'## {name}', '', *_table(specs), '']
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Write the page to the path given (default ``docs/parameters.md``)."""
    args = list(sys.argv[1:] if argv is None else argv)
    path = Path(args[0] if args else 'docs/parameters.md')
    path.write_text(render(), encoding='utf-8')
    print(f'written: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
