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
``regress``: would a change of gains, estimator or code change the pursuer's commands.

    regress BAG... [--params P] [--tolerance X] [--json] [--junit FILE]
    regress BAG --params A --against B [--out DIR]        # what-if: two configurations
    regress BAG... --live [--params P]                     # into a running pursuer

Each bag's range stream (``--range-topic``, default: the only sensor_msgs/Range
topic) goes through the controller of the params file in the recorded order
and stamps, and the new commands are compared with the recorded ones
(``--command-topic``: ``cmd_vel`` as Twist or TwistStamped, or
``guidance/command``). A bag with the pursuer's recorded events
(``guidance/events``) replays exactly what the node consumed; without them the
ranges are replayed at their stamps (simulated time) or log times (real time)
and the verdict says so. Without ``--params`` a bag's note ``BAG.json`` (the
reference bags have one) names its params file, else the parameters the
recorded pursuer started with are used. Exit code 0: every bag within
``--tolerance``; 1: some bag is not; 2: unusable input.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Any, Sequence
from xml.sax.saxutils import escape, quoteattr

from ..app.cli import add_out_dir, output_dir_problem, output_file_problem, Parser, run_cli
from ..bag.run import read_run, RecordedRun
from ..bag.storage import followed
from ..core.errors import UserError
from ..core.files import make_folder, write_atomic
from ..evaluation.regression import (compare, Comparison, recorded_parameters, Replay, replay,
                                     Replayable, what_if)
from ..params.scenario import load_params_file

__all__ = ['main', 'params_for', 'write_junit']


def params_for(bag: Path, params: Path | None) -> Path:
    """Return the params file of ``bag``: ``params``, else the one its note names."""
    if params is not None:
        return params
    note = bag.with_name(bag.name + '.json')
    try:
        record = json.loads(note.read_text(encoding='utf-8'))
        path = note.parent.parent / record['params']
    except (OSError, ValueError, KeyError, TypeError):
        raise UserError(f'{bag}: give --params (no usable note {note.name} beside the bag '
                        'names one)') from None
    return path


def _config(path: Path) -> Replayable:
    return Replayable.of_sections(load_params_file(path))


def _replayable(bag: Path, run: RecordedRun, params: Path | None) -> Replayable:
    """Return ``--params``, the bag's note's file, or the values the pursuer started with."""
    try:
        return _config(params_for(bag, params))
    except UserError:
        recorded = recorded_parameters(run)
        if recorded is None:
            raise
        print(f'regress: {bag}: no --params: replaying with the parameters the recorded '
              'pursuer started with', file=sys.stderr)
        return Replayable.of_pursuer(recorded)


def write_junit(path: Path, results: list[Comparison]) -> None:
    """Write a JUnit XML report: one test case per bag."""
    cases = []
    for r in results:
        name = quoteattr(str(r.bag))
        if r.ok:
            cases.append(f'  <testcase classname="regress" name={name}/>')
        else:
            text = (r.first.describe() if r.first is not None
                    else f'{r.matched} of {r.compared} commands matched')
            cases.append(f'  <testcase classname="regress" name={name}>\n'
                         f'    <failure message={quoteattr(text)}>{escape(text)}</failure>\n'
                         '  </testcase>')
    failures = sum(not r.ok for r in results)
    write_atomic(path, '<?xml version="1.0" encoding="utf-8"?>\n'
                 f'<testsuite name="regress" tests="{len(results)}" failures="{failures}">\n'
                 + '\n'.join(cases) + '\n</testsuite>\n')


def _figure(out: Path, bag: Path, summaries: dict[str, dict[str, Any]], d0: float,
            truth: Any) -> Path:
    from ..app.figures import plt, save_figure
    fig, (ax_u, ax_d) = plt.subplots(1, 2, figsize=(12, 4.4))
    for name, s in summaries.items():
        ax_u.step(s['t'], s['u'], where='post', lw=0.7, label=name)
        ax_d.plot(s['t'], s['d_hat'] - d0, lw=0.8, label=f'{name}: d_hat - d0')
    if truth is not None:
        ax_d.plot(truth[0], truth[1] - d0, 'k-', lw=0.8, label='true d - d0')
    ax_u.set(xlabel='stamp [s]', ylabel='u [rad/s]', title='turn-rate command')
    ax_d.set(xlabel='stamp [s]', ylabel='[m]', title='range error')
    for ax in (ax_u, ax_d):
        ax.legend(loc='best', fontsize=8)
    fig.suptitle(f'{bag.name}: what if')
    fig.tight_layout()
    make_folder(out)
    return save_figure(fig, out / f'{bag.name}_whatif.png')


def _bags(paths: Sequence[Path]) -> list[Path]:
    """Return the bag directories among the arguments (``bags/*`` also gives notes)."""
    for p in paths:
        followed(p)                   # a link loop: one line of its own
    bags = [p for p in paths if p.is_dir()]
    for p in paths:
        if not p.exists():
            raise UserError(f'{p}: no such bag')
    if not bags:
        raise UserError('no bag directory among the arguments')
    return bags


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``regress``."""
    parser = Parser(prog='regress', description=__doc__.strip().splitlines()[0])
    parser.add_argument('bags', nargs='+', type=Path, help='rosbag2 directories (MCAP, sqlite3)')
    parser.add_argument('--params', type=Path, help='params file of the configuration')
    parser.add_argument('--against', type=Path, help='what-if: a second params file')
    parser.add_argument('--range-topic', help='the sensor_msgs/Range topic')
    parser.add_argument('--command-topic', help='the recorded Twist/TwistStamped commands')
    parser.add_argument('--tolerance', type=float, default=0.0,
                        help='largest accepted difference of speed or turn rate')
    parser.add_argument('--json', action='store_true', help='print JSON')
    parser.add_argument('--junit', type=Path, help='also write a JUnit XML report here')
    add_out_dir(parser, 'the what-if figure BAG_whatif.png', default=Path('.'))
    parser.add_argument('--live', action='store_true',
                        help='send the ranges to a running pursuer instead of the offline one')
    args = parser.parse_args(argv)
    for problem in (args.junit is not None and output_file_problem('--junit', args.junit),
                    args.against is not None and output_dir_problem('--out-dir', args.out)):
        if problem:
            parser.error(problem)
    if not (math.isfinite(args.tolerance) and args.tolerance >= 0):
        parser.error('--tolerance must be >= 0')
    if args.against is not None and args.live:
        parser.error('--against compares two offline configurations; it takes no --live')

    def body() -> int:
        bags = _bags(args.bags)
        if args.against is not None:
            return _what_if(bags, args)
        results = []
        for bag in bags:
            run = read_run(bag, range_topic=args.range_topic, command_topic=args.command_topic)
            if args.live:
                from ..nodes.live_regress import live_decisions   # only here: needs rclpy
                decisions, missing = live_decisions(run)
                if missing:
                    print(f'regress: {bag}: {missing} ranges got no answer', file=sys.stderr)
                replayed = Replay(decisions, 'a running pursuer (--live)')
            else:
                replayed = replay(run, _replayable(bag, run, args.params))
            results.append(compare(run, replayed, tolerance=args.tolerance))
        if args.junit is not None:
            write_junit(args.junit, results)
        if args.json:
            print(json.dumps([r.as_dict() for r in results], indent=2))
        else:
            for r in results:
                verdict = 'ok' if r.ok else 'DIFFERS'
                print(f'{r.bag}: {verdict}: {r.matched} of {r.compared} commands within '
                      f'{r.tolerance:g} (replayed from {r.source}; paired {r.pairing}); '
                      f'largest difference {r.largest:.4g}')
                if r.unreplayed:
                    print(f'  {r.unreplayed} recorded commands the replay never gave')
                if r.new:
                    print(f'  {r.new} replayed commands the recording lacks')
                if r.unrecorded:
                    print(f'  {r.unrecorded} replayed commands before or after the recorded '
                          'ones (the recorder not subscribed yet, or gone)')
                for note in r.notes:
                    print(f'  note: {note}')
                if r.first is not None:
                    print(f'  {r.first.describe()}')
        return 0 if all(r.ok for r in results) else 1
    return run_cli('regress', body)


def _what_if(bags: list[Path], args: Any) -> int:
    if len(bags) != 1:
        raise UserError('--against takes one bag')
    bag = bags[0]
    a_path = params_for(bag, args.params)
    configs = {a_path.stem: _config(a_path), args.against.stem + ' (against)':
               _config(args.against)}
    run = read_run(bag, range_topic=args.range_topic, command_topic=args.command_topic)
    summaries = what_if(run, configs)
    (name_a, a), (name_b, b) = summaries.items()
    differ = sum((x.speed, x.turn_rate) != (y.speed, y.turn_rate)
                 for (_, _, x), (_, _, y) in zip(a['decisions'], b['decisions']))
    path = _figure(args.out, bag, summaries, configs[name_a].settings.decisions.law.d0,
                   run.truth)
    rows = {name: {k: s[k] for k in ('switches_per_second', 'believed_rms', 'estimate_rms')}
            for name, s in summaries.items()}
    if args.json:
        print(json.dumps({'bag': str(bag), 'commands': len(run.ranges),
                          'commands_that_differ': differ, 'figure': str(path),
                          'configurations': rows}, indent=2))
    else:
        print(f'{bag}: {len(run.ranges)} ranges; {differ} commands differ between '
              f'{name_a} and {name_b}')
        for name, row in rows.items():
            est = ('no ground truth in the bag' if row['estimate_rms'] is None
                   else f'RMS d_hat - true d {row["estimate_rms"]:.4f} m')
            print(f'  {name:<32} {row["switches_per_second"]:6.2f} switches/s, RMS d_hat - d0 '
                  f'{row["believed_rms"]:.4f} m, {est}')
        print(f'figure: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
