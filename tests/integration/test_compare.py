"""bmo3d compare: the statistics (Wilson interval, censored quantiles) and a small run end to end."""

import json

import pytest

from bmo3d.cli import main
from bmo3d.sweep.compare import censored_quantiles, run_row, summarise, table, wilson


def test_wilson_interval_matches_the_textbook_values():
    lo, hi = wilson(8, 10)  # Wilson 95%: 0.4902 .. 0.9433 (Newcombe 1998, Table I)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)
    assert wilson(0, 30)[0] == 0.0 and wilson(30, 30)[1] == 1.0 and wilson(0, 0) == (0.0, 1.0)


def test_censored_runs_count_as_never():
    assert censored_quantiles([1.0, 2.0, 3.0, None]) == [1.0, 2.0, 3.0]
    assert censored_quantiles([1.0, None, None, None]) == [1.0, None, None]  # the median is not reached


def test_rows_and_their_summary():
    rows = [
        run_row({"mission": "sphere_north_pole", "planner": p, "seed": k, "overrides": ["iterations=20"]})
        for p in ("bmo", "pso")
        for k in (0, 1)
    ]
    s = summarise(rows)
    assert [x["planner"] for x in s] == ["bmo", "pso"] and [x["runs"] for x in s] == [2, 2]
    assert all(0 <= x["success_ci95"][0] <= x["success_ci95"][1] <= 1 for x in s)
    assert all(r["path_ratio"] is not None and r["path_ratio"] >= 0 and r["collisions"] == 0 for r in rows)
    assert "| bmo | 2 |" in table(s)


def test_the_command_writes_table_figure_and_parquet(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main(
        [
            "compare",
            "sphere_north_pole",
            "--planners",
            "gso",
            "--seeds",
            "1",
            "--workers",
            "1",
            "--set",
            "iterations=10",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert [p["planner"] for p in summary["planners"]] == ["gso"] and summary["planners"][0]["runs"] == 1
    assert {f.name for f in out.iterdir()} == {"rows.parquet", "rows.jsonl", "summary.json", "table.md", "compare.png"}


def test_an_unknown_planner_is_one_line(capsys):
    assert main(["compare", "sphere_north_pole", "--planners", "bmo,annealing", "--seeds", "1"]) == 2
    err = capsys.readouterr().err
    assert "annealing" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
