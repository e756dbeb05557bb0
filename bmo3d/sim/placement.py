"""Initial placement of the swarm in the arena: per quadrant (the paper), random, grid or explicit."""

from __future__ import annotations

import numpy as np

from bmo3d.errors import BmoInputError


def place(vehicles, lo: np.ndarray, hi: np.ndarray, min_separation: float, rng: np.random.Generator,
          within: tuple[np.ndarray, float] | None = None) -> np.ndarray:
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
        side = int(np.ceil(np.sqrt(n)))
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], side), np.linspace(lo[1], hi[1], side))
        return np.stack([gx.ravel(), gy.ravel()], axis=1)[:n]
    mid = (lo + hi) / 2
    if vehicles.placement == "quadrants":
        boxes = [(np.array([mid[0], mid[1]]), hi), (np.array([lo[0], mid[1]]), np.array([mid[0], hi[1]])),
                 (lo, mid), (np.array([mid[0], lo[1]]), np.array([hi[0], mid[1]]))]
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
