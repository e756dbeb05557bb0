"""Speed of the BMO engine: ms per iteration, peak memory, and the ratio to a plain loop version."""

from __future__ import annotations

import json
import subprocess
import sys
import time
import tracemalloc

import numpy as np

from bmo3d.algorithm import bmo
from bmo3d.algorithm.reference import iteration_loop


def _state(n: int, dim: int, seed: int):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, dim))
    f = np.exp(-np.sum(x**2, axis=1))  # a smooth 3-D bump: many Bflies qualify as l-mates
    uv = rng.uniform(0, 10, n)
    return uv, f, x


def vectorised_iteration(uv, f, x, b1=0.3, b2=25.0, step=0.005, radius=None):
    uv = bmo.update_uv(uv, f, b1, b2)
    m = bmo.select_lmates(uv, f, x, radius=radius)
    return uv, m, bmo.move(x, m, step)


def time_iteration(
    n: int, dim: int = 3, repeats: int | None = None, seed: int = 0, radius: float | None = None, traced: bool = True
) -> dict:
    """Median ms per iteration (with the spread of the repeats) and peak traced memory (MB) of one.

    Traced memory counts numpy's allocations, not the compiled kernels' own buffers: see
    :func:`peak_rss` for the whole process.
    """
    uv, f, x = _state(n, dim, seed)
    repeats = repeats or (20 if n <= 1000 else 5)
    vectorised_iteration(uv, f, x, radius=radius)  # warm-up (compiled kernels loaded, allocations)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        vectorised_iteration(uv, f, x, radius=radius)
        times.append(time.perf_counter() - t0)
    row = {
        "agents": n,
        "dim": dim,
        "radius": radius,
        "ms_per_iteration": 1000 * float(np.median(times)),
        "ms_min": 1000 * float(np.min(times)),
        "ms_max": 1000 * float(np.max(times)),
        "repeats": repeats,
    }
    if radius is not None:
        lists = bmo._neighbour_lists(np.asarray(x, dtype=float), radius)
        row["mean_neighbours"] = None if lists is None else lists[1].shape[0] / n
    if traced:
        tracemalloc.start()
        vectorised_iteration(uv, f, x, radius=radius)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        row["peak_mb"] = peak / 2**20
    return row


def _rss_child(n: int, dim: int, radius: float | None) -> None:
    """In a fresh process: RSS after imports and one warm-up at N = 2, then peak RSS of one iteration."""
    import resource

    def rss_mb():
        # VmHWM: this process image's own peak. ru_maxrss would not do: it carries the parent's
        # RSS across fork and exec (a child of the `bmo3d` command read ~300 MB before any work).
        try:
            with open("/proc/self/status") as status:
                for line in status:
                    if line.startswith("VmHWM:"):
                        return int(line.split()[1]) / 1024
        except OSError:
            pass
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux

    vectorised_iteration(*_state(2, dim, 0), radius=radius)
    base = rss_mb()
    uv, f, x = _state(n, dim, 0)
    vectorised_iteration(uv, f, x, radius=radius)
    print(json.dumps({"agents": n, "dim": dim, "radius": radius, "rss_before_mb": base, "peak_rss_mb": rss_mb()}))


def peak_rss(n: int = 20_000, dim: int = 3, radius: float | None = None) -> dict:
    """Peak resident memory of a fresh Python process running one iteration at N (with numpy,
    scipy and the compiled kernels loaded: ``rss_before_mb`` is that floor)."""
    code = f"from bmo3d.bench.algorithm import _rss_child; _rss_child({n}, {dim}, {radius!r})"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def loop_ratio(n: int = 200, dim: int = 3, seed: int = 0) -> dict:
    """Plain-loop and vectorised time of the same iteration, side by side; also checks they agree."""
    uv, f, x = _state(n, dim, seed)
    t0 = time.perf_counter()
    _, m_loop, _ = iteration_loop(uv, f, x, 0.3, 25.0, 0.005)
    loop_s = time.perf_counter() - t0
    _, m_vec, _ = vectorised_iteration(uv, f, x)  # warm-up; the same l-mates every call
    vec = []
    for _ in range(20):
        t0 = time.perf_counter()
        vectorised_iteration(uv, f, x)
        vec.append(time.perf_counter() - t0)
    vec_s = float(np.median(vec))
    return {
        "agents": n,
        "loop_ms": 1000 * loop_s,
        "vectorised_ms": 1000 * vec_s,
        "speedup": loop_s / vec_s,
        "identical_lmates": bool(np.array_equal(m_loop, m_vec)),
    }


def bench_algorithm(counts=(100, 1000, 10_000, 20_000), radius_rows=((100_000, 0.25),), rss_agents=20_000) -> dict:
    """Global iterations at ``counts``; ``radius_rows`` (N, radius) with a radio range (0.25 in
    [-3, 3]^3 gives about 29 neighbours at N = 100 000); peak RSS of a fresh process at ``rss_agents``."""
    import numba

    result = {
        "iterations": [time_iteration(n) for n in counts],
        "radius_iterations": [time_iteration(n, radius=r, traced=False) for n, r in radius_rows],
        "loop_comparison": loop_ratio(),
        "threads": numba.get_num_threads(),
    }
    if rss_agents:
        result["memory"] = peak_rss(rss_agents)
    return result


def format_bench(result: dict) -> str:
    from bmo3d.core.table import format_table

    rows = [
        (r["agents"], r["dim"], "global", r["ms_per_iteration"], f"{r['ms_min']:.4g}-{r['ms_max']:.4g}", r["peak_mb"])
        for r in result["iterations"]
    ]
    rows += [
        (
            r["agents"],
            r["dim"],
            f"{r['radius']:g} (~{r['mean_neighbours'] or 0:.0f} neighbours)",
            r["ms_per_iteration"],
            f"{r['ms_min']:.4g}-{r['ms_max']:.4g}",
            "",
        )
        for r in result.get("radius_iterations", [])
    ]
    text = format_table(["agents", "D", "radius", "ms/iteration", "min-max", "peak traced MB"], rows)
    if "memory" in result:
        m = result["memory"]
        text += (
            f"\n\npeak RSS, one iteration at N = {m['agents']} in a fresh process: {m['peak_rss_mb']:.0f} MB"
            f" ({m['rss_before_mb']:.0f} MB after imports)"
        )
    c = result["loop_comparison"]
    return (
        text
        + f"\n({result.get('threads', '?')} kernel threads)\n\n"
        + format_table(
            ["loop vs vectorised", "agents", "loop ms", "vectorised ms", "speedup", "same l-mates"],
            [("one iteration", c["agents"], c["loop_ms"], c["vectorised_ms"], c["speedup"], c["identical_lmates"])],
        )
    )
