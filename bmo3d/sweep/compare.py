"""Several planners on one mission over many seeds, reported as the source-seeking literature does.

Per run (:func:`run_row`): ``success`` (the mission's own success test at the end), the time of the
first detection of any source and of the last source's first detection (``None``: censored, never
within the run; on the fire mission per ignition, through merges and burn-out), the path length of
the working robots (mean) over their mean start distance to the nearest source, collisions and the
minimum separation (m).

Per planner (:func:`summarise`): the success rate with its 95% Wilson score interval; the median and
interquartile range of the two times, a censored run counted as an infinite time (a quantile past
the uncensored share is reported as ``None``, "not reached", with the censored count beside it);
the median path ratio; total collisions and the smallest separation. The runs execute on the sweep
engines (:func:`bmo3d.sweep.engines.run_engine`: a process pool, one fresh process per run, or Ray).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from bmo3d.sweep.engines import run_engine

#: The z of the 95% two-sided normal interval.
Z95 = 1.959964


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a proportion (E. B. Wilson, 1927): (low, high); (0, 1) with no runs."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def censored_quantiles(times: list[float | None], qs=(0.25, 0.5, 0.75)) -> list[float | None]:
    """Quantiles with censored runs (``None``) as infinite times; ``None`` where the quantile is censored."""
    if not times:
        return [None for _ in qs]
    x = np.sort(np.array([np.inf if t is None else float(t) for t in times]))
    out = []
    for q in qs:
        v = float(np.quantile(x, q, method="inverted_cdf"))
        out.append(v if math.isfinite(v) else None)
    return out


def run_row(task: dict) -> dict:
    """One run of ``task["mission"]`` with the planner ``task["planner"]`` and seed ``task["seed"]``: its row."""
    from bmo3d.algorithm import scoring
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    overrides = [f"planner.name={task['planner']}", f"seed={task['seed']}", *task.get("overrides", [])]
    m = load_mission(task["mission"], overrides)
    run = MissionRun(m, seed=task["seed"])
    dist = scoring.mission_distance(run.sphere)
    start = run.positions()
    sources = run.sources()
    prev, path = start, np.zeros(len(start))
    while not run.done:
        run.step_iteration()
        now = run.positions()
        path += np.where(run.alive, dist(now, prev), 0.0)
        prev = now
    s = run.summary()
    alive = run.alive
    ratio = None
    if sources is not None and len(sources):
        d0 = scoring.distances_to_peaks(start[alive], sources, dist).min(axis=1)
        ratio = float(path[alive].mean() / max(float(d0.mean()), 1e-9))
    # Per source; on a fire, per ignition (followed through merges and burn-out by its burn scar,
    # bmo3d.fields.fire_heat.time_to_detection), not per burning cluster, whose index renumbers.
    per_source = s["fire"]["ignitions"] if "fire" in s else s.get("sources", [])
    firsts = [_finite(src.get("first_detection_s")) for src in per_source]
    found = [t for t in firsts if t is not None]
    return {
        "mission": m.name,
        "planner": task["planner"],
        "seed": task["seed"],
        "success": bool(s.get("success", False)),
        "first_detection_s": min(found) if found else None,
        "all_sources_s": max(found) if firsts and len(found) == len(firsts) else None,
        "sources": len(firsts),
        "sources_detected": s.get("sources_detected"),
        "path_ratio": ratio,
        "collisions": s["collisions"],
        "min_separation_m": s["min_separation_m"],
        "sim_time_s": s["sim_time_s"],
    }


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _executed(task: dict) -> dict:
    """The engines' ``fn``: a row, or the run's error as a row (a failed run is data)."""
    try:
        return {"status": "ok", "worker": "", "row": run_row(task)}
    except Exception as exc:  # noqa: BLE001
        return {"status": "failed", "worker": "", "error": f"{type(exc).__name__}: {exc}", "row": None}


def compare(
    mission: str,
    planners: list[str],
    seeds: int,
    *,
    workers: int = 2,
    engine: str = "local",
    overrides: list[str] | None = None,
    progress=None,
    journal: str | Path | None = None,
) -> list[dict]:
    """Every planner on ``mission`` with seeds ``0..seeds-1``: the rows, in (planner, seed) order.

    ``journal``: a JSON-lines file each finished row is appended to; the runs it already holds are
    not run again (an interrupted comparison resumes)."""
    tasks = [
        {
            "mission": mission,
            "planner": p,
            "seed": s,
            "overrides": list(overrides or []),
            "run_id": f"{p}-{s}",
            "key": f"planner={p}",
            "params": {},
        }
        for p in planners
        for s in range(seeds)
    ]
    rows: dict[str, dict] = {}
    if journal is not None and Path(journal).exists():
        for line in Path(journal).read_text().splitlines():
            r = json.loads(line)
            if "success" in r:
                rows[f"{r['planner']}-{r['seed']}"] = r
    # seed-major: every planner advances together, so an interrupted comparison stays balanced
    todo = sorted((t for t in tasks if t["run_id"] not in rows), key=lambda t: t["seed"])
    for task, rec in run_engine(engine, todo, workers, fn=_executed) if todo else ():
        row = rec.get("row") if isinstance(rec, dict) else None
        rows[task["run_id"]] = row or {
            "mission": mission,
            "planner": task["planner"],
            "seed": task["seed"],
            "error": (rec or {}).get("error", "worker died"),
        }
        if journal is not None:
            with open(journal, "a") as f:
                f.write(json.dumps(rows[task["run_id"]]) + "\n")
        if progress is not None:
            progress(len(rows), len(tasks))
    return [rows[t["run_id"]] for t in tasks]


def summarise(rows: list[dict]) -> list[dict]:
    """One summary per planner (the module docstring), in the order the planners first appear."""
    out = []
    for p in dict.fromkeys(r["planner"] for r in rows):
        rs = [r for r in rows if r["planner"] == p and "success" in r]
        n, k = len(rs), sum(r["success"] for r in rs)
        lo, hi = wilson(k, n)
        first = [r["first_detection_s"] for r in rs]
        every = [r["all_sources_s"] for r in rs]
        ratios = [r["path_ratio"] for r in rs if r["path_ratio"] is not None]
        seps = [r["min_separation_m"] for r in rs if r["min_separation_m"] is not None]
        out.append(
            {
                "planner": p,
                "runs": n,
                "failed_runs": sum(1 for r in rows if r["planner"] == p and "success" not in r),
                "success_rate": k / n if n else None,
                "success_ci95": [lo, hi],
                "first_detection_s": censored_quantiles(first),
                "first_detection_censored": sum(t is None for t in first),
                "all_sources_s": censored_quantiles(every),
                "all_sources_censored": sum(t is None for t in every),
                "path_ratio_median": float(np.median(ratios)) if ratios else None,
                "collisions": sum(r["collisions"] for r in rs),
                "min_separation_m": min(seps) if seps else None,
            }
        )
    return out


def _q(v: list[float | None]) -> str:
    f = ["-" if x is None else f"{x:.1f}" for x in v]
    return f"{f[1]} [{f[0]}, {f[2]}]"


def table(summary: list[dict]) -> str:
    """A Markdown table of :func:`summarise`'s output."""
    lines = [
        "| planner | runs | success (95% Wilson) | first detection s, median [IQR] (censored) "
        "| all sources s, median [IQR] (censored) | path / start distance | collisions | min separation m |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        rate = "-" if s["success_rate"] is None else f"{s['success_rate']:.2f}"
        lo, hi = s["success_ci95"]
        sep = "-" if s["min_separation_m"] is None else f"{s['min_separation_m']:.3f}"
        ratio = "-" if s["path_ratio_median"] is None else f"{s['path_ratio_median']:.2f}"
        lines.append(
            f"| {s['planner']} | {s['runs']} | {rate} [{lo:.2f}, {hi:.2f}] "
            f"| {_q(s['first_detection_s'])} ({s['first_detection_censored']}) "
            f"| {_q(s['all_sources_s'])} ({s['all_sources_censored']}) | {ratio} | {s['collisions']} | {sep} |"
        )
    return "\n".join(lines)


def figure(rows: list[dict], summary: list[dict], path: str | Path, title: str = "") -> Path:
    """Success rates with their Wilson intervals, and the times to first detection (censored runs at the top)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [s["planner"] for s in summary]
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    rates = [s["success_rate"] or 0.0 for s in summary]
    err = np.array([[r - s["success_ci95"][0], s["success_ci95"][1] - r] for r, s in zip(rates, summary, strict=True)])
    a.bar(names, rates, yerr=err.T, capsize=4, color="#4477aa")
    a.set_ylim(0, 1.05)
    a.set_ylabel("success rate (95% Wilson)")
    top = max([r["sim_time_s"] for r in rows if "sim_time_s" in r] or [1.0])
    for i, p in enumerate(names):
        t = [r["first_detection_s"] for r in rows if r["planner"] == p and "success" in r]
        y = [top if v is None else v for v in t]
        if not y:  # every run of this planner failed: nothing to draw
            continue
        x = i + np.linspace(-0.25, 0.25, len(y)) if len(y) > 1 else np.array([float(i)])
        b.scatter(x, y, s=10, c=["#cc3311" if v is None else "#228833" for v in t])
    b.axhline(top, color="0.6", lw=0.8, ls="--")
    b.set_xticks(range(len(names)), names)
    b.set_ylabel("first detection (s); red: censored")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_parquet(rows: list[dict], path: str | Path) -> Path:
    """The rows as a Parquet table (pyarrow, the ``sweep`` extra)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    keys = list(dict.fromkeys(k for r in rows for k in r))
    pq.write_table(pa.table({k: [r.get(k) for r in rows] for k in keys}), Path(path))
    return Path(path)
