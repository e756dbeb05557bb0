"""Sweeps as processes: a killed sweep resumed, and fresh workers that give, bit for bit, what bmo3d run gives in a
new interpreter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest
from helpers import ROOT

from bmo3d.sweep import SweepSpec, run_sweep
from bmo3d.sweep.task import execute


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
    # the killed sweep's lock went with its process: nothing stale to take over
    result = run_sweep(
        SweepSpec("bflybot_one_lamp", {"bmo.step_size": ["0.1"]}, 6, 2), out, workers=1, resume=True, progress=False
    )
    assert (result.ran, result.skipped, result.ok) == (6 - done, done, 6)
    assert not (out / ".lock.pid").exists()


def ppid_and_execute(task: dict) -> dict:
    """``execute`` plus the worker's parent process and whether the simulator was already imported."""
    warm = "bmo3d.mission.run" in sys.modules
    return {**execute(task), "ppid": os.getppid(), "warm": warm}


@pytest.mark.slow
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
