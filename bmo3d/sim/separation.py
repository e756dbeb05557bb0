"""Targets robots can reach without crowding, and counting when robots touch.

- ``spread_targets``: targets closer than the minimum separation are pushed apart (a few relaxation
  sweeps, a k-d tree, no N x N matrix), so two robots sent to the same point end up ``r_min`` apart
  instead of fighting for it. Closeness is measured in 3-D for quadrotors (``planar=False``) and in the
  plane otherwise; targets are always pushed apart horizontally (spreading quadrotor targets vertically
  sends some into the ground). Keeping robots apart in transit is the safety layer's job
  (:mod:`bmo3d.safety`).
- ``contact_pairs``: collisions, read from MuJoCo contacts whose two geoms belong to different robots.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

_GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


def _close_pairs(x: np.ndarray, r: float) -> np.ndarray:
    if len(x) < 2:
        return np.zeros((0, 2), dtype=int)
    return cKDTree(x).query_pairs(r, output_type="ndarray")


def _unit_diff(a: np.ndarray, b: np.ndarray, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors a - b (rows), using ``fallback`` rows where a == b; and the distances."""
    d = a - b
    dist = np.linalg.norm(d, axis=1)
    small = dist < 1e-9
    d[small] = fallback[small]
    return d / np.linalg.norm(d, axis=1, keepdims=True), dist


def spread_targets(targets_w: np.ndarray, pos_w: np.ndarray, r_min: float, planar: bool,
                   sweeps: int = 60) -> np.ndarray:
    """(N, 3) targets moved apart so that no two are closer than about ``r_min``.

    Coincident targets separate along the line between the robots' current positions (or, if those
    coincide too, along a direction fixed by the robots' indices): deterministic.
    """
    dim = 2 if planar else 3
    t = np.asarray(targets_w, dtype=float).copy()
    for _ in range(sweeps):
        pairs = _close_pairs(t[:, :dim], r_min * (1.0 - 1e-6))
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        ang = _GOLDEN * (i + 1)
        fb = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        # push along targets' difference plus robots' difference: targets keep the robots' order, so
        # fewer paths cross on the way (crossings in a packed swarm are where contacts happen)
        u, _ = _unit_diff(t[i, :2] - t[j, :2] + pos_w[i, :2] - pos_w[j, :2], np.zeros((len(i), 2)), fb)
        dz2 = (t[i, 2] - t[j, 2]) ** 2 if dim == 3 else 0.0
        need = np.sqrt(np.maximum(r_min**2 - dz2, 0.0))  # horizontal distance that restores r_min
        have = np.linalg.norm(t[i, :2] - t[j, :2], axis=1)
        push = 0.5 * np.maximum(need - have, 0.0)[:, None] * u * 1.0001
        for k in range(2):
            t[:, k] += np.bincount(i, push[:, k], len(t)) - np.bincount(j, push[:, k], len(t))
    return t


def contact_pairs(data, geom_robot: np.ndarray, n: int) -> np.ndarray:
    """Sorted unique codes ``i * n + j`` (i < j) of robot pairs whose geoms touch in ``data``."""
    nc = data.ncon
    if nc == 0:
        return np.zeros(0, dtype=np.int64)
    rob = geom_robot[data.contact.geom[:nc]]  # (nc, 2)
    keep = (rob[:, 0] >= 0) & (rob[:, 1] >= 0) & (rob[:, 0] != rob[:, 1])
    if not keep.any():
        return np.zeros(0, dtype=np.int64)
    rob = np.sort(rob[keep], axis=1).astype(np.int64)
    return np.unique(rob[:, 0] * n + rob[:, 1])
