"""A mission's robots in the physics: the run's random streams, where the robots start, the arena
fence and the world they live in.

This is what reads a :class:`~bmo3d.mission.schema.Mission` to set up :mod:`bmo3d.sim` (which takes plain
arguments) for the mission loop (:mod:`bmo3d.mission.run`) and the MAVLink layer. Positions are in
the mission frame (the arena's lower-left corner at ``arena.origin``); the MuJoCo world of a run is
centred on the arena, ``offset`` (:func:`world_offset`) away.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bmo3d.algorithm.planner import MissionPlanner
from bmo3d.algorithm.registry import make_planner
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box, Disc, Sphere
from bmo3d.safety.layer import Fence
from bmo3d.sim.comms import Channel
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.placement import place


class RunStreams(NamedTuple):
    """The independent random streams of one run, each named for what draws from it."""

    placement: np.random.Generator
    sensing: np.random.Generator
    radio: np.random.Generator
    localisation: np.random.Generator


def run_streams(seed: int) -> RunStreams:
    """The run's streams for ``seed`` (numpy's ``spawn``: independent, and the same for the same seed)."""
    return RunStreams(*np.random.default_rng(seed).spawn(4))


def safety_radius(mission) -> float:
    """The smallest center distance the mission's robots keep (m): ``vehicles.min_separation``, else
    their kind's (0 for points)."""
    v = mission.vehicles
    return float(v.min_separation) if v.min_separation is not None else kind_spec(v.type).min_separation


def circle_boundary(arena):
    """(centre (2,), radius) of a round arena (``boundary = "circle"``), or ``None``."""
    if arena.boundary != "circle":
        return None
    return np.asarray(arena.origin) + np.asarray(arena.size) / 2, float(min(arena.size)) / 2


def initial_positions(mission, rng: np.random.Generator) -> np.ndarray:
    """``(N, 3)`` start positions of a mission's vehicles in the mission frame.

    On a sphere arena: uniform on the sphere (or the explicit positions projected onto it).
    Otherwise the explicit positions (z = 0 unless given), or :func:`~bmo3d.sim.placement.place` in
    the arena box less ``vehicles.margin`` (inside a round arena's circle), z = 0.
    """
    v, a = mission.vehicles, mission.arena
    if a.shape == "sphere":
        sphere = Sphere(a.radius)
        if v.placement == "explicit":
            return sphere.contain(np.asarray(v.positions, dtype=float))
        return sphere.sample(v.count, rng)
    if v.placement == "explicit":
        xy = np.asarray([p[:2] for p in v.positions], dtype=float)
        z = np.asarray([p[2] if len(p) == 3 else 0.0 for p in v.positions])
        return np.column_stack([xy, z])
    sep = safety_radius(mission)
    within = circle_boundary(a)
    if within is not None:
        within = (within[0], within[1] - v.margin)
    lo = np.asarray(a.origin, dtype=float) + v.margin
    hi = np.asarray(a.origin, dtype=float) + np.asarray(a.size, dtype=float) - v.margin
    if np.any(hi <= lo):
        raise BmoInputError("vehicles.margin: leaves no room in the arena")
    xy = place(v.count, v.placement, lo, hi, sep, rng, within)
    return np.column_stack([xy, np.zeros(v.count)])


def arena_fence(mission) -> Fence:
    """The fence the safety layer keeps robots in: the arena (its circle when round), floor to ceiling."""
    a = mission.arena
    lo = np.asarray(a.origin, dtype=float)
    hi = lo + np.asarray(a.size, dtype=float)
    if a.boundary == "circle":
        return Fence.cylinder((lo + hi) / 2, float(min(a.size)) / 2, 0.0, a.ceiling)
    return Fence.box(lo, hi, 0.0, a.ceiling)


def world_offset(mission) -> np.ndarray:
    """(3,) where the mission frame's origin sits in the run's world: the arena's centre on a plane,
    zero on a sphere (whose centre is the origin of both)."""
    offset = np.zeros(3)
    if mission.arena.shape != "sphere":
        offset[:2] = np.asarray(mission.arena.origin, dtype=float) + np.asarray(mission.arena.size, dtype=float) / 2
    return offset


def run_world(mission, start: np.ndarray, markers=(), seed: int | None = None):
    """The world of a run of ``mission`` with its robots at ``start`` (N, 3), mission frame.

    Points get a :class:`~bmo3d.sim.point.PointWorld` (on the arena's sphere, if it is one); the
    other kinds a MuJoCo world 1.25 times the arena with its circles, the source ``markers``
    ((world position, rgba, radius) each) and the safety layer inside :func:`arena_fence`, feeling
    the mission's ``[physics]`` effects (their wind drawn from ``seed``, the mission's by default).
    """
    a = mission.arena
    offset = world_offset(mission)
    if not kind_spec(mission.vehicles.type).physics:
        from bmo3d.sim.point import PointWorld

        return PointWorld(start - offset, dt=1.0, sphere_radius=a.radius if a.shape == "sphere" else None)
    from bmo3d.sim import ArenaSpec, Circle, SourceMarker, build_world
    from bmo3d.sim.sizing import SHARD_ABOVE

    if mission.vehicles.count > SHARD_ABOVE:  # split into MuJoCo shards (bmo3d.sim.shards): no single model
        for key, on in (("physics", mission.physics.any), ("sensing.occlusion", mission.sensing.occlusion)):
            if on:
                raise BmoInputError(
                    f"{key}: needs one MuJoCo model, at most {SHARD_ABOVE} robots "
                    f"(vehicles.count = {mission.vehicles.count} is split into shards)"
                )
    circles = tuple(Circle(tuple(np.asarray(c.center) - offset[:2]), c.radius, tuple(c.rgba)) for c in a.circles)
    arena = ArenaSpec(
        size=float(max(a.size)) * 1.25, circles=circles, surface="auto" if a.surface == "none" else a.surface
    )
    return build_world(
        mission.vehicles.type,
        mission.vehicles.count,
        start - offset,
        arena=arena,
        sources=[SourceMarker(tuple(p), rgba, radius) for p, rgba, radius in markers],
        min_separation=mission.vehicles.min_separation,
        fence=arena_fence(mission).shifted(-offset[:2]),
        physics=mission.physics,
        seed=mission.seed if seed is None else seed,
        payload=mission.vehicles.payload,
    )


#: Targets stay this far (m) inside a mission arena's walls.
ARENA_INSET = 0.02


def mission_space(mission) -> tuple[Box | Disc | Sphere, int]:
    """(space, planning dimension) of a mission's robots: a sphere, the round arena or the arena box
    (inset by :data:`ARENA_INSET`); flying kinds plan in 3-D, everything else on the plane."""
    a = mission.arena
    if a.shape == "sphere":
        return Sphere(a.radius), 3
    dim = 3 if kind_spec(mission.vehicles.type).flies else 2
    lo = np.asarray(a.origin, dtype=float) + ARENA_INSET
    hi = np.asarray(a.origin, dtype=float) + np.asarray(a.size, dtype=float) - ARENA_INSET
    if a.boundary == "circle":
        center = np.asarray(a.origin, dtype=float) + np.asarray(a.size, dtype=float) / 2
        return Disc(center, float(min(a.size)) / 2 - ARENA_INSET, dim), dim
    if dim == 3:
        lo, hi = np.append(lo, -np.inf), np.append(hi, np.inf)
    return Box(lo, hi), dim


def mission_planner(mission, rng_comms: np.random.Generator, n: int | None = None) -> MissionPlanner:
    """The planner for ``mission``'s robots: its ``[planner]`` (BMO's parameters from ``[bmo]``), its
    arena and its radio (``[comms]``). A planner's own randomness is a stream spawned from the radio's
    seed (the radio's own draws are untouched)."""
    n = mission.vehicles.count if n is None else int(n)
    space, dim = mission_space(mission)
    p = mission.planner
    algorithm = make_planner(
        p.name,
        p.config,
        space=space,
        dim=dim,
        n=n,
        rng=rng_comms.spawn(1)[0],
        step_size=mission.bmo.step_size,
        bmo=mission.bmo,
    )
    return MissionPlanner(algorithm, space, dim, n, Channel(n, mission.comms, rng_comms))
