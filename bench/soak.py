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
``make soak``: a real-time pursuer and recorder under 50 Hz of ranges for 15 minutes.

The pursuer (``config/robot.yaml``, reliable range QoS) and a recorder of every
default topic run as their own processes; the bench's driver publishes ranges at
50 Hz with wall stamps and takes the stamped commands. Every minute it samples each
process's resident memory (VmRSS) and CPU time; the figures are the first five
minutes against the last five: RSS at the end of each window and CPU per range
message within it (their ratio, last / first: 1.0 is flat; #43's bar is within 10 %).
Writes bench/soak.json. A benchmark, not a test: nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import ros_layer   # bench/ is this script's directory

WINDOW = 5          # [min] compared at each end


def _rss_kib(pid: int) -> int:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    return 0


def soak(minutes: int = 15, rate: int = 50, domain: int = 95) -> dict:
    """Run the soak; return the samples and the first/last-window figures."""
    folder = Path(tempfile.mkdtemp(prefix='soak-'))
    pursuer = subprocess.Popen(
        [str(ros_layer.EXE / 'pursuer'), '--ros-args', '--params-file',
         str(ros_layer.CONFIG / 'robot.yaml'), '-p', 'range_qos:=reliable'],
        env=ros_layer.env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    recorder = subprocess.Popen(
        [str(ros_layer.EXE / 'recorder'), '--ros-args', '-p', f'path:={folder / "bag"}'],
        env=ros_layer.env(domain), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    driver = ros_layer.Driver(domain, stamped=True)
    driver.base_ns = time.time_ns()
    driver.wait_for_peer()
    procs = {'pursuer': pursuer, 'recorder': recorder}
    samples: list[dict] = []
    sent = 0
    start = time.monotonic()
    for minute in range(minutes + 1):
        samples.append({'minute': minute, 'sent': sent,
                        **{f'{n}_rss_kib': _rss_kib(p.pid) for n, p in procs.items()},
                        **{f'{n}_cpu_s': ros_layer.cpu_seconds(p.pid) for n, p in procs.items()}})
        print(f'soak: minute {minute}/{minutes}: ' + ', '.join(
            f'{n} {samples[-1][f"{n}_rss_kib"] / 1024:.1f} MiB' for n in procs), flush=True)
        if minute == minutes:
            break
        sent += ros_layer._stream(driver, rate, start + 60.0 * (minute + 1) - time.monotonic(),
                                  ros_layer.wavy, first=sent)
        driver.answers.clear()          # counted by the pursuer's own diagnostics
    diagnostics = dict(driver.diagnostics)
    driver.close()
    for p in procs.values():
        ros_layer._stop(p)
    first, mid, last, end = (samples[0], samples[WINDOW], samples[-1 - WINDOW], samples[-1])
    out: dict = {'minutes': minutes, 'rate_hz': rate, 'samples': samples,
                 'pursuer_received': diagnostics.get('received')}
    for n in procs:
        def per_message(a: dict, b: dict) -> float:
            return (b[f'{n}_cpu_s'] - a[f'{n}_cpu_s']) / max(1, b['sent'] - a['sent']) * 1e6
        out[n] = {'rss_mib_first': mid[f'{n}_rss_kib'] / 1024,
                  'rss_mib_last': end[f'{n}_rss_kib'] / 1024,
                  'us_per_message_first': per_message(first, mid),
                  'us_per_message_last': per_message(last, end)}
        out[n]['rss_ratio'] = out[n]['rss_mib_last'] / out[n]['rss_mib_first']
        out[n]['cpu_ratio'] = out[n]['us_per_message_last'] / out[n]['us_per_message_first']
    return out


def main() -> int:
    """Run and write bench/soak.json."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--minutes', type=int, default=15)
    args = parser.parse_args()
    if args.minutes < 2 * WINDOW:
        parser.error(f'--minutes must be >= {2 * WINDOW}')
    result = soak(args.minutes)
    (ros_layer.ROOT / 'bench' / 'soak.json').write_text(json.dumps(result, indent=2) + '\n')
    for n in ('pursuer', 'recorder'):
        r = result[n]
        print(f'{n}: RSS {r["rss_mib_first"]:.1f} -> {r["rss_mib_last"]:.1f} MiB '
              f'(x{r["rss_ratio"]:.3f}); CPU per message {r["us_per_message_first"]:.0f} -> '
              f'{r["us_per_message_last"]:.0f} us (x{r["cpu_ratio"]:.3f})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
