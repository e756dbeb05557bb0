"""``bmo3d bench coverage --suite cec2013``: the CEC'2013 niching competition, run as it is scored.

Each of the twenty functions (:mod:`bmo3d.fields.cec2013`) gets its competition budget of function
evaluations, the same for the paper's BMO, the niching variant and GSO (agents x (iterations + 1):
every algorithm reads the field once per agent and iteration, and once more where the agents end).
A run's answer is its solution set: the agents' final positions, and for the niching variant also
its archive of settled sources and each Bfly's home (places its Bflies read, with their readings;
:mod:`bmo3d.algorithm.niching`). The answer is counted
as the competition's code counts it (:func:`count_global_optima`): the solutions sorted best first,
a solution a new *seed* when no better seed lies within ``rho``, and the seeds within ``epsilon`` of
the optimum value found; peak ratio = found / optima, averaged over runs, success rate = the share of
runs that found them all, at epsilon 1e-1 ... 1e-5.

The competition asks for 50 runs per function (the issue that brought this suite asks >= 25);
``runs`` sets it; ``docs/cec2013.md`` has the measured table and ``docs/study/cec2013.sh`` the full
command.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from bmo3d.algorithm.planner import BMOCfg
from bmo3d.fields.cec2013 import ACCURACIES, CEC2013Field, Problem, problem, problems

ALGORITHMS = ("paper", "niching", "gso")

#: Published mean peak ratios over F1-F20 and the five accuracies (the competitions' final reports).
PUBLISHED = {"RS-CMSA-ESII": 0.906, "HillVallEA19": 0.892, "NMMSO": 0.826, "NEA2": 0.746}


def count_global_optima(points, fitness, prob: Problem, accuracy: float) -> int:
    """The competition's count: seeds (best first, none within ``prob.rho`` of a better one) whose
    fitness is within ``accuracy`` of ``prob.value``, at most ``prob.optima``.

    Only solutions within ``accuracy`` can be counted, and no worse solution can keep a better one
    from being a seed, so the seeds are taken among those alone: the same count, fewer distances.
    """
    x = np.asarray(points, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    f = np.asarray(fitness, dtype=float)
    good = np.flatnonzero(np.abs(f - prob.value) <= accuracy)
    good = good[np.argsort(-f[good], kind="stable")]
    seeds = np.empty((0, x.shape[1]))
    for i in good:
        if len(seeds) == prob.optima:
            break
        if len(seeds) == 0 or np.min(np.sum((seeds - x[i]) ** 2, axis=1)) > prob.rho**2:
            seeds = np.vstack([seeds, x[i]])
    return len(seeds)


@dataclass(frozen=True)
class Setting:
    """How the swarms are sized for one function: ``agents``, BMO's ``step_size`` (the same rule for
    both BMO rules and GSO: 0.5 % of the box's largest side) and the budget ``max_fes``."""

    agents: int
    step_size: float
    max_fes: int

    @property
    def iterations(self) -> int:
        return self.max_fes // self.agents - 1


def setting(prob: Problem, budget_fraction: float = 1.0) -> Setting:
    side = float(np.max(np.subtract(prob.hi, prob.lo)))
    agents = int(np.clip(4 * prob.optima, 50, 400))
    return Setting(agents, 0.005 * side, max(2 * agents, int(prob.max_fes * budget_fraction)))


def niching_cfg(step_size: float) -> BMOCfg:
    """The niching variant as this suite runs it: peaks outnumber the Bflies here, so settled sources
    are archived and their Bflies restart (``archive``); probes shrink gently after a failure (0.9: a
    1/5-success rule, so a lone climber's probe grows on a long slope instead of stalling on it); a
    settled Bfly is filed once its probes gain less than 1e-8 in reading (a thousandth of the finest
    accuracy scored). The probe floor is 1e-13 of the step: the composition functions' Weierstrass peaks
    are not smooth (their reading falls as a power 0.63 of the distance), so 1e-5 needs a home within
    about 1e-12 of them; smooth peaks are filed by the tolerance long before. A polishing Bfly's first
    probe is drawn log-uniformly between its step and 40 steps (a fifth of the box's side), so some
    restarts climb the coarse shape of a rugged field first. Each polishing Bfly adapts its own probe
    covariance from its successful probes (``probe_shape = "cma"``, the (1+1)-CMA-ES update: the
    rotated, ill-conditioned basins of Vincent 3-D and the compositions), and a fifth of its probes
    jump to a length log-uniform up to 40 steps (``probe_jumps``: a climber stuck on a local peak of a
    rugged peak hops to a higher one). A settled Bfly whose home reads below the best filed source is
    filed once its probes gain less than a thousandth of that shortfall (``polish_gap``: Shubert 3-D's
    hundreds of local peaks are not polished to 1e-8). docs/cec2013.md has the measurements."""
    return BMOCfg(
        step_size=step_size,
        variant="niching",
        archive=True,
        probe_min=step_size * 1e-13,
        probe_shrink=0.9,
        polish_tol=1e-8,
        probe_start=step_size * 40,
        probe_shape="cma",
        probe_jumps=0.2,
        polish_gap=1e-3,
    )


def run_one(index: int, algorithm: str, seed: int, budget_fraction: float = 1.0) -> dict:
    """One run of ``algorithm`` on F``index``: found optima per accuracy and the evaluations spent."""
    from bmo3d.algorithm.optimize import make_swarm

    prob = problem(index)
    field = CEC2013Field(index)
    s = setting(prob, budget_fraction)
    base = BMOCfg(step_size=s.step_size)
    if algorithm == "gso":
        swarm = make_swarm("gso", field, s.agents, bmo=base, seed=seed)
    else:
        cfg = niching_cfg(s.step_size) if algorithm == "niching" else base
        swarm = make_swarm("bmo", field, s.agents, bmo=cfg, seed=seed)
    swarm.run(s.iterations)
    points = swarm.positions
    state = getattr(swarm, "state", None)
    archive = getattr(state, "archive", None)
    fit = field.value(points)
    if archive is not None and len(archive):
        points = np.vstack([points, archive[:, :-1]])
        fit = np.concatenate([fit, archive[:, -1]])
    home, home_fit = getattr(state, "home", None), getattr(state, "home_fit", None)
    if home is not None and home_fit is not None:  # where each Bfly read best since it last became its own l-mate
        points = np.vstack([points, home])
        fit = np.concatenate([fit, home_fit])
    found = {str(a): count_global_optima(points, fit, prob, a) for a in ACCURACIES}
    return {"found": found, "evaluations": s.agents * (s.iterations + 1)}


def _job(args):
    return args, run_one(*args)


def bench_cec2013(
    runs: int = 25,
    functions=None,
    algorithms=ALGORITHMS,
    budget_fraction: float = 1.0,
    workers: int = 2,
) -> dict:
    """Peak ratio and success rate per function, algorithm and accuracy over ``runs`` runs (seeds 0..)."""
    functions = [p.index for p in problems()] if functions is None else list(functions)
    jobs = [(i, alg, seed, budget_fraction) for i in functions for alg in algorithms for seed in range(runs)]
    start = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            done = dict(pool.map(_job, jobs, chunksize=1))
    else:
        done = dict(map(_job, jobs))
    rows = []
    for i in functions:
        prob = problem(i)
        for alg in algorithms:
            got = [done[(i, alg, seed, budget_fraction)] for seed in range(runs)]
            counts = {str(a): [g["found"][str(a)] for g in got] for a in ACCURACIES}
            rows.append(
                {
                    "function": i,
                    "name": prob.name,
                    "algorithm": alg,
                    "optima": prob.optima,
                    "dim": prob.dim,
                    "agents": setting(prob, budget_fraction).agents,
                    "evaluations": got[0]["evaluations"],
                    "peak_ratio": {a: float(np.mean(c)) / prob.optima for a, c in counts.items()},
                    "success_rate": {a: float(np.mean(np.equal(c, prob.optima))) for a, c in counts.items()},
                    "found": counts,
                }
            )
    mean = {}
    for alg in algorithms:
        mine = [r for r in rows if r["algorithm"] == alg]
        per_acc = {str(a): float(np.mean([r["peak_ratio"][str(a)] for r in mine])) for a in ACCURACIES}
        mean[alg] = {**per_acc, "all": float(np.mean(list(per_acc.values())))}
    return {
        "suite": "cec2013",
        "rows": rows,
        "mean": mean,
        "published": PUBLISHED,
        "runs": runs,
        "budget_fraction": budget_fraction,
        "functions": functions,
        "wall_s": round(time.perf_counter() - start, 1),
    }


def format_table(result: dict) -> str:
    from bmo3d.core.table import format_table as table

    accs = [str(a) for a in ACCURACIES]
    head = ["F", "function", "D", "optima", "readings", "algorithm"] + [f"PR/SR@{a:g}" for a in ACCURACIES]
    body = [
        (
            r["function"],
            r["name"],
            r["dim"],
            r["optima"],
            r["evaluations"],
            r["algorithm"],
            *[f"{r['peak_ratio'][a]:.3f}/{r['success_rate'][a]:.2f}" for a in accs],
        )
        for r in result["rows"]
    ]
    body += [("", "mean PR", "", "", "", alg, *[f"{m[a]:.3f}" for a in accs]) for alg, m in result["mean"].items()]
    lines = [table(head, body)]
    means = ", ".join(f"{alg} {m['all']:.3f}" for alg, m in result["mean"].items())
    published = ", ".join(f"{k} {v:.3f}" for k, v in result["published"].items())
    over = "F1-F20" if len(result["functions"]) == 20 else f"F{', F'.join(map(str, result['functions']))}"
    lines.append(f"mean peak ratio over {over} and the five accuracies: {means}")
    lines.append(f"published (F1-F20, 50 runs): {published}")
    frac = "" if result["budget_fraction"] == 1.0 else f" at {result['budget_fraction']:g} of the budgets"
    lines.append(f"{result['runs']} runs each{frac}; {result['wall_s']} s")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m bmo3d.bench.cec2013 [--runs N] [--functions 1,2,...] [--budget-fraction F] [--json]``."""
    import argparse
    import json

    p = argparse.ArgumentParser(prog="python -m bmo3d.bench.cec2013", description=(__doc__ or "").partition("\n")[0])
    p.add_argument("--runs", type=int, default=25, help="runs (seeds) per function and algorithm (default 25)")
    p.add_argument("--functions", default=None, help="comma-separated function numbers (default: all twenty)")
    p.add_argument("--algorithms", default=",".join(ALGORITHMS), help="comma-separated: paper, niching, gso")
    p.add_argument("--budget-fraction", type=float, default=1.0, help="scale every budget (1: the competition's)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    if args.runs < 1:
        p.error(f"--runs: expected an integer >= 1, got {args.runs}")
    if not 0 < args.budget_fraction <= 1:
        p.error(f"--budget-fraction: expected a number in (0, 1], got {args.budget_fraction}")
    try:
        functions = None if args.functions is None else [int(v) for v in args.functions.split(",")]
    except ValueError:
        p.error(f"--functions: expected comma-separated numbers 1-20, got {args.functions!r}")
    if functions is not None and not all(1 <= i <= 20 for i in functions):
        p.error(f"--functions: expected comma-separated numbers 1-20, got {args.functions!r}")
    algorithms = tuple(args.algorithms.split(","))
    if not set(algorithms) <= set(ALGORITHMS):
        p.error(f"--algorithms: expected a comma-separated subset of {', '.join(ALGORITHMS)}, got {args.algorithms!r}")
    result = bench_cec2013(args.runs, functions, algorithms, args.budget_fraction, max(1, args.workers))
    print(json.dumps(result) if args.json else format_table(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
