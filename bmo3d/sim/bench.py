"""Physics benchmark: simulated seconds per wall-clock second, one thread, robots under their controllers.

Quadrotors hover at their start points; waterbots head for a waypoint 1 m away; Bflybots run a 10 cm
turn-and-drive step. Each figure is the best of ``repeats`` timed chunks (the machine is shared).

Measured 2026-12-15 on the shared 2-core development machine, MuJoCo 4.0.1, dt = 4 ms, one thread (numba
kernels for the quadrotor, waterbot and Bflybot controllers, the contact filter for quadrotors; no
spring/damper pass for the free bodies), timed by CPU time at load average 10-22 (README, Performance):
quadrotors 10 / 100 / 1000: ~160-250x / ~42-65x / ~3.9-4.6x real time (bare MuJoCo ~890-950x /
~110-130x / ~5.8-10.4x); waterbots 100: ~29-32x (bare ~45-50x). Before this round, same conditions:
~120-225x / ~31-53x / ~3.5-4.4x (bare ~5.1-7.8x at 1000), waterbots ~18-34x. At load ~3 the bench gave
~250x / ~70x / ~3.7-5.5x, waterbots ~32-36x. Bflybots 100, on their planar root with the wheels'
traction computed (models/bflybot.xml), interleaved with the tree before: ~34-39x by the wall clock at
load 2.3-2.5 (bare ~59-61x), ~33-35x by CPU time at load 2-6; on MuJoCo floor contacts ~6.0-6.7x (bare
~8.5-9.1x).
``bare MuJoCo`` is ``mj_step`` of the same scene after the warm-up, its wrench and controls held: the gap
to it is the work outside MuJoCo.

Where a step goes: 100 Bflybots, MuJoCo ~60% (collision and kinematics; the three floor contacts per
robot were ~70% of a step before the ground model), the safety layer ~25%, the Bflybot kernel with
the traction ~7%. 1 000 quadrotors: MuJoCo ~60%
(kinematics, velocities and bias forces of free bodies), the safety layer's compiled screen ~25-30%, the
contact filter ~9%, the controllers ~5%.

``bench_actuation`` is the measurement behind writing rotor wrenches into ``xfrc_applied``: bare
``mj_step`` with four per-rotor site actuators per quadrotor against the summed wrench. Same machine:
100 quadrotors 2.8k steps/s with site actuators vs 19.6k with xfrc_applied; 500 quadrotors 75 steps/s
vs 3.3k (the actuator cost grows with the square of N, the wrench cost linearly).
"""

from __future__ import annotations

import time

import numpy as np

from bmo3d.conventions import GRAVITY
from bmo3d.sim.world import MIN_SEPARATION, build_world

DEFAULT_COUNTS = {"quadrotor": (10, 100, 1000), "waterbot": (100,), "bflybot": (100,)}


def _grid(n: int, spacing: float, z: float) -> np.ndarray:
    side = int(np.ceil(np.sqrt(n)))
    ij = np.stack(np.meshgrid(np.arange(side), np.arange(side), indexing="ij"), -1).reshape(-1, 2)[:n]
    xy = (ij - 0.5 * (side - 1)) * spacing
    return np.column_stack([xy, np.full(n, z)])


def _world(kind: str, n: int, safety: bool = True):
    spacing = 1.5 * MIN_SEPARATION[kind]
    pos = _grid(n, spacing, 2.0 if kind == "quadrotor" else 0.0)
    world = build_world(kind, n, pos, safety=safety)
    targets = pos.copy()
    if kind == "waterbot":
        targets[:, 0] += 1.0
    elif kind == "bflybot":
        targets[:, 1] += 0.1
    world.set_targets(targets)
    return world


def _timed(world, steps: int, repeats: int, bare: bool) -> float:
    """Best-of-``repeats`` simulated seconds per wall second of ``steps`` steps: the World's step (robots
    under their controllers) or, with ``bare``, plain ``mj_step`` of the same scene with the wrench
    (``xfrc_applied``) and any actuator controls held fixed."""
    import mujoco  # noqa: PLC0415

    m, d, best = world.model, world.data, 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        if bare:
            for _ in range(steps):
                mujoco.mj_step(m, d)
        else:
            world.step(steps)
        best = max(best, steps * world.dt / (time.perf_counter() - t0))
    return best


def _steps(world, n: int, sim_seconds: float | None) -> int:
    if sim_seconds is None:
        sim_seconds = 0.2 if n >= 500 else 0.5
    return max(1, int(round(sim_seconds / world.dt)))


def real_time_factor(
    kind: str, n: int, sim_seconds: float | None = None, repeats: int = 5, safety: bool = True
) -> float:
    """Best-of-``repeats`` simulated seconds per wall second for ``n`` robots of ``kind``."""
    world = _world(kind, n, safety)
    steps = _steps(world, n, sim_seconds)
    world.step(max(1, steps // 5))  # warm-up
    return _timed(world, steps, repeats, bare=False)


def bare_mujoco_factor(kind: str, n: int, sim_seconds: float | None = None, repeats: int = 5) -> float:
    """Best-of-``repeats`` real-time factor of bare ``mj_step`` on the same scene as
    :func:`real_time_factor`, its wrench fixed at what the controllers last wrote: the cost inside
    MuJoCo alone (the rest of the World's step is the overhead outside it)."""
    world = _world(kind, n, True)
    steps = _steps(world, n, sim_seconds)
    world.step(max(1, steps // 5))  # warm-up under the controllers: realistic wrench and contacts
    return _timed(world, steps, repeats, bare=True)


def bench_physics(counts: dict | None = None, sim_seconds: float | None = None, repeats: int = 5) -> dict:
    """``{"real_time_factor": {kind: {str(n): x}}, "without_safety": {...}, "bare_mujoco": {...},
    "dt": {kind: s}}``: robots under their controllers with the safety layer (the default), without it,
    and bare ``mj_step`` of the same scene with the wrench fixed (MuJoCo's share of the time)."""
    counts = DEFAULT_COUNTS if counts is None else counts
    out: dict = {"real_time_factor": {}, "without_safety": {}, "bare_mujoco": {}, "dt": {}}
    for kind, ns in counts.items():
        ns = (ns,) if isinstance(ns, int) else tuple(ns)
        out["real_time_factor"][kind] = {str(n): real_time_factor(kind, n, sim_seconds, repeats) for n in ns}
        out["without_safety"][kind] = {
            str(n): real_time_factor(kind, n, sim_seconds, repeats, safety=False) for n in ns
        }
        out["bare_mujoco"][kind] = {str(n): bare_mujoco_factor(kind, n, sim_seconds, repeats) for n in ns}
        out["dt"][kind] = _world(kind, 1).dt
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
    """A plain-text table of a :func:`bench_physics` result."""
    lines = [f"{'robot':<10} {'N':>6} {'dt (s)':>8} {'x real time':>12} {'without safety':>15} {'bare MuJoCo':>12}"]
    for kind, by_n in result["real_time_factor"].items():
        dt = result.get("dt", {}).get(kind, float("nan"))
        for n, x in by_n.items():
            unsafe = result.get("without_safety", {}).get(kind, {}).get(n, float("nan"))
            bare = result.get("bare_mujoco", {}).get(kind, {}).get(n, float("nan"))
            lines.append(f"{kind:<10} {n:>6} {dt:>8.4f} {x:>12.1f} {unsafe:>15.1f} {bare:>12.1f}")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_table(bench_physics()))
