"""``run_sweep``: expand a spec, run what is missing on an engine, record every run, write the table."""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from bmo3d.core.errors import BmoInputError
from bmo3d.core.progress import Progress
from bmo3d.sweep import store
from bmo3d.sweep.engines import ENGINES, run_engine
from bmo3d.sweep.grid import SweepSpec
from bmo3d.sweep.task import execute

log = logging.getLogger(__name__)


@dataclass
class SweepResult:
    """What a sweep did. ``ran`` runs executed now, ``skipped`` found done (``--resume``)."""

    out: Path
    total: int
    ran: int
    skipped: int
    ok: int
    failed: int
    wall_s: float
    tables: list[Path] = field(default_factory=list)
    errors: list[dict] = field(default_factory=list)  # [{key, error}] of the failed runs

    def summary(self) -> dict:
        return {
            "out": str(self.out),
            "total": self.total,
            "ran": self.ran,
            "skipped": self.skipped,
            "ok": self.ok,
            "failed": self.failed,
            "wall_s": round(self.wall_s, 3),
            "tables": [str(p) for p in self.tables],
            "errors": self.errors,
        }


def default_out(spec: SweepSpec) -> Path:
    return Path("sweeps") / f"{spec.label}-{time.strftime('%Y%m%d-%H%M%S')}"


def _check_engine(engine: str) -> None:
    if engine not in ENGINES:
        raise BmoInputError(f"--engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise BmoInputError(
                "--engine ray: Ray is not installed; install it with pip install 'bmo3d[ray]'"
            ) from None


def run_sweep(
    spec: SweepSpec,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    engine: str = "local",
    address: str | None = None,
    resume: bool = False,
    retry_failed: bool = False,
    progress: bool | None = None,
    fresh: bool = True,
    fn=execute,
) -> SweepResult:
    """Run every run of ``spec`` not yet recorded in ``out``; ``fn`` is the per-run function
    (picklable, module level; :func:`~bmo3d.sweep.task.execute` unless testing). ``fresh``: a new
    worker process for every run (results independent of scheduling); False reuses workers."""
    _check_engine(engine)
    if workers is not None and workers < 1:
        raise BmoInputError(f"--workers: expected an integer >= 1, got {workers}")
    spec = spec.resolved()
    out = Path(out) if out is not None else default_out(spec)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with store.SweepLock(out):
        previous = store.read_spec(out)
        if previous is not None and not resume:
            raise BmoInputError(
                f"--out {out}: already holds a sweep; add --resume to finish it, or choose another --out"
            )
        if previous is not None and SweepSpec.from_dict(previous["spec"]).to_dict() != spec.to_dict():
            raise BmoInputError(
                f"--resume: {out} was swept with {previous['spec']}, not {spec.to_dict()}; use another --out"
            )
        runs = spec.runs()
        records = store.read_records(out)
        known = {r.key for r in runs}
        records = {k: v for k, v in records.items() if k in known}
        todo = [r for r in runs if r.key not in records or (retry_failed and records[r.key]["status"] != "ok")]
        n_workers = max(1, min(workers or os.cpu_count() or 1, len(todo) or 1))
        store.write_spec(
            out,
            {
                "spec": spec.to_dict(),
                "engine": engine,
                "workers": n_workers,
                "address": address,
                "fresh_process_per_run": fresh,
                "runs": len(runs),
                "started": (previous or {}).get("started", time.strftime("%Y-%m-%dT%H:%M:%S")),
            },
        )
        stems = {r.key: r.stem for r in runs}
        failed_now = 0
        try:
            with Progress(len(todo), f"sweep {spec.label}", enabled=progress) as bar:
                bar.update(0, f"failed 0, remaining {len(todo)}")
                for done, (task, record) in enumerate(
                    run_engine(engine, [r.as_task() for r in todo], n_workers, address, fn, fresh), 1
                ):
                    store.write_record(out, stems[task["key"]], record)
                    records[task["key"]] = record
                    failed_now += record["status"] != "ok"
                    if record["status"] != "ok":
                        log.warning("sweep run %s failed: %s", task["key"], record.get("error"))
                    else:
                        log.debug("sweep run %s done", task["key"])
                    bar.update(done, f"failed {failed_now}, remaining {len(todo) - done}")
        finally:  # also on Ctrl-C: the table holds what is done, and --resume runs the rest
            tables = store.write_table(out, records.values())
    failed = [r for r in records.values() if r["status"] != "ok"]
    return SweepResult(
        out,
        len(runs),
        len(todo),
        len(runs) - len(todo),
        len(records) - len(failed),
        len(failed),
        time.perf_counter() - start,
        tables,
        [{"key": r["key"], "error": r["error"]} for r in sorted(failed, key=lambda r: r["run_id"])],
    )
