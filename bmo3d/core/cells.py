"""A cell list over x, y (compiled): every pair of points closer than a distance.

- :func:`near_pairs`: every pair closer than ``h``, from cells at least ``h`` wide (only neighbouring
  cells are compared): O(N) for a swarm of bounded density, in the same lexicographic order as a loop
  over all pairs.
- :class:`NearPairs`: the same answer for points that move a little between calls (a Verlet list).

Used by the safety layer (:mod:`bmo3d.safety`) and the simulator's separation (:mod:`bmo3d.sim.separation`).
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.jit import kernel


@kernel
def grid(pos, h):
    """A cell list over x, y (x alone in 1-D) with square cells wider than ``h`` (widened so there are at most about
    4 N + 64): ``(cx, cy)`` (N,) each robot's cell, ``start`` (cells + 1,) and ``order`` (N,) the robots
    of cell ``c = cx * ny + cy`` as ``order[start[c]:start[c + 1]]``, and ``ny``. A robot with a
    coordinate that is not finite goes to cell (0, 0) (its distances are not finite either)."""
    n, d = pos.shape
    lo0, lo1, hi0, hi1 = np.inf, np.inf, -np.inf, -np.inf
    for i in range(n):
        x, y = pos[i, 0], pos[i, 1] if d > 1 else 0.0
        if np.isfinite(x) and np.isfinite(y):
            lo0, hi0, lo1, hi1 = min(lo0, x), max(hi0, x), min(lo1, y), max(hi1, y)
    if lo0 > hi0:
        lo0 = hi0 = lo1 = hi1 = 0.0
    s0, s1 = hi0 - lo0, hi1 - lo1
    cap = 4.0 * n + 64.0
    # the margin keeps robots closer than h in neighbouring cells despite rounding
    w = max(h * (1.0 + 1e-9), max(s0, s1) / cap, 1e-300)
    nx = ny = 1
    if w < np.inf:
        while (s0 / w + 1.0) * (s1 / w + 1.0) > cap:
            w *= 2.0
        nx, ny = int(s0 / w) + 1, int(s1 / w) + 1
    cx, cy = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        x, y = pos[i, 0], pos[i, 1] if d > 1 else 0.0
        if nx * ny > 1 and np.isfinite(x) and np.isfinite(y):
            cx[i], cy[i] = min(int((x - lo0) / w), nx - 1), min(int((y - lo1) / w), ny - 1)
        start[cx[i] * ny + cy[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cx[i] * ny + cy[i]
        order[fill[c]] = i
        fill[c] += 1
    return cx, cy, start, order, ny


@kernel
def near_pairs(pos, h):
    """(P, 2) every pair ``i < j`` with centre distance below ``h``, sorted by ``i`` then ``j`` (the
    order of a loop over all pairs)."""
    n, d = pos.shape
    cx, cy, start, order, ny = grid(pos, h)
    nx = (len(start) - 1) // ny
    out = np.empty((max(n, 16), 2), dtype=np.int64)
    m = 0
    h2 = h * h
    for i in range(n):
        first = m
        for ax in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx)):
            for ay in range(max(cy[i] - 1, 0), min(cy[i] + 2, ny)):
                c = ax * ny + ay
                for q in range(start[c], start[c + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    d2 = 0.0
                    for k in range(d):
                        rk = pos[i, k] - pos[j, k]
                        d2 += rk * rk
                    if d2 < h2:
                        if m == out.shape[0]:
                            grown = np.empty((2 * m, 2), dtype=np.int64)
                            grown[:m] = out
                            out = grown
                        out[m, 0], out[m, 1] = i, j
                        m += 1
        for a in range(first + 1, m):  # the partners of i in increasing order (insertion sort: few)
            j = out[a, 1]
            b = a
            while b > first and out[b - 1, 1] > j:
                out[b, 1] = out[b - 1, 1]
                b -= 1
            out[b, 1] = j
    return out[:m]


@kernel
def within(pos, pairs, h):
    """The rows of ``pairs`` (P, 2) whose points are closer than ``h``, in their order: the distance
    summed as :func:`near_pairs` sums it, so the same pairs pass."""
    d = pos.shape[1]
    keep = np.zeros(len(pairs), dtype=np.bool_)
    h2 = h * h
    for q in range(len(pairs)):
        i, j = pairs[q, 0], pairs[q, 1]
        d2 = 0.0
        for k in range(d):
            rk = pos[i, k] - pos[j, k]
            d2 += rk * rk
        keep[q] = d2 < h2
    return pairs[keep]


@kernel
def largest_move(pos, ref):
    """The largest distance of a point from its place in ``ref`` (``inf`` if one is not finite)."""
    n, d = pos.shape
    worst = 0.0
    for i in range(n):
        s2 = 0.0
        for k in range(d):
            rk = pos[i, k] - ref[i, k]
            s2 += rk * rk
        if not s2 < np.inf:
            return np.inf
        worst = max(worst, s2)
    return np.sqrt(worst)


class NearPairs:
    """``near_pairs(pos, h)`` for points that move a little between calls, the same pairs in the same
    order: the pairs within ``h (1 + skin)`` are listed once, and each call keeps those now closer than
    ``h``, until a point has moved far enough (half the margin, ``2 moved + h`` past the listed reach)
    that a pair could have come within ``h`` unlisted. A linear pass a call instead of the cell list's
    search; one instance per swarm (it keeps the last points)."""

    def __init__(self, skin: float = 0.1) -> None:
        self.skin = float(skin)
        self._ref: np.ndarray | None = None
        self._pairs = np.zeros((0, 2), dtype=np.int64)
        self._h = 0.0
        self.builds = 0  # how often the list was made anew (tests, benches)

    def __call__(self, pos: np.ndarray, h: float) -> np.ndarray:
        return within(pos, self.listed(pos, h), h)

    def listed(self, pos: np.ndarray, h: float) -> np.ndarray:
        """(P, 2) the listed pairs, listed again first if need be: every pair closer than ``h`` now is
        among them (``within(pos, listed, h)`` is ``near_pairs(pos, h)``)."""
        ref = self._ref
        if ref is not None and ref.shape == pos.shape and (h + 2.0 * largest_move(pos, ref)) * (1.0 + 1e-9) < self._h:
            return self._pairs
        self._h = h * (1.0 + self.skin)
        self._ref = np.array(pos, dtype=float)
        self._pairs = near_pairs(self._ref, self._h)
        self.builds += 1
        return self._pairs
