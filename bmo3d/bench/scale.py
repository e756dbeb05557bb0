"""``bmo3d bench scale``: what a whole mission costs as the swarm grows, stage by stage.

For each kind (Bflybots, waterbots, quadrotors, point agents) and each swarm size N, one process
(so that its peak RSS is its own) builds the kind's mission at N robots, at the same density at
every N (the arena's side grows as sqrt(N); on the sphere the radio's range shrinks as 1 / sqrt(N)),
and runs a few iterations of the whole loop: sensing, the radio, the planner, the safety layer,
MuJoCo under the controllers, scoring and the records. It reports the set-up time (the mission
built, its world compiled; take-off apart), the wall seconds per simulated second of each stage,
peak RSS, contacts, and bare MuJoCo (``mj_step`` of the same scene) beside it. The exponent of a
stage is the slope of log(cost) against log(N), fitted over the sizes from 1 000 up (over all sizes
when fewer than two are that large).

Stages are timed by wrapping the calls of one run (:func:`_instrument`), so every figure is of the
code a user runs; ``other`` is the rest of an iteration (the records, localisation, the loop).
``mujoco`` includes a quadrotor's compiled steps between its position-loop updates (``coast``: MuJoCo's
step halves with the inner loop between them, which cannot be timed apart; the inner loop is about a
fifth of them at 1 000).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

#: kind -> (mission, overrides at every N, arena side at 10 000 robots (m; None on the sphere), iterations)
KINDS = {
    "bflybot": ("bflybot_one_lamp", ["vehicles.placement=random", "arena.boundary=box"], 60.0, 2),
    "waterbot": ("waterbot_sources", ["vehicles.placement=random"], 200.0, 2),
    "quadrotor": ("quadrotor_sources", ["vehicles.placement=random"], 600.0, 2),
    "point": ("satellites_earthquake", [], None, 5),
}

#: Point agents on the sphere: the radio range is set so that each hears about this many (201 km at 100 000).
POINT_NEIGHBOURS = 25

#: the swarm sizes of each kind
SIZES = {
    "bflybot": (100, 1000, 3000, 10000),
    "waterbot": (100, 1000, 3000, 10000),
    "quadrotor": (100, 1000, 3000, 10000),
    "point": (100, 1000, 3000, 10000, 100000),
}
QUICK_SIZES = (20, 60)

STAGES = ("mujoco", "controllers", "safety", "sensing", "radio", "planner", "scoring", "other")


class _Clock:
    """Seconds spent in each stage; wraps a callable so that its calls count for a stage."""

    def __init__(self):
        self.s: dict[str, float] = dict.fromkeys(STAGES, 0.0)

    def wrap(self, stage: str, fn):
        s, perf = self.s, time.perf_counter

        def timed(*args, **kwargs):
            t0 = perf()
            try:
                return fn(*args, **kwargs)
            finally:
                s[stage] += perf() - t0

        return timed


def _instrument(run, clock: _Clock) -> None:
    """Time the stages of ``run`` (a :class:`~bmo3d.mission.run.MissionRun`) from now on."""
    from bmo3d.sim.shards import ShardedWorld
    from bmo3d.sim.world import World

    run.sensors.read = clock.wrap("sensing", run.sensors.read)
    radio = run.channel
    radio.broadcast = clock.wrap("radio", radio.broadcast)
    radio.links = clock.wrap("radio", radio.links)
    run.planner.plan = clock.wrap("planner", run.planner.plan)  # includes the radio: taken out below
    run._score = clock.wrap("scoring", run._score)
    w = run.world
    if isinstance(w, ShardedWorld) and w.threads > 1:
        # shards stepped on threads: a timer around each call in a thread would count the waits for
        # the GIL, so each half of a step (MuJoCo's, and in the second the controllers) counts whole
        w._both = clock.wrap("mujoco", w._both)
    elif isinstance(w, World):
        import bmo3d.sim.world as sim_world

        sim_world.mujoco = _TimedMuJoCo(sim_world.mujoco, clock)  # type: ignore[assignment]
        for drv in getattr(w.driver, "drivers", [w.driver]):  # a sharded world's step calls each shard's own
            drv.control = clock.wrap("controllers", drv.control)
            if hasattr(drv, "coast"):  # MuJoCo's steps between the position loop's, with the inner loop
                drv.coast = clock.wrap("mujoco", drv.coast)
    if isinstance(w, World):
        w._guard_step = clock.wrap("safety", w._guard_step)
        w.set_targets = clock.wrap("safety", w.set_targets)  # the targets spread apart
        w._update_collisions = clock.wrap("mujoco", w._update_collisions)  # MuJoCo's contact list, read
        if isinstance(w, ShardedWorld):  # the contacts between robots in different shards
            w._cross_contacts = clock.wrap("mujoco", w._cross_contacts)
    else:
        w.step = clock.wrap("mujoco", w.step)  # the point agents' own integrator


class _TimedMuJoCo:
    """The ``mujoco`` module as :mod:`bmo3d.sim.world` sees it, with its two step halves timed."""

    def __init__(self, module, clock: _Clock):
        self._m = module
        self.mj_step1 = clock.wrap("mujoco", module.mj_step1)
        self.mj_step2 = clock.wrap("mujoco", module.mj_step2)

    def __getattr__(self, name):
        return getattr(self._m, name)


def mission_at(kind: str, n: int):
    """The kind's bench mission at ``n`` robots (same density at every N)."""
    from bmo3d.mission.load import load_mission

    name, overrides, side, iterations = KINDS[kind]
    sets = [f"vehicles.count={n}", f"iterations={iterations}", *overrides]
    base = load_mission(name)
    if side is not None:
        s = max(float(max(base.arena.size)), side * math.sqrt(n / 10000))
        sets.append(f"arena.size=[{s}, {s}]")
    else:  # on the sphere: a radio range that keeps about POINT_NEIGHBOURS in range at every N
        sets.append(f"comms.range={2 * base.arena.radius * math.sqrt(POINT_NEIGHBOURS / n)}")
    return load_mission(name, sets)


def _bare_mujoco(world, steps: int) -> float:
    """Wall seconds per simulated second of plain ``mj_step`` on a copy of the run's scene (every shard's)."""
    import mujoco

    parts = []
    for m, data in world.mujoco_parts():
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, data)
        parts.append((m, d))
    t0 = time.perf_counter()
    for _ in range(steps):
        for m, d in parts:
            mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / (steps * world.dt)


def warm_up(kind: str, seed: int = 0) -> None:
    """Load (or compile) numba's kernels before anything is measured: a run of 8 robots of ``kind``,
    the kind's own warm-up (:func:`bmo3d.sim.build.warm_up`: two robots crossing, so the safety layer's
    pairs, rows and QP, which 8 robots far apart may never reach) and the planner's threaded kernels
    (used from :data:`~bmo3d.algorithm.bmo.SERIAL_BELOW` Bflies up)."""
    from dataclasses import replace

    import numpy as np

    from bmo3d.algorithm import bmo
    from bmo3d.mission.run import MissionRun
    from bmo3d.sim.build import warm_up as warm_up_kind

    MissionRun(replace(mission_at(kind, 8), iterations=1), seed=seed).step_iteration()
    warm_up_kind(kind)
    rng = np.random.default_rng(seed)
    n = max(bmo.SERIAL_BELOW, 2)
    x, uv, f = rng.random((n, 3)), rng.random(n), rng.random(n)
    bmo.select_lmates(uv, f, x)
    bmo.select_lmates(uv, f, x, radius=0.1)
    indptr = np.arange(n + 1, dtype=np.int64)
    bmo.select_lmates_listed(uv, f, x, indptr, (np.arange(n) + 1) % n)


def measure_one(kind: str, n: int, seed: int = 0) -> dict:
    """One kind at one N, in this process (``bench_scale`` runs each in its own)."""
    import resource

    from bmo3d.mission.run import MissionRun
    from bmo3d.sim.world import World

    mission = mission_at(kind, n)
    warm_up(kind, seed)
    clock = _Clock()
    takeoff = {"s": 0.0}
    take_off = MissionRun._take_off

    def timed_take_off(self):
        t0 = time.perf_counter()
        take_off(self)
        takeoff["s"] += time.perf_counter() - t0

    MissionRun._take_off = timed_take_off  # type: ignore[method-assign]
    t0 = time.perf_counter()
    run = MissionRun(mission, seed=seed)
    setup_s = time.perf_counter() - t0 - takeoff["s"]
    clock.s.update(dict.fromkeys(STAGES, 0.0))  # the loop only, not the take-off
    _instrument(run, clock)
    t_sim, t1, c1 = run.time, time.perf_counter(), time.process_time()
    while not run.done:
        run.step_iteration()
    wall, cpu = time.perf_counter() - t1, time.process_time() - c1
    sim_s = run.time - t_sim
    st = clock.s
    st["planner"] -= st["radio"]
    st["other"] = max(0.0, run.wall_s - sum(st[k] for k in STAGES if k != "other"))
    out = {
        "kind": kind,
        "robots": n,
        "iterations": run.iteration,
        "setup_s": round(setup_s, 3),
        "takeoff_s": round(takeoff["s"], 3),
        "sim_s": round(sim_s, 3),
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "real_time_factor": sim_s / wall if wall > 0 else None,
        "iterations_per_s": run.iteration / wall if wall > 0 else None,
        "stage_s_per_sim_s": {k: st[k] / sim_s if sim_s > 0 else st[k] / max(1, run.iteration) for k in STAGES},
        "contacts": int(getattr(run.world, "collision_events", 0)),
        "bare_mujoco_s_per_sim_s": _bare_mujoco(run.world, 50) if isinstance(run.world, World) else None,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "shards": len(run.world.mujoco_parts()) if isinstance(run.world, World) else 0,
        "threads": os.cpu_count(),
    }
    return out


def memory_at(kind: str, n: int, iterations: int = 1, seed: int = 0) -> dict:
    """Bytes a run of the kind's bench mission at ``n`` robots holds at its peak, counted exactly:
    ``python`` the peak of everything numpy and Python allocate (``tracemalloc``: the radio, the
    planner, the safety layer, the records) and ``mujoco`` MuJoCo's model and data buffers. MuJoCo's
    arena is left out: its broad phase reserves ``nbody^2 / 2`` ints a step that it does not touch
    (address space, not memory). Run it in a fresh process (tracemalloc slows everything down)."""
    import tracemalloc
    from dataclasses import replace

    from bmo3d.mission.run import MissionRun
    from bmo3d.sim.world import World

    mission = replace(mission_at(kind, n), iterations=iterations)
    warm_up(kind, seed)
    tracemalloc.start()
    run = MissionRun(mission, seed=seed)
    while not run.done:
        run.step_iteration()
    python = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    w = run.world
    mujoco = sum(int(m.nbuffer + d.nbuffer) for m, d in w.mujoco_parts()) if isinstance(w, World) else 0
    return {"kind": kind, "robots": n, "python": python, "mujoco": mujoco, "bytes": python + mujoco}


def _fit(sizes: list[int], costs: list[float]) -> float | None:
    """Least-squares slope of log(cost) on log(N) over the sizes from 1 000 up (all when fewer)."""
    pts = [(n, c) for n, c in zip(sizes, costs, strict=True) if c and c > 0]
    big = [(n, c) for n, c in pts if n >= 1000]
    pts = big if len(big) >= 2 else pts
    if len(pts) < 2:
        return None
    x = [math.log(n) for n, _ in pts]
    y = [math.log(c) for _, c in pts]
    mx, my = sum(x) / len(x), sum(y) / len(y)
    den = sum((a - mx) ** 2 for a in x)
    return None if den == 0 else sum((a - mx) * (b - my) for a, b in zip(x, y, strict=True)) / den


def _run_child(kind: str, n: int, timeout_s: float) -> dict:
    cmd = [sys.executable, "-m", "bmo3d.bench.scale", kind, str(n)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        return {"kind": kind, "robots": n, "error": f"timed out after {timeout_s:.0f} s"}
    if p.returncode != 0:
        return {"kind": kind, "robots": n, "error": (p.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def bench_scale(
    kinds: tuple[str, ...] | None = None, sizes: tuple[int, ...] | None = None, timeout_s: float = 3600.0
) -> dict:
    """Every kind at every size (each in its own process), and each stage's exponent in N."""
    kinds = tuple(kinds or KINDS)
    rows = [_run_child(k, n, timeout_s) for k in kinds for n in (sizes or SIZES[k])]
    exponents = {}
    for k in kinds:
        ok = [r for r in rows if r["kind"] == k and "error" not in r]
        ns = [r["robots"] for r in ok]
        e = {s: _fit(ns, [r["stage_s_per_sim_s"][s] for r in ok]) for s in STAGES}
        e["loop"] = _fit(ns, [r["wall_s"] / max(r["sim_s"], 1e-9) for r in ok])
        e["setup"] = _fit(ns, [r["setup_s"] for r in ok])
        e["peak_rss"] = _fit(ns, [r["peak_rss_mb"] for r in ok])
        e["bare_mujoco"] = _fit(ns, [r["bare_mujoco_s_per_sim_s"] or 0.0 for r in ok])
        exponents[k] = e
    return {"rows": rows, "exponents": exponents, "cpus": os.cpu_count()}


def format_table(r: dict) -> str:
    head = f"{'kind':<10} {'N':>7} {'set-up s':>9} {'x real':>7} {'it/s':>6} {'RSS MB':>7} {'contacts':>8} {'bare':>7}"
    head += "".join(f" {s[:7]:>7}" for s in STAGES)
    lines = [head, "(stages and bare MuJoCo: wall seconds per simulated second; point agents: per iteration)"]
    for x in r["rows"]:
        if "error" in x:
            lines.append(f"{x['kind']:<10} {x['robots']:>7}  {x['error']}")
            continue
        bare = x["bare_mujoco_s_per_sim_s"]
        line = (
            f"{x['kind']:<10} {x['robots']:>7} {x['setup_s']:>9.2f} {x['real_time_factor'] or 0:>7.2f} "
            f"{x['iterations_per_s'] or 0:>6.2f} {x['peak_rss_mb']:>7.0f} {x['contacts']:>8d} "
            f"{'-' if bare is None else f'{bare:.3f}':>7}"
        )
        lines.append(line + "".join(f" {x['stage_s_per_sim_s'][s]:>7.3f}" for s in STAGES))
    lines.append("exponent of each stage's cost in N (sizes from 1 000 up):")
    for k, e in r["exponents"].items():
        lines.append(f"  {k:<10} " + "  ".join(f"{s} {'-' if v is None else f'{v:.2f}'}" for s, v in e.items()))
    return "\n".join(lines)


if __name__ == "__main__":  # one measurement in its own process: python -m bmo3d.bench.scale KIND N
    print(json.dumps(measure_one(sys.argv[1], int(sys.argv[2]))))
