"""Targets spread apart (bmo3d.sim.separation.spread_targets): its compiled sweep is the numpy relaxation to
the bit, and a crowd sent to one point ends about the radius apart."""

from __future__ import annotations

import numpy as np
from scipy.spatial import KDTree

from bmo3d.sim.separation import spread_targets

GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


def _numpy_spread(targets, pos, r_min, planar, sweeps=60):
    """The relaxation in numpy, the reference the kernel follows operation by operation."""
    dim = 2 if planar else 3
    t = np.asarray(targets, dtype=float).copy()
    for _ in range(sweeps):
        pairs = KDTree(t[:, :dim], leafsize=16).query_pairs(r_min * (1.0 - 1e-6), output_type="ndarray")
        if len(pairs) == 0:
            break
        i, j = pairs[:, 0], pairs[:, 1]
        ang = GOLDEN * (i + 1)
        fb = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        d = t[i, :2] - t[j, :2] + pos[i, :2] - pos[j, :2]
        small = np.linalg.norm(d, axis=1) < 1e-9
        d[small] = fb[small]
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        dz2 = (t[i, 2] - t[j, 2]) ** 2 if dim == 3 else 0.0
        need = np.sqrt(np.maximum(r_min**2 - dz2, 0.0))
        have = np.linalg.norm(t[i, :2] - t[j, :2], axis=1)
        push = 0.5 * np.maximum(need - have, 0.0)[:, None] * u * 1.0001
        for k in range(2):
            t[:, k] += np.bincount(i, push[:, k], len(t)) - np.bincount(j, push[:, k], len(t))
    return t


def test_the_compiled_sweep_is_the_numpy_relaxation_bit_for_bit():
    rng = np.random.default_rng(5)
    for s in range(150):  # crowds with coincident targets and robots, flat and not, 2-D and 3-D
        n = int(rng.integers(2, 60))
        t, p = rng.uniform(-3, 3, (n, 3)), rng.uniform(-3, 3, (n, 3))
        if s % 3 == 0:
            t[: n // 2] = t[0]
        if s % 5 == 0:
            p[: n // 3] = p[0]
        if s % 4 == 0:
            t[:, 2] = 0.0
        r, planar = float(rng.uniform(0.3, 3.0)), bool(s % 2)
        np.testing.assert_array_equal(spread_targets(t, p, r, planar), _numpy_spread(t, p, r, planar))


def test_a_crowd_sent_to_one_point_ends_about_the_radius_apart():
    rng = np.random.default_rng(1)
    pos = np.column_stack([rng.uniform(-10, 10, (20, 2)), np.zeros(20)])
    t = spread_targets(np.zeros((20, 3)), pos, 1.0, planar=True, sweeps=400)
    d = np.linalg.norm(t[:, None, :2] - t[None, :, :2], axis=2) + np.eye(20) * 9.0
    assert d.min() > 1.0 - 1e-3 and np.abs(t[:, 2]).max() == 0.0
