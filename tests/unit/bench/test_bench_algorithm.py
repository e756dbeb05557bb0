"""bmo3d bench algorithm: the iteration timings and the plain-loop comparison, on small swarms."""

import pytest


@pytest.mark.slow
def test_bench_algorithm_small(monkeypatch):
    from bmo3d.bench.algorithm import bench_algorithm, format_bench

    r = bench_algorithm(counts=(100, 500))
    assert [x["agents"] for x in r["iterations"]] == [100, 500]
    c = r["loop_comparison"]
    assert c["identical_lmates"] is True and c["agents"] == 200
    assert "ms/iteration" in format_bench(r)
