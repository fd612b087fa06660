"""
``tune``: propose gamma and delta that meet the paper's conditions and converge fastest.

Candidates (v*, gamma) on a grid are kept when the conditions hold for some
lambda with a 5 % margin on (7) / (11); the most promising by a simple time
estimate are simulated (core simulator, ideal sensor) against a set of target
manoeuvres within the bounds, and the one with the shortest worst-case settling
time wins. ``--write`` saves the params file with the proposal.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import json
import math
from pathlib import Path
import sys
from typing import Any, Sequence

import numpy as np
import yaml

from .check import bounds_from_params, format_report
from ..cli import Parser, run_cli
from ..core.metrics import settle_time
from ..core.simulator import Scenario, simulate
from ..core.theory import Bounds, check, Report
from ..progress import Progress
from ..scenario import load_params_file, scenario_from_params

__all__ = ['MANEUVERS', 'Proposal', 'main', 'propose']

# (model, settings) of the target manoeuvres a proposal is simulated against.
MANEUVERS: tuple[tuple[str, dict[str, Any]], ...] = (
    ('straight', {}), ('constant_turn', {'turn_fraction': 1.0}),
    ('constant_turn', {'turn_fraction': -1.0}), ('sinusoidal', {'period': 30.0}),
    ('evasive', {}), ('random', {}),
)
MARGIN = 0.05


@dataclass(frozen=True)
class Proposal:
    """The tuned gains, their worst simulated settling time and the condition report."""

    gamma: float
    delta: float
    v_star: float
    settle_time: float
    per_maneuver: dict[str, float]
    report: Report


def _acceptable(r: Report) -> bool:
    return r.holds and all(c.margin >= MARGIN * abs(c.bound) for c in r.conditions
                           if c.name in ('(7)', '(11)'))


def _estimate(b: Bounds, band: float) -> float:
    d_init = b.d_init if b.d_init is not None else 10.0 * b.d0
    far = max(0.0, abs(d_init - b.d0) - b.delta)
    return math.pi / b.umax2 + far / b.v_star + math.log(max(b.delta / band, 1.0)) / b.gamma


def _worst_settle(base: Scenario, b: Bounds, band: float) -> tuple[float, dict[str, float]]:
    law = dataclasses.replace(base.law, gamma=b.gamma, delta=b.delta)
    cases = [('stationary', {})] if b.steady else list(MANEUVERS)
    times = {}
    for model, settings in cases:
        sc = dataclasses.replace(base, law=law, target_model=model, target_settings=settings)
        r = simulate(sc)
        t = settle_time(r.t, r.d - b.d0, band)
        times[model + (f'{settings["turn_fraction"]:+g}' if 'turn_fraction' in settings
                       else '')] = t
    return max(times.values()), times


def propose(params: dict, *, d_init: float | None = None, band: float = 0.05,
            grid: int = 14, simulate_best: int = 6) -> Proposal | None:
    """Return the best proposal for resolved node parameters (None: no candidate qualifies)."""
    base_b = bounds_from_params(params, d_init)
    base = scenario_from_params(params)
    limit = base_b.vmax2 - base_b.vmax1
    candidates = []
    for v_star in np.linspace(0.05, 0.98, grid) * limit:
        for gamma in np.geomspace(0.02, 5.0, grid):
            b = dataclasses.replace(base_b, gamma=float(gamma), delta=float(v_star / gamma))
            r = check(b)
            if _acceptable(r):
                candidates.append((_estimate(b, band), b, r))
    if not candidates:
        return None
    candidates.sort(key=lambda c: c[0])
    best = None
    progress = Progress(min(simulate_best, len(candidates)), 'tune: candidates simulated')
    for _, b, r in candidates[:simulate_best]:
        worst, times = _worst_settle(base, b, band)
        progress.step()
        if best is None or worst < best.settle_time:
            best = Proposal(b.gamma, b.delta, b.v_star, worst, times, r)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``tune``."""
    parser = Parser(prog='tune', description=__doc__.strip().splitlines()[0])
    parser.add_argument('params', type=Path, help='params file with the bounds, d0 and poses')
    parser.add_argument('--d-init', type=float, help='initial distance d(0) [m]')
    parser.add_argument('--band', type=float, default=0.05, help='settling band [m]')
    parser.add_argument('--write', type=Path, help='write the params file with the proposal')
    parser.add_argument('--json', action='store_true')
    args = parser.parse_args(argv)

    def body() -> int:
        params = load_params_file(args.params)
        current = bounds_from_params(params, args.d_init)
        prop = propose(params, d_init=args.d_init, band=args.band)
        if prop is None:
            print('tune: no (v*, gamma) meets the conditions for these bounds and distances; '
                  'raise d0 or d(0), or a faster pursuer', file=sys.stderr)
            return 1
        base_worst, base_times = _worst_settle(scenario_from_params(params), current, args.band)
        if args.json:
            print(json.dumps({'gamma': prop.gamma, 'delta': prop.delta, 'v_star': prop.v_star,
                              'worst_settle_time': prop.settle_time,
                              'per_maneuver': prop.per_maneuver,
                              'current_worst_settle_time': base_worst,
                              'current_per_maneuver': base_times}, indent=2))
        else:
            print(f'proposal: gamma = {prop.gamma:.4g} 1/s, delta = {prop.delta:.4g} m '
                  f'(v* = {prop.v_star:.4g} m/s)')
            print(f'  simulated worst settling time (+-{args.band} m): {prop.settle_time:.2f} s '
                  + ', '.join(f'{k} {v:.1f} s' for k, v in prop.per_maneuver.items()))
            print(f'  current gamma = {current.gamma:.4g}, delta = {current.delta:.4g}: '
                  f'{base_worst:.2f} s worst')
            print(format_report(prop.report))
        if args.write:
            tree = yaml.safe_load(args.params.read_text())
            key = next((k for k in tree if str(k).rsplit('/', 1)[-1] == 'pursuer'), '/**/pursuer')
            section = tree.setdefault(key, {}).setdefault('ros__parameters', {})
            section['gamma'], section['delta'] = float(prop.gamma), float(prop.delta)
            args.write.write_text(yaml.safe_dump(tree, sort_keys=False))
            print(f'written: {args.write}')
        return 0
    return run_cli('tune', body)


if __name__ == '__main__':
    sys.exit(main())
