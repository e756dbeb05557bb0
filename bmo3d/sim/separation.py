"""Keeping robots apart and counting when they touch.

Two mechanisms, both vectorised with a k-d tree (no N x N matrix):
- ``spread_targets``: targets closer than the minimum separation are pushed apart (a few relaxation
  sweeps), so two robots sent to the same point end up ``r_min`` apart instead of fighting for it.
- ``repulsion_w``: a velocity offset pushing apart robots that come closer than ``r_min`` in transit.
Collisions are read from MuJoCo contacts whose two geoms belong to different robots.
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
                   sweeps: int = 8) -> np.ndarray:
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
        fb = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)[:, :dim]
        fb2, _ = _unit_diff(pos_w[i, :dim], pos_w[j, :dim], fb)
        u, dist = _unit_diff(t[i, :dim], t[j, :dim], fb2)
        push = 0.5 * (r_min - dist)[:, None] * u
        delta = np.zeros((len(t), dim))
        for k in range(dim):
            delta[:, k] = np.bincount(i, push[:, k], len(t)) - np.bincount(j, push[:, k], len(t))
        t[:, :dim] += delta
    return t


def repulsion_w(pos_w: np.ndarray, r_min: float, gain: float, planar: bool) -> np.ndarray:
    """(N, 3) velocity offsets pushing apart robots closer than ``r_min`` (m/s, linear in the overlap)."""
    dim = 2 if planar else 3
    n = len(pos_w)
    out = np.zeros((n, 3))
    pairs = _close_pairs(pos_w[:, :dim], r_min)
    if len(pairs) == 0:
        return out
    i, j = pairs[:, 0], pairs[:, 1]
    ang = _GOLDEN * (i + 1)
    fb = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)[:, :dim]
    u, dist = _unit_diff(pos_w[i, :dim], pos_w[j, :dim], fb)
    push = gain * ((r_min - dist) / r_min)[:, None] * u
    for k in range(dim):
        out[:, k] = np.bincount(i, push[:, k], n) - np.bincount(j, push[:, k], n)
    return out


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
