"""bmo3d bench sweep: its table."""

from __future__ import annotations


def test_bench_table_format():
    from bmo3d.bench.sweep import format_table

    text = format_table(
        {
            "mission": "m",
            "throughput": [{"workers": 1, "runs": 8, "wall_s": 1.0, "mean_run_s": 0.1, "runs_per_min": 480.0}],
            "overhead": [{"engine": "local", "workers": "reused", "startup_s": 0.3, "overhead_per_run_ms": 2.0}],
        }
    )
    assert "runs/min" in text and "480" in text and "overhead per run (ms)" in text
