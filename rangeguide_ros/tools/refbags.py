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
Write the note and expected metrics beside a reference bag (used by ``make bags``).

``python -m rangeguide_ros.tools.refbags BAG PARAMS COMMAND`` writes
``BAG.json`` (params file, command, metrics) and ``BAG.md`` (the same for people).
"""

from __future__ import annotations

import json
from pathlib import Path
import sys
from typing import Sequence

from ..bag.run import read_run
from ..params.scenario import load_params_file, settling_band_of

__all__ = ['main', 'write_note']


def write_note(bag: Path, params: Path, command: str) -> dict:
    """Compute the bag's metrics and write ``BAG.json`` and ``BAG.md``; return the record."""
    p = load_params_file(params)
    d0 = p['pursuer']['d0']
    band = settling_band_of(p)     # as in the benchmarks
    m = read_run(bag).metrics(d0, band)
    size = sum(p.stat().st_size for p in bag.iterdir())
    record = {'bag': bag.name, 'params': str(params), 'command': command, 'd0': d0,
              'band': band, 'size_bytes': size, 'metrics': m.as_json_dict()}
    bag.with_suffix('.json').write_text(json.dumps(record, indent=2) + '\n')
    rows = '\n'.join(f'| {k} | {v:.6g} |' if isinstance(v, float) else f'| {k} | {v} |'
                     for k, v in m.as_json_dict().items())
    bag.with_suffix('.md').write_text(
        f'# {bag.name}\n\nRecorded from the live trio in lockstep simulated time with '
        f'`{params}`:\n\n    {command}\n\nSize: {size} bytes. Closed-loop metrics '
        f'(ground truth from the two odometry topics, d0 = {d0} m):\n\n'
        f'| metric | value |\n|---|---|\n{rows}\n')
    return record


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: BAG PARAMS COMMAND."""
    bag, params, command = (argv if argv is not None else sys.argv[1:])
    write_note(Path(bag), Path(params), command)
    return 0


if __name__ == '__main__':
    sys.exit(main())
