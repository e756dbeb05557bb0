"""Where runs execute: ``local`` (a pool of worker processes on this machine) or ``ray`` (Ray tasks,
on a Ray started for the sweep or an existing cluster).

Both are generators of ``(task, record)`` pairs in completion order, calling the same ``fn`` (by default
:func:`bmo3d.sweep.task.execute`) on each task. A worker that dies mid-run (a crash, ``os._exit``,
a signal, a lost Ray worker) yields a failed record naming the exit, and the other runs go on.

With ``fresh`` (the default) every run gets a new worker process, so a run's result cannot depend on
what its worker ran before (the simulator's chaotic contacts amplify the last-digit effects of a
process's history); ``fresh=False`` reuses workers, which is faster for runs of milliseconds.
"""

from __future__ import annotations

import logging
import os
import signal
from collections import deque
from multiprocessing.connection import wait
from pathlib import Path

from bmo3d.core.errors import BmoInputError
from bmo3d.sweep.task import died_record, execute

ENGINES = ("local", "ray")


def _worker_main(conn, fn) -> None:
    """A local worker: run tasks from ``conn`` until told to stop or the parent goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")  # one run per core: no oversubscription
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        conn.send(fn(task))


def _exit_text(code) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class _Worker:
    def __init__(self, ctx, fn):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, fn), daemon=True)
        self.proc.start()
        child.close()
        self.task: dict | None = None

    def give(self, task: dict) -> None:
        self.task = task
        self.conn.send(task)

    def stop(self, force: bool) -> None:
        if not force:
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.proc.join(timeout=2)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=2)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _context():
    """Workers forked from a fork server that has loaded :mod:`bmo3d.sweep.preload` (Python's
    ``forkserver``) on Linux; spawned elsewhere (on macOS a fork of a process that has loaded system
    frameworks is unsafe, which is why Python spawns there). Either way a worker is a process no run
    has used."""
    import multiprocessing as mp
    import sys

    if not sys.platform.startswith("linux") or "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["bmo3d.sweep.preload"])
    return ctx


def run_local(tasks: list[dict], workers: int, fn=execute, fresh: bool = True):
    """Run ``tasks`` on ``workers`` worker processes; yields ``(task, record)`` as runs finish."""
    ctx = _context()
    pending = deque(tasks)
    pool = [_Worker(ctx, fn) for _ in range(max(1, min(workers, len(pending))))] if pending else []
    for w in pool:
        if pending:
            w.give(pending.popleft())
    clean = False
    try:
        while True:
            busy = [w for w in pool if w.task is not None]
            if not busy:
                break
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy]))
            for w in busy:
                if w.conn not in ready and w.proc.sentinel not in ready:
                    continue
                task = w.task
                assert task is not None  # busy workers hold a task
                try:
                    record = w.conn.recv() if w.conn.poll() else None
                except (EOFError, OSError):
                    record = None
                if record is None or fresh:  # died mid-run (record it), or one run per process: replace it
                    if record is None:
                        w.proc.join(timeout=5)
                        record = died_record(task, f"worker process died ({_exit_text(w.proc.exitcode)})")
                    w.stop(force=record["status"] == "failed" and record["worker"] is None)
                    pool.remove(w)
                    if pending:
                        w = _Worker(ctx, fn)
                        pool.append(w)
                w.task = None
                if pending:
                    w.give(pending.popleft())
                yield task, record
        clean = True
    finally:
        for w in pool:
            w.stop(force=not clean)


def _package_root() -> str:
    return str(Path(__file__).resolve().parents[2])


def _init_local_ray(ray, **kwargs) -> None:
    """Start a Ray for this sweep that listens on 127.0.0.1 only (Ray's servers are unauthenticated).

    Ray's GCS, raylet and workers bind to loopback only when the node address is exactly 127.0.0.1,
    but ``ray.init`` turns a loopback ``_node_ip_address`` into the machine's address unless Ray
    clusters are disabled (``ray_constants.ENABLE_RAY_CLUSTER``, what ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``
    sets): disable them for the start only, so a later ``ray.init(address=...)`` still reaches a cluster.
    """
    from ray._private import ray_constants

    before = getattr(ray_constants, "ENABLE_RAY_CLUSTER", None)
    ray_constants.ENABLE_RAY_CLUSTER = False
    try:
        ray.init(_node_ip_address="127.0.0.1", include_dashboard=False, **kwargs)
    finally:
        if before is None:
            del ray_constants.ENABLE_RAY_CLUSTER
        else:
            ray_constants.ENABLE_RAY_CLUSTER = before


def run_ray(tasks: list[dict], workers: int, address: str | None = None, fn=execute, fresh: bool = True):
    """Run ``tasks`` as Ray tasks (one CPU each); yields ``(task, record)`` as runs finish.

    Without ``address`` a local Ray is started with ``num_cpus=workers``, listening on 127.0.0.1 only,
    and shut down afterwards; with one (``auto``, ``ray://host:10001``, ``host:6379``) the cluster's
    nodes need bmo3d installed.
    """
    try:
        import ray
        from ray.exceptions import RayError
    except ImportError:
        raise BmoInputError("--engine ray: Ray is not installed; install it with pip install 'bmo3d[ray]'") from None
    # workers import bmo3d: make this checkout importable on a local Ray, and keep it for a cluster
    runtime_env = {
        "env_vars": {
            "PYTHONPATH": _package_root() + os.pathsep + os.environ.get("PYTHONPATH", ""),
            "OMP_NUM_THREADS": "1",
        }
    }
    started = False
    if not ray.is_initialized():
        try:
            if address:
                ray.init(address=address, runtime_env=runtime_env, log_to_driver=False, logging_level=logging.ERROR)
            else:
                _init_local_ray(
                    ray,
                    num_cpus=workers,
                    log_to_driver=False,
                    logging_level=logging.ERROR,
                    object_store_memory=128 * 1024**2,
                    runtime_env=runtime_env,
                )
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"--address {address}: cannot connect to Ray" if address else "--engine ray: cannot start Ray"
            raise BmoInputError(f"{where}: {exc}".replace("\n", " ")) from None
        started = True
    remote = ray.remote(num_cpus=1, max_retries=0, max_calls=1 if fresh else 0)(fn)
    refs = {remote.remote(t): t for t in tasks}
    clean = False
    try:
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                task = refs.pop(ref)
                try:
                    record = ray.get(ref)
                except RayError as exc:
                    first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                    record = died_record(task, f"ray task failed ({type(exc).__name__}: {first})")
                yield task, record
        clean = True
    finally:
        if not clean:
            for ref in refs:
                ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def run_engine(
    engine: str, tasks: list[dict], workers: int, address: str | None = None, fn=execute, fresh: bool = True
):
    if engine == "local":
        if address:
            raise BmoInputError("--address: only for --engine ray")
        return run_local(tasks, workers, fn, fresh)
    if engine == "ray":
        return run_ray(tasks, workers, address, fn, fresh)
    raise BmoInputError(f"--engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
