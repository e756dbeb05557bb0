"""One run of a sweep, as a worker does it: the same JSON as ``bmo3d run --json`` (or
``bmo3d optimize --json``), wrapped in a record with status, error and wall time.

:func:`execute` never raises for a failing run: the exception becomes the record's ``error``. Both
engines call this one function, so their results are the same for the same run.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from typing import Any

from bmo3d.core.validate import parse_value
from bmo3d.sweep.grid import OPTIMIZE_KEYS, OPTIMIZE_PREFIX

#: Columns of every row before the parameters and the metrics.
META_COLUMNS = ["run_id", "run_key", "seed", "status", "error", "run_wall_s", "code"]

_CODE: str | None = None


def code_digest() -> str:
    """A short hash of the bmo3d sources and shipped missions this process runs: runs made with
    different code (a shared working tree edited during a sweep) show different digests."""
    global _CODE
    if _CODE is None:
        import hashlib
        from pathlib import Path

        from bmo3d.core.shipped import shipped_dir

        pkg = Path(__file__).resolve().parents[1]
        h = hashlib.sha1()
        # The same digest from a source tree and from a wheel: package code, then the shipped data.
        skip = {"sweep", "missions", "models", "web"}
        files = sorted(p for p in pkg.rglob("*.py") if not skip & set(p.relative_to(pkg).parts))
        files += sorted(shipped_dir("missions").glob("*.toml")) + sorted(shipped_dir("models").glob("*.xml"))
        for path in files:
            h.update(path.name.encode())
            h.update(path.read_bytes())
        _CODE = h.hexdigest()[:10]
    return _CODE


def _typed(key: str, text: str):
    value = parse_value(text)
    want = OPTIMIZE_KEYS[key]
    if want is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, want) or (want is int and isinstance(value, bool)):
        raise TypeError(f"{key}: expected {want.__name__}, got {text!r}")
    return value


def run_once(task: dict) -> dict:
    """The run's summary dict; raises whatever the run raises."""
    target, params, seed = task["target"], task["params"], task["seed"]
    if target.startswith(OPTIMIZE_PREFIX):
        from bmo3d.algorithm.optimize import optimize

        kwargs: dict[str, Any] = {k: _typed(k, v) for k, v in params.items()}  # checked against OPTIMIZE_KEYS
        if task.get("iterations") is not None:
            kwargs.setdefault("iterations", int(task["iterations"]))
        return optimize(target[len(OPTIMIZE_PREFIX) :], seed=seed, **kwargs).summary
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import run_mission

    overrides = [f"{k}={v}" for k, v in params.items()]
    if task.get("iterations") is not None:
        overrides.append(f"iterations={int(task['iterations'])}")
    overrides.append(f"seed={seed}")  # the field is built on load: for the run's seed, once
    summary = run_mission(load_mission(target, overrides), seed=seed).summary()
    # The sweep.* columns of earlier studies: the runner now measures them itself.
    sweep = {k: summary.get(k) for k in ("converged_s", "converged_iteration", "robot_distance_m")}
    return {**summary, "sweep": sweep}


def execute(task: dict) -> dict:
    """Run ``task`` (see :meth:`RunSpec.as_task`) and return its record; failures are recorded, not raised."""
    start = time.perf_counter()
    record = {k: task[k] for k in ("run_id", "key", "params", "seed")}
    record["code"] = code_digest()
    try:
        result, status, error, tb = run_once(task), "ok", "", ""
    except Exception as exc:  # noqa: BLE001 - any failure of a run is data for the sweep
        result, status = None, "failed"
        error = f"{type(exc).__name__}: {exc}".replace("\n", " ")
        tb = traceback.format_exc(limit=-8)
    record.update(
        status=status,
        error=error,
        run_wall_s=round(time.perf_counter() - start, 4),
        worker=f"{socket.gethostname()}:{os.getpid()}",
        result=result,
    )
    if tb:
        record["traceback"] = tb
    return record


def died_record(task: dict, message: str) -> dict:
    """The record of a run whose worker process died (or whose Ray task was lost)."""
    return {
        **{k: task[k] for k in ("run_id", "key", "params", "seed")},
        "status": "failed",
        "error": message,
        "run_wall_s": None,
        "worker": None,
        "result": None,
    }


def flatten(obj, prefix: str = "") -> dict:
    """``{"sources": [{"detected": True}]}`` -> ``{"sources.0.detected": True}``; scalars stay as they are."""
    if isinstance(obj, dict):
        items = obj.items()
    elif isinstance(obj, (list, tuple)):
        items = enumerate(obj)
    else:
        return {prefix: obj}
    out = {}
    for k, v in items:
        out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    if not out and prefix:
        out[prefix] = None  # an empty list or table still gets its column
    return out


def record_row(record: dict) -> dict:
    """One table row: run id and key, seed, status, error, wall time, ``set.<key>`` parameters, metrics."""
    row = {
        "run_id": record["run_id"],
        "run_key": record["key"],
        "seed": record["seed"],
        "status": record["status"],
        "error": record["error"],
        "run_wall_s": record["run_wall_s"],
        "code": record.get("code"),
    }
    for k, v in record["params"].items():
        row[f"set.{k}"] = parse_value(v)
    for k, v in flatten(record["result"] or {}).items():
        if k in row and row[k] != v:
            k = f"result.{k}"
        row.setdefault(k, v)
    return row
