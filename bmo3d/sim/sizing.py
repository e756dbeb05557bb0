"""How much memory MuJoCo is given for a scene (pure: the mission layer estimates a run without loading MuJoCo)."""

from __future__ import annotations

#: A swarm of more robots than this is split into several MuJoCo models (:mod:`bmo3d.sim.shards`); up
#: to it, one model (what the viewer, the MAVLink bridge and MuJoCo's rays need).
SHARD_ABOVE = 1024
#: Robots per shard of a split swarm: ~1 ms of set-up a robot at 512 Bflybots, 1.7 ms at 1 024
#: (MuJoCo's compiler costs O(bodies x dofs); docs/scale.md).
SHARD_ROBOTS = 512


def arena_bytes(n: int, nbody: int | None = None) -> int:
    """MuJoCo's arena for ``n`` robots in a scene of ``nbody`` bodies (world included): its broad phase
    takes ``nbody (nbody - 1) / 2`` ints of stack a step (it writes only the candidate pairs: address
    space more than resident memory; docs/scale.md); contacts and constraints ~96 kB per robot (room for three
    contacts a robot and robots touching). Without ``nbody``, an upper bound for up to six bodies a
    robot (the mission layer estimates a run before any MuJoCo model exists). MuJoCo's own default
    grows faster (1.2 MB per robot at 200 Bflybots on floor contacts) and fails to allocate for a few
    thousand robots."""
    pairs = 24 * n * n if nbody is None else nbody * (nbody - 1) // 2
    return 16 * 2**20 + 4 * pairs + 96 * 1024 * n


def swarm_arena_bytes(n: int) -> int:
    """MuJoCo's arenas for a swarm of ``n`` robots: one scene up to :data:`SHARD_ABOVE`, else one per shard
    of :data:`SHARD_ROBOTS` (upper bounds, as :func:`arena_bytes` without ``nbody``)."""
    full, rest = divmod(n, SHARD_ROBOTS) if n > SHARD_ABOVE else (0, n)
    return full * arena_bytes(SHARD_ROBOTS) + (arena_bytes(rest) if rest else 0)
