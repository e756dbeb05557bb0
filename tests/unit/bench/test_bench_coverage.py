"""bmo3d bench coverage: its fields know their peaks, and the quick run covers every function and algorithm."""

from __future__ import annotations

import numpy as np

from bmo3d.bench.coverage import Himmelblau, bench_coverage, cases


def test_bench_coverage_fields_know_their_peaks():
    for case in cases():
        f = case.make()
        p = f.peaks()
        assert p is not None and len(p) > 0
        gap = np.min([np.linalg.norm(a - b) for i, a in enumerate(p) for b in p[i + 1 :]]) if len(p) > 1 else np.inf
        assert case.radius < gap / 2, case.name
    h = Himmelblau()
    assert np.allclose(h.value(h.peaks()), 200.0, atol=1e-9)


def test_bench_coverage_quick_runs_every_function_and_algorithm():
    r = bench_coverage(quick=True, algorithms=("paper", "niching"))
    assert {row["function"] for row in r["rows"]} == {c.name for c in cases()}
    assert set(r["mean"]) == {"paper", "niching"}
    for row in r["rows"]:
        assert row["evaluations"] == row["agents"] * (
            cases_by_name()[row["function"]].budget // 10 // row["agents"] + 1
        )


def cases_by_name():
    return {c.name: c for c in cases()}
