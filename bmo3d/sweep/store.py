"""A sweep's folder: the lock, the spec, one JSON record per run, and the results table.

::

    DIR/.lock            the kernel lock of the sweep writing here (released when its process ends)
    DIR/.lock.pid        its PID and host
    DIR/sweep.json       the spec (target, grid, seeds, iterations) and how it was run
    DIR/runs/<hash>.json one record per run: key, params, seed, status, error, run_wall_s, result
    DIR/results.csv      one row per run, sorted by run_id (also results.parquet when pyarrow is there)
"""

from __future__ import annotations

import csv
import json
import os
import socket
from pathlib import Path

import filelock

from bmo3d.core.errors import BmoInputError
from bmo3d.sweep.task import META_COLUMNS, record_row

LOCK = ".lock"
SPEC = "sweep.json"
RUNS = "runs"


class SweepLock:
    """``with SweepLock(dir):`` - refuses (BmoInputError) while another process holds ``dir/.lock``.

    The lock is the kernel's (``filelock``: ``flock`` on ``dir/.lock``), so it is released when its
    process ends, however it ends: a crashed or killed sweep leaves nothing to take over, and two
    sweeps cannot both take it. ``dir/.lock.pid`` says who holds it, for the message."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / LOCK
        self.owner = Path(folder) / (LOCK + ".pid")
        self._lock = filelock.FileLock(str(self.path))

    @property
    def held(self) -> bool:
        return self._lock.is_locked

    def acquire(self) -> None:
        try:
            self._lock.acquire(timeout=0)
        except filelock.Timeout:
            try:
                who = self.owner.read_text().strip() or "unknown"
            except OSError:
                who = "unknown"
            pid, _, host = who.partition(" ")
            raise BmoInputError(
                f"--out {self.path.parent}: another sweep (PID {pid} on {host or 'this machine'}) is writing "
                f"here; wait for it to finish"
            ) from None
        self.owner.write_text(f"{os.getpid()} {socket.gethostname()}\n")

    def release(self) -> None:
        if self.held:
            self.owner.unlink(missing_ok=True)
            self._lock.release()

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)  # a run's record is there whole or not at all


def write_spec(folder: Path, info: dict) -> None:
    _write_json(Path(folder) / SPEC, info)


def read_spec(folder: Path) -> dict | None:
    path = Path(folder) / SPEC
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise BmoInputError(f"{path}: not a sweep spec: {exc}") from None


def write_record(folder: Path, stem: str, record: dict) -> None:
    runs = Path(folder) / RUNS
    runs.mkdir(parents=True, exist_ok=True)
    _write_json(runs / f"{stem}.json", record)


def read_records(folder: Path) -> dict[str, dict]:
    """Every whole record in ``folder/runs``, by run key."""
    out = {}
    for path in sorted((Path(folder) / RUNS).glob("*.json")):
        try:
            rec = json.loads(path.read_text())
            out[rec["key"]] = rec
        except (OSError, json.JSONDecodeError, KeyError, TypeError):
            continue  # a record cut short by a crash is just not there: it will be run again
    return out


def table_rows(records) -> tuple[list[str], list[dict]]:
    """Columns (meta, ``set.*`` parameters, metrics in first-seen order) and rows sorted by run_id."""
    rows = sorted((record_row(r) for r in records), key=lambda r: r["run_id"])
    columns = list(META_COLUMNS)
    params, metrics = [], []
    for row in rows:
        for k in row:
            if k in columns or k in params or k in metrics:
                continue
            (params if k.startswith("set.") else metrics).append(k)
    return columns + params + metrics, rows


def _parquet(path: Path, columns: list[str], rows: list[dict]) -> bool:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    arrays = {}
    for c in columns:
        values = [r.get(c) for r in rows]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds in one column: keep them as text
            arrays[c] = pa.array(
                [None if v is None else json.dumps(v) if not isinstance(v, str) else v for v in values]
            )
    pq.write_table(pa.table(arrays), path)
    return True


def write_table(folder: Path, records) -> list[Path]:
    """``results.csv`` (and ``results.parquet`` when pyarrow is installed); returns the paths written."""
    folder = Path(folder)
    columns, rows = table_rows(records)
    csv_path = folder / "results.csv"
    tmp = csv_path.with_name("results.csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, restval="", extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(
                {k: ("" if v is None else json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in r.items()}
            )
    os.replace(tmp, csv_path)
    written = [csv_path]
    pq_path = folder / "results.parquet"
    if _parquet(pq_path, columns, rows):
        written.append(pq_path)
    return written
