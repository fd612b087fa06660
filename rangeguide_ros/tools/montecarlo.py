"""
``montecarlo``: evidence for the theorem, and the empirical region of convergence.

1. For each parameter set, N runs with random target manoeuvres within the
   bounds and random initial poses whose distance satisfies (6): every run the
   checker approves must converge (|d - d0| <= band over the last 30 s).
2. Over a (v*, gamma) grid, the fraction of M random runs that converge,
   drawn beside the region where the checker approves and ellipse (7).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import json
import math
from pathlib import Path
import sys
from typing import Any, Sequence

import numpy as np

from ..cli import Parser, run_cli
from ..core.batch import simulate_batch
from ..core.theory import Bounds, check, condition7_lhs_of, d_init_bound, lambda_interval
from ..progress import Progress

__all__ = ['EVIDENCE_SETS', 'Evidence', 'evidence', 'main', 'random_starts', 'region',
           'region_figure']

# Table I speeds and turn rates; d0 raised so that Theorem 3.1 applies.
EVIDENCE_SETS = {
    'maneuver_d0_7': Bounds(0.5, 1.0, 0.15, 0.5, 0.01, 0.3, 0.83, 7.0),
    'maneuver_d0_6_vstar_0.2': Bounds(0.5, 1.0, 0.15, 0.5, 0.0, 0.25, 0.8, 6.0),
    'steady_table_I': Bounds(0.5, 1.0, 0.0, 0.0, 0.0, 0.3, 0.83, 2.0),
}


@dataclass(frozen=True)
class Evidence:
    """Outcome of one parameter set: runs, approved by the checker, converged among those."""

    name: str
    runs: int
    approved: int
    converged_approved: int
    worst_final_error: float
    worst_settle_time: float


def random_starts(b: Bounds, n: int, rng: np.random.Generator,
                  spread: float = 8.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return pursuer (n, 3) and target (n, 4) initial states, and d(0) meeting (6)."""
    lo = max(lambda_interval(b)[0], 1.0)
    need = d_init_bound(b, lo * 1.01) if b.umax2 > b.umax1 else b.d0
    d_init = rng.uniform(1.05 * need, 1.05 * need + spread, n)
    bearing = rng.uniform(-math.pi, math.pi, n)
    pursuer = np.c_[np.zeros(n), np.zeros(n), rng.uniform(-math.pi, math.pi, n)]
    target = np.c_[d_init * np.cos(bearing), d_init * np.sin(bearing),
                   rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, b.vmax1, n)]
    return pursuer, target, d_init


def evidence(name: str, b: Bounds, n: int, *, seed: int = 0, band: float = 0.1) -> Evidence:
    """Run n random closed loops for one parameter set."""
    rng = np.random.default_rng(seed)
    pursuer, target, d_init = random_starts(b, n, rng)
    approved = np.array([check(replace(b, d_init=float(x))).holds for x in d_init])
    res = simulate_batch(gamma=b.gamma, delta=b.delta, d0=b.d0, vmax2=b.vmax2, umax2=b.umax2,
                         vmax1=b.vmax1, umax1=b.umax1, amax1=b.amax1, pursuer0=pursuer,
                         target0=target, band=band, seed=seed + 1)
    ok = res.converged & approved
    return Evidence(name, n, int(approved.sum()), int(ok.sum()),
                    float(res.final_error[approved].max()) if approved.any() else math.nan,
                    float(res.settle_time[approved].max()) if approved.any() else math.nan)


def region(b: Bounds, *, cells: int = 10, runs: int = 12, seed: int = 0, band: float = 0.1,
           d_init: float = 14.0) -> dict[str, np.ndarray]:
    """Return the convergence fraction on a (v*, gamma) grid, with the checker's verdict."""
    v_stars = np.linspace(0.04, 0.96, cells) * (b.vmax2 - b.vmax1)
    gammas = np.linspace(0.05, 1.2, cells)
    vs, gs = np.meshgrid(v_stars, gammas)
    rng = np.random.default_rng(seed)
    n = vs.size * runs
    bearing = rng.uniform(-math.pi, math.pi, n)
    pursuer = np.c_[np.zeros(n), np.zeros(n), rng.uniform(-math.pi, math.pi, n)]
    target = np.c_[d_init * np.cos(bearing), d_init * np.sin(bearing),
                   rng.uniform(-math.pi, math.pi, n), rng.uniform(0.0, b.vmax1, n)]
    g = np.repeat(gs.ravel(), runs)
    res = simulate_batch(gamma=g, delta=np.repeat(vs.ravel(), runs) / g, d0=b.d0,
                         vmax2=b.vmax2, umax2=b.umax2, vmax1=b.vmax1, umax1=b.umax1,
                         amax1=b.amax1, pursuer0=pursuer, target0=target, band=band,
                         seed=seed + 1)
    fraction = res.converged.reshape(-1, runs).mean(axis=1).reshape(vs.shape)
    approved = np.array([check(replace(b, gamma=float(gg), delta=float(v / gg),
                                       d_init=d_init)).holds
                         for v, gg in zip(vs.ravel(), gs.ravel())]).reshape(vs.shape)
    return {'v_star': vs, 'gamma': gs, 'fraction': fraction, 'approved': approved}


def region_figure(b: Bounds, reg: dict[str, np.ndarray], d_init: float = 14.0) -> Any:
    """
    Return the figure of :func:`region`: fraction converged, with what the checker approves.

    Legend: the black contour is the checker's approved boundary, the blue ones
    ellipse (7) at lambda = 2, 4 and infinity.
    """
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.lines import Line2D
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    mesh = ax.pcolormesh(reg['v_star'], reg['gamma'], reg['fraction'], shading='nearest',
                         cmap='RdYlGn', vmin=0, vmax=1)
    fig.colorbar(mesh, ax=ax, label='fraction of random runs that converge')
    ax.contour(reg['v_star'], reg['gamma'], reg['approved'].astype(float), levels=[0.5],
               colors='k', linewidths=1.5)
    vv = np.linspace(0.001, b.vmax2 - b.vmax1, 200)
    gg = np.linspace(0.001, reg['gamma'].max(), 200)
    V, G = np.meshgrid(vv, gg)
    styles = ((2.0, ':'), (4.0, '--'), (1e6, '-.'))
    for lam, style in styles:
        lhs = condition7_lhs_of(G, V, lam, vmax1=b.vmax1, vmax2=b.vmax2, umax1=b.umax1,
                                umax2=b.umax2, amax1=b.amax1)
        ax.contour(V, G, lhs - (b.vmax2 - b.vmax1) ** 2, levels=[0], colors='b',
                   linestyles=style, linewidths=1)
    handles = [Line2D([], [], color='k', lw=1.5, label='boundary the checker approves')]
    handles += [Line2D([], [], color='b', ls=style, lw=1,
                       label=f'(7) at lambda = {"inf" if lam > 1e5 else f"{lam:g}"}')
                for lam, style in styles]
    ax.legend(handles=handles, loc='upper right', fontsize=8, framealpha=0.9)
    ax.set(xlabel='v* [m/s]', ylabel='gamma [1/s]',
           title=f'Convergence region: d0 = {b.d0:g} m, d(0) = {d_init:g} m, 150 s runs')
    fig.tight_layout()
    return fig


def _figure(b: Bounds, reg: dict[str, np.ndarray], path: Path) -> Path:
    import matplotlib.pyplot as plt
    fig = region_figure(b, reg)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``montecarlo``."""
    parser = Parser(prog='montecarlo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=200, help='runs per parameter set (>= 1)')
    parser.add_argument('--cells', type=int, default=10, help='grid cells per axis')
    parser.add_argument('--out', type=Path, help='write region.png and evidence.json here')
    args = parser.parse_args(argv)
    if args.runs < 1 or args.cells < 2:
        parser.error('--runs must be >= 1 and --cells >= 2')

    def body() -> int:
        progress = Progress(len(EVIDENCE_SETS) + (args.out is not None),
                            'montecarlo: parameter sets', every=0.0)
        rows = []
        for name, b in EVIDENCE_SETS.items():
            rows.append(evidence(name, b, args.runs))
            progress.step()
        for e in rows:
            print(f'{e.name:<26} runs {e.runs:4d}  approved {e.approved:4d}  converged among '
                  f'approved {e.converged_approved:4d}  worst final |d-d0| '
                  f'{e.worst_final_error:.3f} m  worst settle {e.worst_settle_time:.1f} s')
        if args.out is not None:
            b = EVIDENCE_SETS['maneuver_d0_7']
            reg = region(b, cells=args.cells)
            progress.step()
            print(f'figure: {_figure(b, reg, args.out / "region.png")}')
            (args.out / 'evidence.json').write_text(json.dumps([e.__dict__ for e in rows],
                                                               indent=2))
        return 0 if all(e.converged_approved == e.approved for e in rows) else 1
    return run_cli('montecarlo', body)


if __name__ == '__main__':
    sys.exit(main())
