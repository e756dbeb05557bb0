"""Scaling study: peak ratio as sources multiply (4, 16, 64, 256) and as their basins differ in width.

The field is the highest of ``P`` Gaussian bumps of height 1 in ``[0, 1]^D`` (``D`` = 2 or 3), each
bump in its own cell of a lattice (jittered, so no two are closer than half a cell): every bump is a
global peak and its basin is the region where it is the highest. Widths are ``w0 = 0.15`` cell for
every bump, or spread log-uniformly over ``[w0 / spread, w0]`` (spread 1, 10, 100): with a spread of
100 the narrowest basins are a hundred times narrower than the widest. Every run gets the same budget
of readings per source (``READINGS_PER_SOURCE``), with ``4 P`` agents (at most 512).

Algorithms: the paper's BMO, the niching variant with its defaults (Bflies stay on their sources, as
robots do), the variant with its archive (``archive = true``: settled sources are filed and their
Bflies restart; the setting of the CEC'2013 suite, :func:`bmo3d.bench.cec2013.niching_cfg`) and GSO;
BMO's step 0.5 % of the side for all. Score: the peak ratio (:func:`bmo3d.scoring.peak_ratio`, radius
a quarter cell) at accuracy 1e-3, over the final positions (and the archive, where there is one).

Run ``python -m bmo3d.studies.niching_scaling [--seeds 3] [--png docs/img/niching_scaling.png]``:
a Markdown table and the figure (docs/niching.md shows both).
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np
from scipy.spatial.distance import cdist

from bmo3d.algorithm import scoring
from bmo3d.algorithm.planner import BMOCfg
from bmo3d.fields.base import Field

ALGORITHMS = ("paper", "niching", "niching+archive", "gso")
COUNTS = (4, 16, 64, 256)
SPREADS = (1.0, 10.0, 100.0)
READINGS_PER_SOURCE = 2000
STEP = 0.005  # of the unit side


class HighestBump(Field):
    """``max_p exp(-|x - c_p|^2 / (2 w_p^2))`` on ``[0, 1]^D``: every bump a peak of height 1."""

    name = "highest-bump"

    def __init__(self, centers: np.ndarray, widths: np.ndarray):
        self.c = np.asarray(centers, dtype=float)  # (P, D)
        self.w = np.asarray(widths, dtype=float)  # (P,)
        self.dim = self.c.shape[1]
        self.bounds = (np.zeros(self.dim), np.ones(self.dim))

    def value(self, points, t=0.0):
        d2 = cdist(self._points(points), self.c, "sqeuclidean")  # (N, P)
        return np.exp(-np.min(d2 / (2 * self.w**2), axis=1))

    def peaks(self, t=0.0):
        return self.c.copy()


def make_field(count: int, dim: int, spread: float, seed: int) -> tuple[HighestBump, float]:
    """The field for ``count`` sources in ``dim`` dimensions with width ``spread``, and its cell size."""
    rng = np.random.default_rng((count, dim, int(spread), seed))
    k = int(np.ceil(count ** (1 / dim) - 1e-9))
    cell = 1.0 / k
    cells = rng.choice(k**dim, size=count, replace=False)
    idx = np.stack(np.unravel_index(cells, (k,) * dim), axis=1)
    centers = (idx + 0.5 + rng.uniform(-0.25, 0.25, size=idx.shape)) * cell
    w0 = 0.15 * cell
    widths = w0 * np.exp(-rng.uniform(0, np.log(spread), size=count)) if spread > 1 else np.full(count, w0)
    return HighestBump(centers, widths), cell


def run(count: int, dim: int, spread: float, algorithm: str, seed: int) -> float:
    """Peak ratio at 1e-3 of one run."""
    from bmo3d.algorithm.optimize import make_swarm

    field, cell = make_field(count, dim, spread, seed)
    agents = min(4 * count, 512)
    iterations = READINGS_PER_SOURCE * count // agents - 1
    base = BMOCfg(step_size=STEP)
    if algorithm == "gso":
        swarm = make_swarm("gso", field, agents, bmo=base, seed=seed)
    else:
        cfg = replace(base, variant="paper" if algorithm == "paper" else "niching")
        if algorithm == "niching+archive":
            cfg = replace(cfg, archive=True, probe_min=STEP * 1e-4, probe_shrink=0.9)
        swarm = make_swarm("bmo", field, agents, bmo=cfg, seed=seed)
    swarm.run(iterations)
    pts = swarm.positions
    fit = field.value(pts)
    archive = getattr(getattr(swarm, "state", None), "archive", None)
    if archive is not None and len(archive):
        pts, fit = np.vstack([pts, archive[:, :-1]]), np.concatenate([fit, archive[:, -1]])
    peaks = field.peaks()
    return scoring.peak_ratio(pts, fit, peaks, field.value(peaks), cell / 4, accuracies=(1e-3,))["0.001"]


def _job(args):
    return args, run(*args)


def study(seeds: int = 3, workers: int = 2) -> list[dict]:
    """Rows ``{dim, count, spread, algorithm, peak_ratio (mean), per_seed}`` of the two sweeps."""
    cases = sorted({(c, d, 1.0) for c in COUNTS for d in (2, 3)} | {(64, d, s) for s in SPREADS for d in (2, 3)})
    jobs = [(c, d, s, a, seed) for c, d, s in cases for a in ALGORITHMS for seed in range(seeds)]
    with ProcessPoolExecutor(workers) as pool:
        done = dict(pool.map(_job, jobs, chunksize=1))
    rows = []
    for c, d, s in cases:
        for a in ALGORITHMS:
            per = [done[(c, d, s, a, seed)] for seed in range(seeds)]
            rows.append({"dim": d, "count": c, "spread": s, "algorithm": a, "peak_ratio": float(np.mean(per))})
            rows[-1]["per_seed"] = per
    return rows


def markdown(rows: list[dict]) -> str:
    head = "| D | sources | width spread | " + " | ".join(ALGORITHMS) + " |"
    lines = [head, "|" + "---|" * (3 + len(ALGORITHMS))]
    keys = sorted({(r["dim"], r["spread"], r["count"]) for r in rows})
    for d, s, c in keys:
        vals = {r["algorithm"]: r["peak_ratio"] for r in rows if (r["dim"], r["spread"], r["count"]) == (d, s, c)}
        lines.append(f"| {d} | {c} | {s:g} | " + " | ".join(f"{vals[a]:.3f}" for a in ALGORITHMS) + " |")
    return "\n".join(lines)


def plot(rows: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for d, style in ((2, "-o"), (3, "--s")):
        for a, colour in zip(ALGORITHMS, ("tab:grey", "tab:blue", "tab:green", "tab:orange"), strict=True):
            by_count = [r for r in rows if r["dim"] == d and r["algorithm"] == a and r["spread"] == 1.0]
            by_count.sort(key=lambda r: r["count"])
            axes[0].plot([r["count"] for r in by_count], [r["peak_ratio"] for r in by_count], style, color=colour)
            by_spread = [r for r in rows if r["dim"] == d and r["algorithm"] == a and r["count"] == 64]
            by_spread.sort(key=lambda r: r["spread"])
            label = f"{a}, {d}-D"
            axes[1].plot([r["spread"] for r in by_spread], [r["peak_ratio"] for r in by_spread], style, color=colour)
            axes[1].plot([], [], style, color=colour, label=label)
    axes[0].set(xscale="log", xlabel="sources (equal widths)", ylabel="peak ratio at 1e-3", ylim=(-0.02, 1.02))
    axes[1].set(xscale="log", xlabel="spread of basin widths (64 sources)", ylim=(-0.02, 1.02))
    axes[0].set_xticks(COUNTS, [str(c) for c in COUNTS])
    axes[1].set_xticks(SPREADS, [f"{s:g}" for s in SPREADS])
    axes[1].legend(fontsize=7, ncol=2, loc="lower left")
    fig.suptitle(f"{READINGS_PER_SOURCE} readings per source; solid 2-D, dashed 3-D", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m bmo3d.studies.niching_scaling", description=(__doc__ or "").partition("\n")[0]
    )
    p.add_argument("--seeds", type=int, default=3, help="seeds per case and algorithm (default 3)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--png", default=None, help="write the figure here")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds: expected an integer >= 1, got {args.seeds}")
    start = time.perf_counter()
    rows = study(args.seeds, max(1, args.workers))
    print(markdown(rows))
    print(f"\n{args.seeds} seeds each; {time.perf_counter() - start:.0f} s")
    if args.png:
        plot(rows, args.png)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
