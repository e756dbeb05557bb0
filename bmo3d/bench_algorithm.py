"""Speed of the BMO engine: ms per iteration, peak memory, and the ratio to a plain loop version."""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

from bmo3d import bmo
from bmo3d.reference import iteration_loop


def _state(n: int, dim: int, seed: int):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-3, 3, (n, dim))
    f = np.exp(-np.sum(x**2, axis=1))  # a smooth 3-D bump: many Bflies qualify as l-mates
    uv = rng.uniform(0, 10, n)
    return uv, f, x


def vectorised_iteration(uv, f, x, b1=0.3, b2=25.0, step=0.005):
    uv = bmo.update_uv(uv, f, b1, b2)
    m = bmo.select_lmates(uv, f, x)
    return uv, m, bmo.move(x, m, step)


def time_iteration(n: int, dim: int = 3, repeats: int | None = None, seed: int = 0) -> dict:
    """Median ms per vectorised iteration and peak traced memory (MB) of one iteration."""
    uv, f, x = _state(n, dim, seed)
    repeats = repeats or (20 if n <= 1000 else 3 if n <= 10_000 else 1)
    vectorised_iteration(uv, f, x)  # warm-up (thread pool, allocations)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        vectorised_iteration(uv, f, x)
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    vectorised_iteration(uv, f, x)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"agents": n, "dim": dim, "ms_per_iteration": 1000 * float(np.median(times)), "peak_mb": peak / 2**20}


def loop_ratio(n: int = 200, dim: int = 3, seed: int = 0) -> dict:
    """Plain-loop and vectorised time of the same iteration, side by side; also checks they agree."""
    uv, f, x = _state(n, dim, seed)
    t0 = time.perf_counter()
    _, m_loop, x_loop = iteration_loop(uv, f, x, 0.3, 25.0, 0.005)
    loop_s = time.perf_counter() - t0
    vec = []
    for _ in range(20):
        t0 = time.perf_counter()
        _, m_vec, x_vec = vectorised_iteration(uv, f, x)
        vec.append(time.perf_counter() - t0)
    vec_s = float(np.median(vec))
    return {"agents": n, "loop_ms": 1000 * loop_s, "vectorised_ms": 1000 * vec_s, "speedup": loop_s / vec_s,
            "identical_lmates": bool(np.array_equal(m_loop, m_vec))}


def bench_algorithm(counts=(100, 1000, 10_000, 20_000)) -> dict:
    return {"iterations": [time_iteration(n) for n in counts], "loop_comparison": loop_ratio()}


def format_bench(result: dict) -> str:
    from bmo3d.table import format_table

    rows = [(r["agents"], r["dim"], r["ms_per_iteration"], r["peak_mb"]) for r in result["iterations"]]
    c = result["loop_comparison"]
    return (format_table(["agents", "D", "ms/iteration", "peak MB"], rows) + "\n\n"
            + format_table(["loop vs vectorised", "agents", "loop ms", "vectorised ms", "speedup", "same l-mates"],
                           [("one iteration", c["agents"], c["loop_ms"], c["vectorised_ms"], c["speedup"],
                             c["identical_lmates"])]))
