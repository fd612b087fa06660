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
``csv2bag``: a range log (CSV) as a rosbag2 bag of ``sensor_msgs/Range``.

The CSV has a header row naming its columns: ``t`` (the reading's stamp [s],
increasing; since any epoch: boot, 1970 or the log's start), ``range`` (the
reading [m]; a row with an empty or NaN range gives no message) and
optionally ``variance`` (the reading's variance [m^2], into ``Range.variance``;
0 when absent). Other columns are ignored. Each row becomes one message on
``--topic`` (``/range``), stamped and logged at ``t``, with the REP 117 limits
``--min-range`` and ``--max-range`` (the pursuer refuses readings whose limits
are missing) and ``--frame-id``. The bag (one MCAP file and ``metadata.yaml``)
is what ``recorder`` writes, so ``regress BAG --params P`` replays the log
through the pursuer step, and ``replay`` plays it to a live pursuer. Exit code
0; 2 for input it cannot use (one line).
"""

from __future__ import annotations

import math
from pathlib import Path
import sys
from typing import Sequence

import numpy as np

from ..app.cli import output_dir_problem, Parser, run_cli
from ..bag.storage import BagWriter, TYPESTORE
from ..core.errors import UserError
from ..core.files import new_folder
from ..core.tables import read_columns

MAX_STAMP = 2 ** 31 - 1     # [s] builtin_interfaces/Time.sec is an int32

RANGE_TYPE = 'sensor_msgs/msg/Range'
INFRARED = 1          # Range.INFRARED: REP 117 knows no radio ranging (as the plant sends)


def write_range_bag(bag: Path, t: np.ndarray, value: np.ndarray, variance: np.ndarray, *,
                    topic: str, frame_id: str, min_range: float, max_range: float) -> int:
    """Write the readings as a bag; return the messages written."""
    types = TYPESTORE.types
    written = 0
    with BagWriter(bag) as writer:
        writer.add_topic(topic, RANGE_TYPE)
        for ti, zi, vi in zip(t, value, variance):
            if math.isnan(zi):
                continue
            ns = int(round(ti * 1e9))
            stamp = types['builtin_interfaces/msg/Time'](sec=ns // 1_000_000_000,
                                                         nanosec=ns % 1_000_000_000)
            msg = types[RANGE_TYPE](
                header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id),
                radiation_type=INFRARED, field_of_view=2.0 * math.pi, min_range=min_range,
                max_range=max_range, range=float(zi), variance=float(vi))
            writer.write(topic, ns, TYPESTORE.serialize_cdr(msg, RANGE_TYPE))
            written += 1
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``csv2bag``."""
    parser = Parser(prog='csv2bag', description=__doc__.strip().splitlines()[0])
    parser.add_argument('csv', type=Path, help='CSV with columns t, range (optional: variance)')
    parser.add_argument('bag', type=Path, help='bag directory to create')
    parser.add_argument('--topic', default='/range', help='topic of the readings (/range)')
    parser.add_argument('--frame-id', default='uwb', help='Range.header.frame_id (uwb)')
    parser.add_argument('--min-range', type=float, default=0.05,
                        help='Range.min_range [m] (0.05)')
    parser.add_argument('--max-range', type=float, default=100.0,
                        help='Range.max_range [m] (100)')
    args = parser.parse_args(argv)
    if not (math.isfinite(args.min_range) and math.isfinite(args.max_range)
            and 0.0 <= args.min_range < args.max_range):
        parser.error(f'need 0 <= --min-range < --max-range, both finite, got '
                     f'{args.min_range} and {args.max_range}')
    if not args.topic.startswith('/') or ' ' in args.topic or args.topic.endswith('/'):
        parser.error(f'--topic must be an absolute topic name like /range, got {args.topic!r}')
    if args.bag.exists():
        parser.error(f'{args.bag}: exists already; choose a new bag directory')
    if problem := output_dir_problem('bag', args.bag):
        parser.error(problem)

    def body() -> int:
        data = read_columns(args.csv, ('t', 'range'), ('variance',))
        t, z = data['t'], data['range']
        variance = data.get('variance', np.zeros_like(t))
        if t.size == 0:
            raise UserError(f'{args.csv}: no rows')
        if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0.0) and t[0] >= 0.0):
            raise UserError(f'{args.csv}: column t must be finite, >= 0 and increasing')
        if t[-1] > MAX_STAMP:
            raise UserError(f'{args.csv}: column t reaches {t[-1]:.6g} s, beyond what a ROS '
                            f'stamp holds ({MAX_STAMP} s, the year 2038): milliseconds? '
                            'divide by 1000 (nanoseconds: by 1e9)')
        variance = np.where(np.isfinite(variance), variance, 0.0)
        with new_folder(args.bag) as bag:      # a failure or a stop leaves no half bag
            n = write_range_bag(bag, t, z, variance, topic=args.topic,
                                frame_id=args.frame_id, min_range=args.min_range,
                                max_range=args.max_range)
        print(f'written: {args.bag} ({n} readings on {args.topic}, {t.size - n} rows without '
              f'one, {t[-1] - t[0]:.3f} s)')
        return 0
    return run_cli('csv2bag', body)


if __name__ == '__main__':
    sys.exit(main())
