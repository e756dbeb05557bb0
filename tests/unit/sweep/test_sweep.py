"""bmo3d sweep / report: engines agree, failures are recorded, resume runs only what is missing, the lock."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest
from helpers import ROOT

from bmo3d.cli.app import main
from bmo3d.core.errors import BmoInputError
from bmo3d.sweep import SweepSpec, make_report, parse_grid, run_sweep
from bmo3d.sweep.report import load_rows
from bmo3d.sweep.task import execute, flatten

FAST = SweepSpec("optimize:three-peaks", {"agents": ["6", "12"], "algorithm": ["bmo", "gso"]}, seeds=2, iterations=30)


def crash_on_seven(task: dict) -> dict:
    """A per-run function whose worker process dies for agents=7 (imported by the spawned workers)."""
    if task["params"].get("agents") == "7":
        os._exit(3)
    return execute(task)


def _comparable(folder) -> list[dict]:
    """Rows without the wall times, which are the only things that may differ between engines."""
    _, _, rows = load_rows(folder)
    return [{k: v for k, v in r.items() if not k.endswith("wall_s")} for r in rows]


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


@pytest.mark.slow
def test_resume_after_killing_the_sweep_process(tmp_path):
    out = tmp_path / "s"
    cmd = [
        sys.executable,
        "-m",
        "bmo3d",
        "sweep",
        "bflybot_one_lamp",
        "--grid",
        "bmo.step_size=0.1",
        "--seeds",
        "6",
        "--iterations",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
        "--json",
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "runs").glob("*.json"))) < 2:
        time.sleep(0.05)
    proc.kill()
    proc.wait()
    done = len(list((out / "runs").glob("*.json")))
    assert 2 <= done < 6, "the sweep finished before it could be interrupted"
    assert (out / ".lock").exists()  # left behind by the killed sweep: stale, taken over
    result = run_sweep(
        SweepSpec("bflybot_one_lamp", {"bmo.step_size": ["0.1"]}, 6, 2), out, workers=1, resume=True, progress=False
    )
    assert (result.ran, result.skipped, result.ok) == (6 - done, done, 6)
    assert not (out / ".lock").exists()


def test_lock_refuses_a_second_sweep_and_stale_locks_are_taken_over(tmp_path, capsys):
    out = tmp_path / "s"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".lock").write_text(f"{holder.pid} {os.uname().nodename}\n")
        rc = main(["sweep", "optimize:three-peaks", "--grid", "agents=6", "--seeds", "1", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1
        assert f"another sweep (PID {holder.pid}" in err
    finally:
        holder.kill()
        holder.wait()
    result = run_sweep(SweepSpec("optimize:three-peaks", {"agents": ["6"]}, 1, 10), out, progress=False)
    assert result.ok == 1 and not (out / ".lock").exists()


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


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'bmo3d[ray]')")
    from bmo3d.sweep.engines import _package_root

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        logging_level="ERROR",
        object_store_memory=128 * 1024**2,
        runtime_env={"env_vars": {"PYTHONPATH": _package_root(), "OMP_NUM_THREADS": "1"}},
    )
    yield ray
    ray.shutdown()


def test_local_and_ray_give_the_same_table(tmp_path, local_ray):
    for name, spec in [
        ("opt", FAST),
        ("lamp", SweepSpec("bflybot_one_lamp", {"bmo.step_size": ["0.05", "0.2"]}, 2, 3)),
    ]:
        local = run_sweep(spec, tmp_path / f"{name}-local", workers=2, engine="local", progress=False)
        ray = run_sweep(spec, tmp_path / f"{name}-ray", workers=2, engine="ray", progress=False)
        assert local.ok == ray.ok == len(spec.runs())
        assert _comparable(tmp_path / f"{name}-local") == _comparable(tmp_path / f"{name}-ray")


def test_report_of_a_seeds_only_sweep(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepSpec("optimize:three-peaks", {}, 3, 50), out, workers=2, progress=False, fresh=False)
    assert "<img src='data:image/png;base64," in make_report(out).read_text()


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


def ppid_and_execute(task: dict) -> dict:
    """``execute`` plus the worker's parent process and whether the simulator was already imported."""
    warm = "bmo3d.mission.run" in sys.modules
    return {**execute(task), "ppid": os.getppid(), "warm": warm}


def test_fresh_local_workers_are_new_processes_from_a_warm_server_and_run_as_bmo3d_run():
    """Each run gets its own process, on Linux forked from one server that loaded the simulator (not
    the sweep's own process), and its summary is, bit for bit, that of ``bmo3d run`` in a new interpreter."""
    from bmo3d.sweep.engines import run_local

    spec = SweepSpec("bflybot_one_lamp", {}, seeds=3, iterations=2)
    records = [rec for _, rec in run_local([r.as_task() for r in spec.runs()], 2, fn=ppid_and_execute)]
    assert all(r["status"] == "ok" for r in records), records
    assert len({r["worker"] for r in records}) == 3  # one process per run
    if sys.platform.startswith("linux"):  # elsewhere the workers are spawned, cold
        assert all(r["warm"] for r in records)
        assert len({r["ppid"] for r in records}) == 1 and records[0]["ppid"] != os.getpid()  # the fork server
    for r in records:
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "bmo3d",
                "run",
                "bflybot_one_lamp",
                "--seed",
                str(r["seed"]),
                "--set",
                "iterations=2",
                "--json",
            ],
            capture_output=True,
            text=True,
            timeout=300,
            env=dict(os.environ, PYTHONPATH=str(ROOT)),
        )
        cli = json.loads(out.stdout)
        same = {k: v for k, v in r["result"].items() if k in cli and k != "wall_s"}
        assert same == {k: v for k, v in cli.items() if k != "wall_s"}
