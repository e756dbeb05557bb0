"""bmo3d sweep / report in-process: grids, failures recorded, worker deaths, resume, the lock, the report."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from sweep_kit import FAST

from bmo3d.cli.app import main
from bmo3d.core.errors import BmoInputError
from bmo3d.sweep import SweepSpec, make_report, parse_grid, run_sweep
from bmo3d.sweep.report import load_rows
from bmo3d.sweep.store import SweepLock
from bmo3d.sweep.task import execute, flatten


def crash_on_seven(task: dict) -> dict:
    """A per-run function whose worker process dies for agents=7 (imported by the spawned workers)."""
    if task["params"].get("agents") == "7":
        os._exit(3)
    return execute(task)


def test_flatten_and_grid_parsing():
    assert flatten({"a": [{"b": 1}, {"b": 2}], "c": {"d": None}}) == {"a.0.b": 1, "a.1.b": 2, "c.d": None}
    assert parse_grid(["x=1,2", "y=[1,2],[3,4]"]) == {"x": ["1", "2"], "y": ["[1,2]", "[3,4]"]}
    for bad in (["x"], ["x="], ["x=1,,2"], ["x=1", "x=2"], ["x=1,1"]):
        with pytest.raises(BmoInputError, match="--grid"):
            parse_grid(bad)
    runs = FAST.runs()
    assert len(runs) == 8 and [r.seed for r in runs[:2]] == [0, 1]
    assert runs[0].key == "agents=6,algorithm=bmo,seed=0,iterations=30"


def test_bad_grid_key_is_one_line(capsys):
    assert main(["sweep", "optimize:three-peaks", "--grid", "foo=1,2"]) == 2
    assert capsys.readouterr().err.startswith("bmo3d: --grid foo: not a parameter of optimize")
    assert main(["sweep", "bflybot_one_lamp", "--grid", "bmo.stepsize=0.1"]) == 2
    assert "--grid bmo.stepsize:" in capsys.readouterr().err


def test_ray_missing_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(BmoInputError, match=r"pip install 'bmo3d\[ray\]'"):
        run_sweep(FAST, tmp_path / "s", engine="ray")


@pytest.mark.slow
def test_failing_run_is_recorded_and_the_rest_finish(tmp_path, capsys):
    out = tmp_path / "s"
    rc = main(
        [
            "sweep",
            "optimize:three-peaks",
            "--grid",
            "agents=1,6",
            "--seeds",
            "2",
            "--iterations",
            "20",
            "--workers",
            "2",
            "--out",
            str(out),
            "--json",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["total"], summary["ok"], summary["failed"]) == (4, 2, 2)
    _, columns, rows = load_rows(out)
    assert [r["status"] for r in rows] == ["failed", "failed", "ok", "ok"]
    assert "expected an integer >= 2" in rows[0]["error"]
    assert rows[2]["peaks_total"] == 3 and rows[2]["set.agents"] == 6
    assert {"run_id", "run_key", "seed", "status", "error", "run_wall_s", "agents_per_peak.0"} <= set(columns)
    assert len(list((out / "runs").glob("*.json"))) == 4
    assert (out / "results.csv").read_text().count("\n") == 5
    pq = pytest.importorskip("pyarrow.parquet", reason="pyarrow not installed: no Parquet table")
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 4 and table.column("status").to_pylist() == ["failed", "failed", "ok", "ok"]


def test_worker_death_is_recorded_and_the_rest_finish(tmp_path):
    spec = SweepSpec("optimize:three-peaks", {"agents": ["6", "7", "8"]}, seeds=2, iterations=10)
    result = run_sweep(spec, tmp_path / "s", workers=2, fn=crash_on_seven, progress=False)
    assert (result.ok, result.failed) == (4, 2)
    _, _, rows = load_rows(tmp_path / "s")
    dead = [r for r in rows if r["status"] == "failed"]
    assert [r["set.agents"] for r in dead] == [7, 7]
    assert all(r["error"] == "worker process died (exit code 3)" for r in dead)


def test_resume_after_a_partial_sweep_runs_only_the_missing(tmp_path):
    out = tmp_path / "s"
    first = run_sweep(FAST, out, workers=2, progress=False)
    assert first.ran == 8
    records = sorted((out / "runs").glob("*.json"))
    for p in records[:3]:  # as if the sweep had been interrupted before these three
        p.unlink()
    kept = {p.name: p.read_text() for p in records[3:]}
    with pytest.raises(BmoInputError, match="already holds a sweep; add --resume"):
        run_sweep(FAST, out, progress=False)
    again = run_sweep(FAST, out, workers=2, resume=True, progress=False)
    assert (again.ran, again.skipped, again.ok) == (3, 5, 8)
    assert {p.name: p.read_text() for p in records[3:]} == kept  # done runs were not run again
    other = SweepSpec(FAST.target, FAST.grid, seeds=3, iterations=30)
    with pytest.raises(BmoInputError, match="was swept with"):
        run_sweep(other, out, resume=True, progress=False)


def test_lock_refuses_a_second_sweep_and_is_free_once_its_holder_dies(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    hold = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from bmo3d.sweep.store import SweepLock\n"
        "lock = SweepLock(Path(sys.argv[1]))\n"
        "lock.acquire()\n"
        "print('held', flush=True)\n"
        "time.sleep(60)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", hold, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        rc = main(["sweep", "optimize:three-peaks", "--grid", "agents=6", "--seeds", "1", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1
        assert f"another sweep (PID {holder.pid}" in err
        with pytest.raises(BmoInputError):  # nor can this process take it
            SweepLock(out).acquire()
    finally:
        holder.kill()  # no chance to clean up: the kernel releases its lock
        holder.wait()
    result = run_sweep(SweepSpec("optimize:three-peaks", {"agents": ["6"]}, 1, 10), out, progress=False)
    assert result.ok == 1


def test_report_has_plots_and_tables(tmp_path):
    out = tmp_path / "s"
    run_sweep(
        SweepSpec("optimize:three-peaks", {"agents": ["6", "20"], "algorithm": ["bmo", "gso"]}, 2, 200),
        out,
        workers=2,
        progress=False,
    )
    path = make_report(out, png_dir=tmp_path / "png")
    text = path.read_text()
    assert text.count("<img src='data:image/png;base64,") >= 2
    assert "mean_distance_to_peak" in text and "<table>" in text
    assert (tmp_path / "png" / "mean_distance_to_peak.png").stat().st_size > 1000
    assert main(["report", str(out), "--json"]) == 0


def test_report_of_a_seeds_only_sweep(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepSpec("optimize:three-peaks", {}, 3, 50), out, workers=2, progress=False, fresh=False)
    assert "<img src='data:image/png;base64," in make_report(out).read_text()
