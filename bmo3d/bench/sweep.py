"""``bmo3d bench sweep``: runs per minute of a small mission with 1 and 2 local workers, and what each
engine adds (start-up once, then overhead per run; with a fresh worker process per run, the default, and
with reused workers) measured with near-empty runs. Figures on a shared machine vary with its load."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from bmo3d.core.table import format_table as _format
from bmo3d.sweep.core import run_sweep
from bmo3d.sweep.grid import SweepSpec
from bmo3d.sweep.report import load_rows

MISSION = "bflybot_one_lamp"
MISSION_ITERATIONS = 5
MISSION_RUNS = 8
TINY = "optimize:three-peaks"  # agents=2, iterations=1: a run of about a millisecond
TINY_RUNS = 21


def _sweep(spec: SweepSpec, workers: int, engine: str, fresh: bool = True) -> tuple[float, float]:
    """(wall time of the whole sweep, sum of the runs' own wall times) in seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "s"
        start = time.perf_counter()
        result = run_sweep(spec, out, workers=workers, engine=engine, progress=False, fresh=fresh)
        wall = time.perf_counter() - start
        if result.failed:
            raise RuntimeError(f"bench sweep: {result.errors[0]}")
        _, _, rows = load_rows(out)
        return wall, sum(r["run_wall_s"] or 0.0 for r in rows)


def _overhead(engine: str, fresh: bool) -> dict:
    one, one_runs = _sweep(SweepSpec(TINY, {"agents": ["2"]}, 1, 1), 1, engine, fresh)
    many, many_runs = _sweep(SweepSpec(TINY, {"agents": ["2"]}, TINY_RUNS, 1), 1, engine, fresh)
    per_run = (many - one - (many_runs - one_runs)) / (TINY_RUNS - 1)
    return {
        "engine": engine,
        "workers": "fresh per run" if fresh else "reused",
        "startup_s": round(one - one_runs, 3),
        "overhead_per_run_ms": round(1000 * per_run, 2),
    }


def bench_sweep() -> dict:
    """``{"mission": ..., "throughput": [{workers, runs, wall_s, runs_per_min}], "overhead": [...]}``."""
    spec = SweepSpec(MISSION, {}, MISSION_RUNS, MISSION_ITERATIONS)
    throughput = []
    for workers in (1, 2):
        wall, run_s = _sweep(spec, workers, "local")
        throughput.append(
            {
                "workers": workers,
                "runs": MISSION_RUNS,
                "wall_s": round(wall, 2),
                "mean_run_s": round(run_s / MISSION_RUNS, 3),
                "runs_per_min": round(60 * MISSION_RUNS / wall, 1),
            }
        )
    overhead = [_overhead("local", True), _overhead("local", False)]
    try:
        import ray  # noqa: F401

        overhead += [_overhead("ray", True), _overhead("ray", False)]
    except ImportError:
        overhead.append(
            {
                "engine": "ray",
                "workers": "-",
                "startup_s": None,
                "overhead_per_run_ms": None,
                "note": "ray not installed",
            }
        )
    return {"mission": f"{MISSION} --iterations {MISSION_ITERATIONS}", "throughput": throughput, "overhead": overhead}


def format_table(result: dict) -> str:
    a = _format(
        ["workers", "runs", "wall (s)", "mean run (s)", "runs/min"],
        [(t["workers"], t["runs"], t["wall_s"], t["mean_run_s"], t["runs_per_min"]) for t in result["throughput"]],
    )
    b = _format(
        ["engine", "workers", "start-up (s)", "overhead per run (ms)"],
        [(o["engine"], o["workers"], o["startup_s"], o["overhead_per_run_ms"]) for o in result["overhead"]],
    )
    return f"local engine, {result['mission']}:\n{a}\n\nengine overhead (near-empty runs, 1 worker):\n{b}"
