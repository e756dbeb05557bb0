"""Initial placement of the swarm in the arena: per quadrant (the paper), random, grid or explicit."""

from __future__ import annotations

import numpy as np

from bmo3d.errors import BmoInputError


def place(
    vehicles,
    lo: np.ndarray,
    hi: np.ndarray,
    min_separation: float,
    rng: np.random.Generator,
    within: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """``(N, 2)`` initial (x, y) positions inside the box ``[lo, hi]`` (less the margin).

    ``quadrants`` gives each quadrant an equal share (the first ones get the remainder) placed at
    random; random placements keep ``min_separation`` between robots (rejection sampling) and, with
    ``within = (centre, radius)``, stay inside that circle.
    """
    n = vehicles.count
    if vehicles.placement == "explicit":
        return np.asarray([p[:2] for p in vehicles.positions], dtype=float)
    lo = lo + vehicles.margin
    hi = hi - vehicles.margin
    if np.any(hi <= lo):
        raise BmoInputError("vehicles.margin: leaves no room in the arena")
    if vehicles.placement == "grid":
        return _grid(n, lo, hi, min_separation, within)
    mid = (lo + hi) / 2
    if vehicles.placement == "quadrants":
        boxes = [
            (np.array([mid[0], mid[1]]), hi),
            (np.array([lo[0], mid[1]]), np.array([mid[0], hi[1]])),
            (lo, mid),
            (np.array([mid[0], lo[1]]), np.array([hi[0], mid[1]])),
        ]
        which = np.arange(n) % 4
    else:
        boxes = [(lo, hi)]
        which = np.zeros(n, dtype=int)
    out = np.zeros((n, 2))
    for i in range(n):  # placement happens once; rejection keeps robots apart
        for _attempt in range(2000):
            b_lo, b_hi = boxes[which[i]]
            p = rng.uniform(b_lo, b_hi)
            if within is not None and np.linalg.norm(p - within[0]) > within[1]:
                continue
            if i == 0 or np.min(np.linalg.norm(out[:i] - p, axis=1)) >= min_separation:
                break
        else:
            raise BmoInputError(f"vehicles.count: cannot place {n} robots {min_separation} m apart in the arena")
        out[i] = p
    return out


def _grid(n: int, lo: np.ndarray, hi: np.ndarray, min_separation: float, within) -> np.ndarray:
    """The first ``n`` points of the finest square grid (inside ``within``, if given) that holds them."""
    for side in range(int(np.ceil(np.sqrt(n))), 4 * int(np.ceil(np.sqrt(n))) + 8):
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], side), np.linspace(lo[1], hi[1], side))
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        if within is not None:
            pts = pts[np.linalg.norm(pts - within[0], axis=1) <= within[1]]
        if len(pts) >= n:
            spacing = float(np.min((hi - lo) / max(side - 1, 1)))
            if spacing < min_separation:
                break
            return pts[:n]
    raise BmoInputError(f"vehicles.count: a grid of {n} robots {min_separation} m apart does not fit in the arena")


def run_rngs(seed: int) -> list[np.random.Generator]:
    """The independent generators of one run: placement, sensing, radio, localisation."""
    return np.random.default_rng(seed).spawn(4)


def circle_boundary(arena):
    """(centre (2,), radius) of a round arena (``boundary = "circle"``), or ``None``."""
    if arena.boundary != "circle":
        return None
    return np.asarray(arena.origin) + np.asarray(arena.size) / 2, float(min(arena.size)) / 2


def initial_positions(mission, rng: np.random.Generator) -> np.ndarray:
    """``(N, 3)`` start positions of a mission's vehicles in the mission frame.

    On a sphere arena: uniform on the sphere (or the explicit positions projected onto it).
    Otherwise :func:`place` in the arena box (inside a round arena's circle), z = 0 unless given.
    """
    from bmo3d.sim.world import MIN_SEPARATION

    v, a = mission.vehicles, mission.arena
    if a.shape == "sphere":
        from bmo3d.geometry import Sphere

        sphere = Sphere(a.radius)
        if v.placement == "explicit":
            return sphere.contain(np.asarray(v.positions, dtype=float))
        return sphere.sample(v.count, rng)
    sep = v.min_separation if v.min_separation is not None else MIN_SEPARATION.get(v.type, 0.0)
    within = circle_boundary(a)
    if within is not None:
        within = (within[0], within[1] - v.margin)
    lo = np.asarray(a.origin, dtype=float)
    xy = place(v, lo, lo + np.asarray(a.size, dtype=float), sep, rng, within)
    z = np.zeros(v.count)
    if v.placement == "explicit":
        z = np.asarray([p[2] if len(p) == 3 else 0.0 for p in v.positions])
    return np.column_stack([xy, z])
