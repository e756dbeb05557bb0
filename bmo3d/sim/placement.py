"""Initial placement of a swarm in a box: per quadrant (the paper), at random or on a grid."""

from __future__ import annotations

import numpy as np

from bmo3d.core.errors import BmoInputError


def place(
    n: int,
    how: str,
    lo: np.ndarray,
    hi: np.ndarray,
    min_separation: float,
    rng: np.random.Generator,
    within: tuple[np.ndarray, float] | None = None,
) -> np.ndarray:
    """``(n, 2)`` initial (x, y) positions inside the box ``[lo, hi]``, placed ``how``.

    ``"quadrants"`` gives each quadrant an equal share (the first ones get the remainder) placed at
    random, ``"random"`` places anywhere in the box, both keeping ``min_separation`` between robots
    (rejection sampling) and, with ``within = (centre, radius)``, inside that circle; ``"grid"``: the
    finest square grid that holds them.
    """
    if how == "grid":
        return _grid(n, lo, hi, min_separation, within)
    mid = (lo + hi) / 2
    if how == "quadrants":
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
