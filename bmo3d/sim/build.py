"""Building a world: one MuJoCo model, or several shards of one for a swarm MuJoCo would compile slowly
(:mod:`bmo3d.sim.shards`); and warming a kind's kernels up before a process must answer in real time."""

from __future__ import annotations

import numpy as np

from bmo3d.safety.layer import Fence
from bmo3d.sim.arena import ArenaSpec, SourceMarker
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.physics_cfg import PhysicsCfg
from bmo3d.sim.scene import build_scene
from bmo3d.sim.shards import build_sharded
from bmo3d.sim.sizing import SHARD_ABOVE, SHARD_ROBOTS
from bmo3d.sim.world import World


def build_world(
    kind: str,
    n: int,
    initial_positions,
    arena: ArenaSpec | None = None,
    sources=(),
    yaws=None,
    dt: float | None = None,
    min_separation: float | None = None,
    safety: bool = True,
    fence: Fence | None = None,
    physics: PhysicsCfg | None = None,
    seed: int = 0,
    payload: float = 0.0,
    shard_robots: int | None = None,
) -> World:
    """Build a world of ``n`` robots of ``kind`` at ``initial_positions`` (N, 3), world ENU metres.

    Ground and water robots ignore the given z (they stand on the floor / float at their waterline);
    a quadrotor given a z below its resting height stands on the ground, above it starts hovering.
    ``physics`` turns on aerodynamic effects (:mod:`bmo3d.sim.effects`; their wind is drawn from
    ``seed``); ``payload`` (kg) is carried at each robot's centre of mass. The same arguments give
    the same world. More than :data:`~bmo3d.sim.sizing.SHARD_ABOVE` robots are split into several
    MuJoCo models of :data:`~bmo3d.sim.sizing.SHARD_ROBOTS` (:mod:`bmo3d.sim.shards`); ``shard_robots``
    splits more than that many into shards of that many instead.
    """
    spec = kind_spec(kind)
    pos = np.asarray(initial_positions, dtype=float).reshape(n, 3)
    yaw0 = np.zeros(n) if yaws is None else np.asarray(yaws, dtype=float).reshape(n)
    frame = pos.copy()
    frame[:, 2] = spec.frame_z(pos[:, 2])
    markers = [s if isinstance(s, SourceMarker) else SourceMarker(**s) for s in sources]
    kw = dict(min_separation=min_separation, safety=safety, fence=fence, physics=physics, seed=seed)
    above, size = (SHARD_ABOVE, SHARD_ROBOTS) if shard_robots is None else (int(shard_robots),) * 2
    if n > above:  # several MuJoCo models: MuJoCo's compiler costs O(bodies x dofs)
        return build_sharded(kind, frame, yaw0, arena or ArenaSpec(), markers, dt, payload, size, **kw)
    scene = build_scene(kind, n, frame, yaw0, arena or ArenaSpec(), markers, dt=dt, payload=payload)
    return World(scene, yaw0, **kw)  # type: ignore[arg-type]


def warm_up(kind: str) -> None:
    """Compile (or load from numba's disk cache) the kernels a world of ``kind`` runs, on a throwaway
    world of two robots crossing each other's path, with and without the safety layer.

    A process that must answer in real time (the MAVLink simulator's heartbeats) calls it first, so
    its first physics step does not stall for seconds on a cold cache.
    """
    if not kind_spec(kind).physics:
        return
    sep = kind_spec(kind).min_separation
    z = kind_spec(kind).hover_altitude or 0.0
    start = np.array([[0.0, 0.0, z], [1.5 * sep + 0.5, 0.0, z]])
    for safety in (True, False):
        w = build_world(kind, 2, start, safety=safety)
        w.set_targets(start[::-1].copy())
        w.step(100)
