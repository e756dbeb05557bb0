"""The paper's equations written as plain per-Bfly loops.

A reference for the tests (the vectorised phases must give the same l-mates) and the baseline of
``bmo3d bench algorithm``. O(N^2 log N) Python work per iteration: for small N only.
"""

from __future__ import annotations

import math

import numpy as np

from bmo3d.algorithm import bmo
from bmo3d.algorithm.bmo import MIN_DISTANCE


def _dist(a, b):
    s = 0.0
    for c in range(len(a)):
        s += (a[c] - b[c]) * (a[c] - b[c])
    return max(math.sqrt(s), MIN_DISTANCE)


def lmates_loop(uv, fitness, positions, radius=None, heard=None) -> np.ndarray:
    """l-mate selection by the paper's rule: sort by received UV (descending), take the first j
    with ``UV_i < UV_j`` and ``f_i < f_j``; ties in the order go to the lower index.

    ``radius``: only Bflies within it share UV and count as candidates; ``heard[i][j]``: i received j.
    """
    uv = [float(v) for v in uv]
    fitness = [float(v) for v in fitness]
    pts = [list(map(float, p)) for p in positions]
    n = len(pts)

    def near(j, k):
        return radius is None or _dist(pts[j], pts[k]) <= radius

    block = bmo.SUM_BLOCK  # read now: the tests vary it
    norm = []
    for j in range(n):
        s = 0.0
        for b0 in range(0, n, block):  # block sums in order, each one term at a time in index order
            part = 0.0
            for k in range(b0, min(n, b0 + block)):
                if k != j and near(j, k):
                    part += 1.0 / _dist(pts[j], pts[k])
            s += part
        norm.append(s)
    lmates = []
    for i in range(n):
        received = []
        for j in range(n):
            if j != i and near(i, j) and (heard is None or heard[i][j]):
                share = uv[j] / norm[j] if norm[j] > 0 else 0.0
                received.append((share * (1.0 / _dist(pts[i], pts[j])), j))
        received.sort(key=lambda r: (-r[0], r[1]))
        mate = i
        for _, j in received:
            if uv[i] < uv[j] and fitness[i] < fitness[j]:
                mate = j
                break
        lmates.append(mate)
    return np.array(lmates)


def iteration_loop(uv, fitness, positions, b1, b2, step_size):
    """One whole BMO iteration (UV update, distribution, selection, movement) as plain loops.

    ``fitness`` is the value sensed at ``positions``. Returns ``(uv, lmates, positions)``.
    """
    n = len(uv)
    uv = [max(0.0, b1 * float(uv[i]) + b2 * float(fitness[i])) for i in range(n)]
    lmates = lmates_loop(uv, fitness, positions)
    new = []
    for i in range(n):
        m = int(lmates[i])
        p = [float(v) for v in positions[i]]
        if m != i:
            q = positions[m]
            d = math.sqrt(sum((float(q[c]) - p[c]) ** 2 for c in range(len(p))))
            if d > MIN_DISTANCE:
                p = [p[c] + step_size * (float(q[c]) - p[c]) / d for c in range(len(p))]
        new.append(p)
    return np.array(uv), lmates, np.array(new)
