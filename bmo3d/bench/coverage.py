"""``bmo3d bench coverage``: how many peaks each algorithm holds, at a fixed budget of field readings.

A table of multimodal functions (the paper's Rastrigin with 100 peaks, Schwefel with 15, 3-peaks;
Himmelblau's 4 equal peaks, Deb's 1-D function with 5 uneven peaks, the 3-D Gaussian sources and
Vincent's 1-D function with 6 peaks on a log scale) for the paper's BMO, the niching variant
(:mod:`bmo3d.algorithm.niching`) and GSO, several seeds each. Every run gets the same number of field
readings per function (agents x iterations; every algorithm here reads the field once per agent
and iteration) and is scored by the CEC niching competition's peak ratio
(:func:`bmo3d.algorithm.scoring.peak_ratio`) at accuracies 1e-1 ... 1e-4.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import fminbound

from bmo3d.algorithm import scoring
from bmo3d.algorithm.planner import BMOCfg
from bmo3d.fields.base import Field
from bmo3d.fields.registry import get_field

ALGORITHMS = ("paper", "niching", "gso")


class Himmelblau(Field):
    """``200 - (x^2 + y - 11)^2 - (x + y^2 - 7)^2`` on ``[-6, 6]^2``: four equal maxima of 200 (CEC F5)."""

    dim = 2
    name = "himmelblau"
    bounds = (np.array([-6.0, -6.0]), np.array([6.0, 6.0]))
    _PEAKS = np.array(
        [
            [3.0, 2.0],
            [-2.805118086952745, 3.131312518250573],
            [-3.779310253377747, -3.283185991286170],
            [3.584428340330492, -1.848126526964404],
        ]
    )

    def value(self, points, t=0.0):
        p = self._points(points)
        x, y = p[:, 0], p[:, 1]
        return 200.0 - (x**2 + y - 11) ** 2 - (x + y**2 - 7) ** 2

    def peaks(self, t=0.0):
        return self._PEAKS.copy()


class _OneD(Field):
    """A 1-D field whose maxima are refined from brackets around a fine grid's local maxima."""

    dim = 1
    lo, hi = 0.0, 1.0

    def __init__(self):
        self.bounds = (np.array([self.lo]), np.array([self.hi]))
        x = np.linspace(self.lo, self.hi, 400_001)
        g = self._f(x)
        i = np.flatnonzero((g[1:-1] > g[:-2]) & (g[1:-1] >= g[2:])) + 1
        h = x[1] - x[0]
        self._peaks = np.array(
            [fminbound(lambda v: -self._f(np.array([v]))[0], x[k] - h, x[k] + h, xtol=1e-13, disp=0) for k in i]
        )[:, None]

    @staticmethod
    def _f(x: np.ndarray) -> np.ndarray:
        """The function at the abscissae ``x`` (each subclass defines it)."""
        raise NotImplementedError

    def value(self, points, t=0.0):
        return self._f(self._points(points)[:, 0])

    def peaks(self, t=0.0):
        return self._peaks.copy()


class DebUneven(_OneD):
    """Deb's uneven decreasing maxima on [0, 1]: ``exp(-2 ln2 ((x - 0.08) / 0.854)^2)
    sin^6(5 pi (x^0.75 - 0.05))``: 5 peaks, unevenly spaced, of heights 1 down to 0.25."""

    name = "deb-uneven"

    @staticmethod
    def _f(x):
        x = np.clip(x, 0.0, 1.0)
        return np.exp(-2 * np.log(2) * ((x - 0.08) / 0.854) ** 2) * np.sin(5 * np.pi * (x**0.75 - 0.05)) ** 6


class Vincent(_OneD):
    """Vincent's ``sin(10 ln x)`` on [0.25, 10]: 6 equal maxima of 1 on a log scale (CEC F7, 1-D)."""

    name = "vincent"
    lo, hi = 0.25, 10.0

    @staticmethod
    def _f(x):
        return np.sin(10 * np.log(np.clip(x, 0.25, 10.0)))


@dataclass(frozen=True)
class Case:
    """One function of the table: how to build it, the agents, the budget of readings, BMO's step,
    the peak radius of the peak ratio and the variant's niche radius (``None``: its default)."""

    name: str
    make: Callable[[], Field]
    agents: int
    budget: int
    step_size: float
    radius: float
    niche_radius: float | None = None

    @property
    def iterations(self) -> int:
        return self.budget // self.agents


def cases() -> list[Case]:
    return [
        Case("rastrigin", lambda: get_field("rastrigin"), 500, 200_000, 0.005, 0.1),
        Case("schwefel", lambda: get_field("schwefel"), 150, 60_000, 0.4, 8.0),
        Case("three-peaks", lambda: get_field("three-peaks"), 50, 25_000, 0.005, 0.1),
        Case("himmelblau", Himmelblau, 50, 25_000, 0.01, 0.2),
        Case("deb-uneven", DebUneven, 30, 15_000, 0.001, 0.05),
        Case("vincent", Vincent, 50, 25_000, 0.005, 0.1, niche_radius=0.1),
        Case("gaussian-3d", lambda: get_field("gaussian", 3), 60, 30_000, 0.02, 0.1),
    ]


def _known_peaks(field: Field, t: float = 0.0) -> np.ndarray:
    """The peaks the peak ratio scores against: every function of the table lists them."""
    peaks = field.peaks(t)
    if peaks is None:
        raise ValueError(f"{field.name}: the field lists no peaks to score against")
    return peaks


def run_case(case: Case, algorithm: str, seed: int, field=None, bmo: BMOCfg | None = None) -> dict:
    """One run: ``algorithm`` (``paper``, ``niching`` or ``gso``) on ``case`` with ``seed``; the peak
    ratio at every accuracy, the readings spent and the peaks the field lists."""
    from bmo3d.algorithm.optimize import make_swarm

    field = case.make() if field is None else field
    base = BMOCfg(step_size=case.step_size) if bmo is None else bmo
    if algorithm == "gso":
        swarm = make_swarm("gso", field, case.agents, bmo=base, seed=seed)
    else:
        cfg = replace(base, variant=algorithm)
        if algorithm == "niching" and case.niche_radius is not None and bmo is None:
            cfg = replace(cfg, niche_radius=case.niche_radius)
        swarm = make_swarm("bmo", field, case.agents, bmo=cfg, seed=seed)
    swarm.run(case.iterations)
    peaks = _known_peaks(field, swarm.t)
    fit = field.value(swarm.positions, swarm.t)
    ratio = scoring.peak_ratio(swarm.positions, fit, peaks, field.value(peaks, swarm.t), case.radius)
    return {"peak_ratio": ratio, "evaluations": case.agents * (case.iterations + 1)}


def bench_coverage(seeds: int = 5, quick: bool = False, algorithms=ALGORITHMS) -> dict:
    """The coverage table: mean peak ratio per function, algorithm and accuracy over ``seeds`` seeds.

    ``quick``: 2 seeds, a tenth of the budget (a smoke test, not a measurement).
    """
    seeds = 2 if quick else int(seeds)
    rows = []
    start = time.perf_counter()
    for case in cases():
        if quick:
            case = replace(case, budget=case.budget // 10)
        field = case.make()
        for alg in algorithms:
            runs = [run_case(case, alg, s, field=field) for s in range(seeds)]
            mean = {a: float(np.mean([r["peak_ratio"][a] for r in runs])) for a in runs[0]["peak_ratio"]}
            rows.append(
                {
                    "function": case.name,
                    "algorithm": alg,
                    "peaks": len(_known_peaks(field)),
                    "agents": case.agents,
                    "evaluations": runs[0]["evaluations"],
                    "seeds": seeds,
                    "peak_ratio": mean,
                    "per_seed": [r["peak_ratio"] for r in runs],
                }
            )
    summary = {}
    for alg in algorithms:
        mine = [r for r in rows if r["algorithm"] == alg]
        summary[alg] = {a: float(np.mean([r["peak_ratio"][a] for r in mine])) for a in mine[0]["peak_ratio"]}
    return {
        "rows": rows,
        "mean": summary,
        "seeds": seeds,
        "quick": quick,
        "wall_s": round(time.perf_counter() - start, 2),
    }


def format_table(result: dict) -> str:
    from bmo3d.core.table import format_table as table

    accs = list(result["mean"][next(iter(result["mean"]))])
    head = ["function", "peaks", "readings", "algorithm"] + [f"PR@{a}" for a in accs]
    body = [
        (r["function"], r["peaks"], r["evaluations"], r["algorithm"], *[f"{r['peak_ratio'][a]:.3f}" for a in accs])
        for r in result["rows"]
    ]
    body += [("mean", "", "", alg, *[f"{m[a]:.3f}" for a in accs]) for alg, m in result["mean"].items()]
    return table(head, body) + f"\n{result['seeds']} seeds each; {result['wall_s']} s"


def main(argv=None) -> int:
    """``python -m bmo3d.bench.coverage [--quick] [--seeds N] [--json]`` (``bmo3d bench coverage``
    runs the default: 5 seeds, the full budgets)."""
    import argparse
    import json

    p = argparse.ArgumentParser(prog="python -m bmo3d.bench.coverage", description=(__doc__ or "").partition("\n")[0])
    p.add_argument("--quick", action="store_true", help="2 seeds, a tenth of the budget (a smoke test)")
    p.add_argument("--seeds", type=int, default=5, help="seeds per function and algorithm (default 5)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    if args.seeds < 1:
        p.error(f"--seeds: expected an integer >= 1, got {args.seeds}")
    result = bench_coverage(seeds=args.seeds, quick=args.quick)
    print(json.dumps(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
