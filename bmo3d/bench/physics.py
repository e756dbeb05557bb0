"""Physics benchmark: simulated seconds per wall-clock (and CPU) second, one thread, robots under their controllers.

Quadrotors and waterbots head for a waypoint 1 m away (the position loop's velocity commands through
the whole controller, as a mission flies them); Bflybots run a 10 cm turn-and-drive step. Each figure
is the best of ``repeats`` timed chunks (the machine is shared).

Measured 2026-12-15 on the shared 2-core development machine, MuJoCo 4.0.1, dt = 4 ms, one thread (numba
kernels for the quadrotor, waterbot and Bflybot controllers, the contact filter for quadrotors; no
spring/damper pass for the free bodies), timed by CPU time (README, Performance, has the load and the
wall clock): quadrotors flying 1 m (wrench into ``qfrc_applied``, the cell-list screen), load 5-9,
10 / 100 / 1000: ~257-340x / ~85-93x / ~8.2-9.7x (bare MuJoCo ~990-1030x / ~142-148x / ~11.4-13.0x);
the tree before, same flight: ~197x / ~56x / ~5.0-5.2x. Waterbots 100: ~29-32x (bare ~45-50x). Bflybots
100, on their planar root with the wheels' traction computed (models/bflybot.xml): ~34-39x by the wall
clock at load 2.3-2.5 (bare ~59-61x), ~33-35x by CPU time at load 2-6; on MuJoCo floor contacts
~6.0-6.7x (bare ~8.5-9.1x). ``bare MuJoCo`` is ``mj_step`` of the same scene after the warm-up, its
wrench and controls held: the gap to it is the work outside MuJoCo.

Where a step goes (cProfile): 100 Bflybots, MuJoCo ~60% (collision and kinematics; the three floor
contacts per robot were ~70% of a step before the ground model), the safety layer ~25%, the Bflybot
kernel with the traction ~7%. 1 000 quadrotors: MuJoCo ~68% (kinematics, velocities and bias forces of
free bodies; ~20% of a bare step is the poses of the three visual geoms per vehicle), the compiled
inner loop ~8%, the safety layer ~8% (its cell-list screen ~3%; ~28% as a check of all pairs), the
contact filter ~5%, Python ~7%.

``bench_actuation`` is the measurement behind writing rotor wrenches into ``xfrc_applied``: bare
``mj_step`` with four per-rotor site actuators per quadrotor against the summed wrench. Same machine:
100 quadrotors 2.8k steps/s with site actuators vs 19.6k with xfrc_applied; 500 quadrotors 75 steps/s
vs 3.3k (the actuator cost grows with the square of N, the wrench cost linearly).
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from bmo3d.core.conventions import GRAVITY
from bmo3d.sim.build import build_world
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.physics_cfg import ALL_EFFECTS, NO_EFFECTS, PhysicsCfg
from bmo3d.sim.world import MIN_SEPARATION

DEFAULT_COUNTS = {"quadrotor": (10, 100, 1000), "crazyflie": (49, 100, 1000), "waterbot": (100,), "bflybot": (100,)}
#: The swarm sizes crazyflow is timed at (beside bmo3d's Crazyflies and X500s of the same count).
PEER_COUNTS = (100, 1000)
#: The effects whose cost is measured one at a time (the ones a kind feels).
EFFECTS = ("ground_effect", "downwash", "wind", "battery", "current")


def effects_for(kind: str, only: str | None = None) -> PhysicsCfg | None:
    """Every effect ``kind`` feels (:data:`ALL_EFFECTS`), or just ``only``; None if it feels none of them."""
    feels = kind_spec(kind).effects
    names = [e for e in EFFECTS if e in feels and (only is None or e == only)]
    if not names:
        return None
    return dataclasses.replace(NO_EFFECTS, **{e: getattr(ALL_EFFECTS, e) for e in names})


def _grid(n: int, spacing: float, z: float) -> np.ndarray:
    side = int(np.ceil(np.sqrt(n)))
    ij = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2)[:n]
    xy = (ij - 0.5 * (side - 1)) * spacing
    return np.column_stack([xy, np.full(n, z)])


def _world(kind: str, n: int, safety: bool = True, physics: PhysicsCfg | None = None):
    spec = kind_spec(kind)
    spacing = 1.5 * MIN_SEPARATION[kind]
    pos = _grid(n, spacing, 0.0)
    if spec.flies:  # every other drone 0.5 m higher: the downwash has pairs to weigh
        pos[:, 2] = 2.0 + 0.5 * (np.arange(n) % 2)
    world = build_world(kind, n, pos, safety=safety, physics=physics)
    targets = pos.copy()
    if spec.flies or spec.medium == "water":
        targets[:, 0] += 1.0
    else:
        targets[:, 1] += 0.1
    world.set_targets(targets)
    return world


def _counts(ns) -> tuple:
    return (ns,) if isinstance(ns, int) else tuple(ns)


def _timed(world, steps: int, repeats: int, bare: bool) -> tuple[float, float]:
    """Best-of-``repeats`` simulated seconds per wall second and per CPU second of this process
    (``time.process_time``: what other work on a shared machine disturbs far less) of ``steps`` steps:
    the World's step (robots under their controllers) or, with ``bare``, plain ``mj_step`` of the same
    scene with the wrench and any actuator controls held fixed."""
    import mujoco  # noqa: PLC0415

    m, d, best, best_cpu = world.model, world.data, 0.0, 0.0
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        if bare:
            for _ in range(steps):
                mujoco.mj_step(m, d)
        else:
            world.step(steps)
        sim = steps * world.dt
        best = max(best, sim / (time.perf_counter() - t0))
        best_cpu = max(best_cpu, sim / max(time.process_time() - c0, 1e-9))
    return best, best_cpu


def _steps(world, n: int, sim_seconds: float | None) -> int:
    if sim_seconds is None:
        sim_seconds = 0.2 if n >= 500 else 0.5
    return max(1, int(round(sim_seconds / world.dt)))


def real_time_factor(
    kind: str,
    n: int,
    sim_seconds: float | None = None,
    repeats: int = 5,
    safety: bool = True,
    physics: PhysicsCfg | None = None,
) -> tuple[float, float]:
    """Best-of-``repeats`` simulated seconds per wall second and per CPU second for ``n`` robots of
    ``kind`` (feeling the effects of ``physics``)."""
    world = _world(kind, n, safety, physics)
    steps = _steps(world, n, sim_seconds)
    world.step(max(1, steps // 5))  # warm-up
    return _timed(world, steps, repeats, bare=False)


def bare_mujoco_factor(kind: str, n: int, sim_seconds: float | None = None, repeats: int = 5) -> tuple[float, float]:
    """Best-of-``repeats`` real-time factors (wall, CPU) of bare ``mj_step`` on the same scene as
    :func:`real_time_factor`, its wrench fixed at what the controllers last wrote: the cost inside
    MuJoCo alone (the rest of the World's step is the overhead outside it)."""
    world = _world(kind, n, True)
    steps = _steps(world, n, sim_seconds)
    world.step(max(1, steps // 5))  # warm-up under the controllers: realistic wrench and contacts
    return _timed(world, steps, repeats, bare=True)


def bench_physics(
    counts: dict | None = None,
    sim_seconds: float | None = None,
    repeats: int = 5,
    effects: bool = True,
    peer: bool | None = None,
    peer_counts: tuple[int, ...] = PEER_COUNTS,
) -> dict:
    """``{"real_time_factor": {kind: {str(n): x}}, "without_safety": {...}, "bare_mujoco": {...},
    "all_effects": {...}, "effect": {effect: {kind: {str(n): x}}}, "crazyflow": {str(n): x},
    "crazyflow_one_core": {str(n): x},
    "dt": {kind: s}, "load_average": x}``: robots under their controllers with the safety layer (the
    default), without it, bare ``mj_step`` of the same scene with the wrench fixed (MuJoCo's share of
    the time), with every ``[physics]`` effect the kind feels, with each one alone, by the wall
    clock; the same by this process's CPU time under ``"cpu"``; crazyflow's identified Crazyflie
    swarm of each of ``peer_counts`` that a Crazyflie or quadrotor count also has (``peer``: when
    crazyflow is installed; :func:`bmo3d.bench.crazyflow.crazyflow_real_time_factor`; its CPU time
    under ``"cpu"`` too), and the same on one core (its process held to one CPU, XLA to one thread);
    the one-minute load average."""
    counts = DEFAULT_COUNTS if counts is None else counts
    rows = ("real_time_factor", "without_safety", "bare_mujoco") + (("all_effects",) if effects else ())
    out: dict = {row: {} for row in rows} | {"cpu": {row: {} for row in rows}, "dt": {}}
    if effects:
        out["effect"], out["cpu"]["effect"] = {}, {}
    for kind, ns in counts.items():
        ns = _counts(ns)
        for row in rows:
            out[row][kind], out["cpu"][row][kind] = {}, {}
            for n in ns:
                if row == "bare_mujoco":
                    wall, cpu = bare_mujoco_factor(kind, n, sim_seconds, repeats)
                elif row == "all_effects":
                    physics = effects_for(kind)
                    if physics is None:
                        continue
                    wall, cpu = real_time_factor(kind, n, sim_seconds, repeats, physics=physics)
                else:
                    wall, cpu = real_time_factor(kind, n, sim_seconds, repeats, safety=row == "real_time_factor")
                out[row][kind][str(n)], out["cpu"][row][kind][str(n)] = wall, cpu
        for effect in EFFECTS if effects else ():
            physics = effects_for(kind, effect)
            if physics is None:
                continue
            by_kind = out["effect"].setdefault(effect, {}), out["cpu"]["effect"].setdefault(effect, {})
            by_kind[0][kind], by_kind[1][kind] = {}, {}
            for n in ns:
                wall, cpu = real_time_factor(kind, n, sim_seconds, repeats, physics=physics)
                by_kind[0][kind][str(n)], by_kind[1][kind][str(n)] = wall, cpu
        out["dt"][kind] = _world(kind, 1).dt
    if peer is None:
        from bmo3d.bench.crazyflow import crazyflow_available  # noqa: PLC0415

        peer = crazyflow_available()
    if peer:
        from bmo3d.bench.crazyflow import crazyflow_real_time_factor  # noqa: PLC0415

        ns = sorted({int(n) for k in ("crazyflie", "quadrotor") for n in _counts(counts.get(k, ()))} & set(peer_counts))
        for key, one_core in (("crazyflow", False), ("crazyflow_one_core", True)):
            timed = {str(n): crazyflow_real_time_factor(n, sim_seconds, repeats, one_core=one_core) for n in ns}
            out[key] = {n: x[0] for n, x in timed.items()}
            out["cpu"][key] = {n: x[1] for n, x in timed.items()}
    out["load_average"] = os.getloadavg()[0]
    return out


def bench_actuation(counts=(100, 500), repeats: int = 3) -> dict:
    """Bare mj_step rate (steps/s) for hovering quadrotors: ``{"site_actuators": {n: x}, "xfrc_applied": ...}``."""
    import mujoco  # noqa: PLC0415

    from bmo3d.sim.quadrotor import QuadParams  # noqa: PLC0415
    from bmo3d.sim.scene import model_path  # noqa: PLC0415

    out: dict = {"site_actuators": {}, "xfrc_applied": {}}
    for n in counts:
        for mode in out:
            spec = mujoco.MjSpec()
            spec.copy_during_attach = True
            spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
            spec.option.timestep = 0.004
            spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50, 50, 0.1])
            robot = mujoco.MjSpec.from_file(str(model_path("quadrotor")))
            for k, (x, y) in enumerate(QuadParams().rotor_xy):  # the sites the actuators act at
                robot.body("quadrotor").add_site(name=f"rotor{k}", pos=[x, y, 0.06], size=[0.01, 0, 0])
            pos = _grid(n, 1.5, 1.88)
            for i in range(n):
                spec.worldbody.add_frame(pos=pos[i].tolist()).attach_body(robot.body("quadrotor"), f"r{i}/", "")
                for k in range(4 if mode == "site_actuators" else 0):
                    spec.add_actuator(
                        name=f"r{i}/m{k}",
                        trntype=mujoco.mjtTrn.mjTRN_SITE,
                        target=f"r{i}/rotor{k}",
                        gear=[0, 0, 1, 0, 0, 0.016 * (1 if k < 2 else -1)],
                    )
            spec.dedup_assets()
            m = spec.compile()
            d = mujoco.MjData(m)
            if mode == "site_actuators":
                d.ctrl[:] = 2.0 * GRAVITY / 4
            else:
                d.xfrc_applied[1:, 2] = 2.0 * GRAVITY
            k = max(5, 20000 // (n * (20 if mode == "site_actuators" else 1)))
            best = 0.0
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(k):
                    mujoco.mj_step(m, d)
                best = max(best, k / (time.perf_counter() - t0))
            out[mode][str(n)] = best
    return out


def format_table(result: dict) -> str:
    """A plain-text table of a :func:`bench_physics` result (x real time by the wall clock, by CPU time
    in brackets)."""
    cpu = result.get("cpu", {})
    rows = [r for r in ("real_time_factor", "without_safety", "bare_mujoco", "all_effects") if r in result]
    heads = {"real_time_factor": "x real time", "without_safety": "without safety", "bare_mujoco": "bare MuJoCo"}
    heads["all_effects"] = "all effects"

    def cell(table: dict, cpu_table: dict, kind: str, n: str) -> str:
        x = table.get(kind, {}).get(n)
        return "-" if x is None else f"{x:.1f} ({cpu_table.get(kind, {}).get(n, float('nan')):.1f})"

    lines = [f"{'robot':<10} {'N':>6} {'dt (s)':>8} " + " ".join(f"{heads[r]:>16}" for r in rows)]
    for kind, by_n in result["real_time_factor"].items():
        dt = result.get("dt", {}).get(kind, float("nan"))
        for n in by_n:
            cells = [cell(result[r], cpu.get(r, {}), kind, n) for r in rows]
            lines.append(f"{kind:<10} {n:>6} {dt:>8.4f} " + " ".join(f"{c:>16}" for c in cells))
    effect = result.get("effect", {})
    if effect:
        names = list(effect)
        lines.append("")
        lines.append(f"{'one effect':<10} {'N':>6} {'':>8} " + " ".join(f"{e:>16}" for e in names))
        for kind, by_n in result["real_time_factor"].items():
            for n in by_n:
                cells = [cell(effect[e], cpu.get("effect", {}).get(e, {}), kind, n) for e in names]
                if any(c != "-" for c in cells):
                    lines.append(f"{kind:<10} {n:>6} {'':>8} " + " ".join(f"{c:>16}" for c in cells))
    if "crazyflow" in result:
        lines.append("")
        lines.append(
            "crazyflow 0.4 (JAX on the CPU: its cf2x_L250, first-principles model, physics and attitude loop at 500 Hz,"
        )
        lines.append(
            "state control at 100 Hz, each timed chunk one scan): the same N, bmo3d with all effects; speed ratios"
        )
        lines.append(
            "by the wall clock (by CPU time), crazyflie: the same 2 ms step and loop rates; X500: its own 4 ms"
        )
        lines.append(f"{'':<10} {'N':>6} {'dt (s)':>8} {'x real time':>16} {'crazyflie/it':>16} {'X500/it':>16}")
        for key, label in (("crazyflow", "crazyflow"), ("crazyflow_one_core", "cf 1 core")):
            cf_cpu = cpu.get(key, {})
            for n, x in result.get(key, {}).items():
                ratios = []
                for kind in ("crazyflie", "quadrotor"):
                    ours, ours_cpu = (result.get("all_effects", {}).get(kind, {}).get(n), cpu.get("all_effects", {}))
                    ours_cpu = ours_cpu.get(kind, {}).get(n)
                    c = cf_cpu.get(n)
                    ok = ours is not None and x and ours_cpu is not None and c
                    ratios.append(f"{ours / x:.2f} ({ours_cpu / c:.2f})" if ok else "-")
                c = cf_cpu.get(n, float("nan"))
                head = f"{label:<10} {n:>6} {0.002:>8.4f} {f'{x:.1f} ({c:.1f})':>16}"
                lines.append(head + "".join(f" {r:>16}" for r in ratios))
        if "crazyflow_one_core" in result:
            lines.append(
                "cf 1 core: crazyflow's process held to one CPU and XLA to one thread (bmo3d steps on one core)"
            )
    if "load_average" in result:
        lines.append(f"load average {result['load_average']:.1f} (the machine is shared: CPU time in brackets)")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_table(bench_physics()))
