"""CPU time of a large swarm's set-up and of its physics steps in the first second of a move, and
two interleaved comparisons on the same world (docs/scale.md, "With the shards").

    python scripts/scale_step_cpu.py bflybot 10000                 # set-up and step CPU
    python scripts/scale_step_cpu.py bflybot 3000 --compare filter  # the contact filter on / off
    python scripts/scale_step_cpu.py bflybot 3000 --compare threads # the shards on 1 / 2 threads (wall)
    python scripts/scale_step_cpu.py compile 4000                   # MuJoCo compiling N free bodies
    python scripts/scale_step_cpu.py bflybot 3000 --split           # the safety layer's parts, CPU a step

The world is the bench mission's (``bmo3d.bench.scale.mission_at``) after its first plan: every robot
has just been sent to its goal. A comparison alternates its two settings 4 x 40 steps; the motion is
the same bits either way, so the world goes on as one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bmo3d.bench.scale import mission_at, warm_up
from bmo3d.mission.run import MissionRun
from bmo3d.sim.shards import ShardedWorld


def _moving(kind: str, n: int):
    t = time.process_time()
    run = MissionRun(mission_at(kind, n), seed=0)
    setup = time.process_time() - t
    true, fit = run.sense()
    plan = run.planner.plan(run.loc.estimates, fit, run.alive, true)
    w = run.world
    w.set_targets(run.planner.goals(true, plan, None) - run.offset)
    w.step(20)
    return w, setup


def _filters(w, on: bool, saved: list) -> None:
    for cf in saved:
        if cf is not None and not on:
            cf.apply(np.ones(cf.n, dtype=bool))
        if cf is not None and on:
            cf._countdown = 0
    w._filters = saved if on else [None] * len(saved)


def compile_cpu(n: int) -> float:
    """CPU seconds MuJoCo takes to compile ``n`` free bodies with a box each (no robots, no bmo3d)."""
    import mujoco

    spec = mujoco.MjSpec()
    spec.memory = 2**31
    for i in range(n):
        body = spec.worldbody.add_body(pos=[i % 100 * 0.5, i // 100 * 0.5, 0.1])
        body.add_freejoint()
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05])
    t = time.process_time()
    spec.compile()
    return time.process_time() - t


def main() -> None:
    ap = argparse.ArgumentParser(description="CPU time of a large swarm's set-up and steps (docs/scale.md)")
    ap.add_argument("kind")
    ap.add_argument("n", type=int)
    ap.add_argument("--compare", choices=("filter", "threads"))
    ap.add_argument("--split", action="store_true", help="the safety layer's parts' CPU time a step")
    a = ap.parse_args()
    if a.kind == "compile":
        print(f"compile {a.n} free bodies: {compile_cpu(a.n):.2f} s CPU")
        return
    warm_up(a.kind)
    split = _split_safety() if a.split else None
    w, setup = _moving(a.kind, a.n)
    print(f"{a.kind} {a.n}: {type(w).__name__}, set-up {setup:.2f} s CPU")
    if a.compare is None:
        if split is not None:
            split.clear()
            split["on"] = 1.0
        t = time.process_time()
        w.step(100)
        per = (time.process_time() - t) / 100
        print(f"  step {per * 1e3:.2f} ms CPU ({w.dt / per:.2f}x real time by CPU)")
        for name, cpu in (split or {}).items():
            if name != "on":
                print(f"    {name}: {cpu / 100 * 1e3:.3f} ms CPU a step")
        return
    if not isinstance(w, ShardedWorld):
        raise SystemExit("--compare needs a split swarm (more than 1 024 robots)")
    saved = list(w._contact_filters()) if a.compare == "threads" else _forced_filters(w)
    out: dict[str, list[float]] = {"A": [], "B": []}
    clock = time.perf_counter if a.compare == "threads" else time.process_time
    for _ in range(4):
        for side in ("A", "B"):
            if a.compare == "filter":
                _filters(w, side == "A", saved)
            else:
                w.threads = 1 if side == "A" else 2
            t = clock()
            w.step(40)
            out[side].append((clock() - t) / 40 * 1e3)
    names = {"filter": ("filter on", "filter off"), "threads": ("1 thread (wall)", "2 threads (wall)")}[a.compare]
    for side, name in zip(("A", "B"), names, strict=True):
        print(f"  {name}: {[round(x, 2) for x in out[side]]} ms a step, median {np.median(out[side]):.2f}")
    print(f"  ratio {names[1]} / {names[0]}: {np.median(out['B']) / np.median(out['A']):.3f}")


def _split_safety() -> dict[str, float]:
    """The safety layer (``World._guard_step``) and its kernels timed by CPU once ``on`` is set."""
    from bmo3d.safety import constraints, qp
    from bmo3d.sim.world import World

    acc: dict[str, float] = {}

    def timed(owner, name: str) -> None:
        fn = getattr(owner, name)

        def wrapper(*args):
            if "on" not in acc:
                return fn(*args)
            t = time.process_time()
            out = fn(*args)
            acc[name] = acc.get(name, 0.0) + time.process_time() - t
            return out

        setattr(owner, name, wrapper)

    timed(World, "_guard_step")
    for name in ("screen_robots", "screen_pairs", "rows"):
        timed(constraints, name)
    timed(qp, "grow_solve")
    return acc


def _forced_filters(w):
    """The shards' contact filters, built even for kinds that leave them off."""
    from bmo3d.sim.separation import ContactFilter

    bound = w.driver.drivers[0].accel_bound()
    return [ContactFilter(s.model, s.geom_robot, idx, bound) for s, idx in zip(w.scenes, w._idx.parts, strict=True)]


if __name__ == "__main__":
    main()
