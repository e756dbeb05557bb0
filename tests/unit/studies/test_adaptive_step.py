"""The adaptive step gets both the accuracy of small fixed steps and the capture speed of large ones."""

import pytest

from bmo3d.studies.adaptive_step import VARIANTS, adaptive_step_study, format_table


@pytest.mark.slow
def test_adaptive_step_is_accurate_and_fast():
    variants = [v for v in VARIANTS if v.name != "adaptive, shrink 0.5, no growth"]
    result = adaptive_step_study(seeds=range(10), iterations=500, variants=variants)
    rows = result["rows"]
    fixed = {k: r for k, r in rows.items() if not r["adaptive"]}
    ad = rows["adaptive"]
    best_distance = min(r["final_distance"] for r in fixed.values())
    fastest = min(r["capture_iterations"] for r in fixed.values())
    assert ad["final_distance"] <= 1.5 * best_distance
    assert ad["capture_iterations"] <= 1.5 * fastest
    assert ad["captured_all"] >= max(r["captured_all"] for r in fixed.values()) - 1
    table = format_table(result)
    assert table.count("\n") == len(variants) + 1 and "| adaptive |" in table
