"""The safety layer between the planner and the wire: pure, vectorised functions of ``(N, 3)`` ENU arrays.

:class:`SafetyFilter` applies, in order: non-finite targets replaced by the vehicle's current
position (or dropped when that is unknown too); the horizontal step limited to ``max_step``;
targets pushed apart to ``min_separation``; everything clamped into the geofence (box or cylinder,
floor and ceiling). The geofence comes last, so nothing outside it is ever sent; a separation the
fence makes impossible is given up before the fence is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Fence:
    """A resolved geofence in the swarm ENU frame (metres)."""

    shape: str  # "box" | "cylinder"
    lo: np.ndarray  # (2,) box min x, y (already shrunk by the margin)
    hi: np.ndarray  # (2,) box max x, y
    center: np.ndarray  # (2,) cylinder centre
    radius: float  # cylinder radius (already shrunk)
    floor: float  # lowest z of a flying setpoint
    ceiling: float  # highest z

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """(N,) whether each point lies inside (z checked only between floor and ceiling)."""
        p = np.asarray(p, dtype=float)
        if self.shape == "box":
            ok = np.all((p[:, :2] >= self.lo - tol) & (p[:, :2] <= self.hi + tol), axis=1)
        else:
            ok = np.linalg.norm(p[:, :2] - self.center, axis=1) <= self.radius + tol
        return ok & (p[:, 2] >= self.floor - tol) & (p[:, 2] <= self.ceiling + tol)


def clamp_to_fence(targets: np.ndarray, fence: Fence, flies: bool = True) -> np.ndarray:
    """Targets ``(N, 3)`` moved to the nearest point of the fence; z clamped only when ``flies``."""
    t = np.array(targets, dtype=float)
    if fence.shape == "box":
        t[:, :2] = np.clip(t[:, :2], fence.lo, fence.hi)
    else:
        d = t[:, :2] - fence.center
        r = np.linalg.norm(d, axis=1)
        out = r > fence.radius
        t[out, :2] = fence.center + d[out] * (fence.radius / r[out])[:, None]
    if flies:
        t[:, 2] = np.clip(t[:, 2], fence.floor, fence.ceiling)
    return t


def limit_step(targets: np.ndarray, current: np.ndarray, max_step: float) -> np.ndarray:
    """Targets no farther than ``max_step`` horizontally from ``current`` (both ``(N, 3)``)."""
    t = np.array(targets, dtype=float)
    d = t[:, :2] - current[:, :2]
    r = np.linalg.norm(d, axis=1)
    far = r > max_step
    t[far, :2] = current[far, :2] + d[far] * (max_step / r[far])[:, None]
    return t


def separate(targets: np.ndarray, min_separation: float, planar: bool = True, iterations: int = 50) -> np.ndarray:
    """Targets pushed apart pairwise until no two are closer than ``min_separation`` (or iterations run out).

    Each too-close pair moves apart symmetrically along the line joining them (in x, y when
    ``planar``); coincident pairs split along a fixed direction chosen by index. O(N^2) per pass.
    """
    t = np.array(targets, dtype=float)
    n = len(t)
    if n < 2 or min_separation <= 0:
        return t
    dims = 2 if planar else 3
    want = min_separation * (1.0 + 1e-6)
    for _ in range(iterations):
        d = t[:, None, :dims] - t[None, :, :dims]  # (N, N, dims)
        r = np.linalg.norm(d, axis=2)
        np.fill_diagonal(r, np.inf)
        close = r < min_separation
        if not close.any():
            break
        zero = r < 1e-9
        if zero.any():  # coincident: split along an index-dependent direction
            ang = np.arange(n)[:, None] * 2.399963 - np.arange(n)[None, :] * 2.399963
            d[zero, 0], d[zero, 1] = np.cos(ang[zero]), np.sin(ang[zero])
            if dims == 3:
                d[zero, 2] = 0.0
            r = np.where(zero, 1.0, r)
        with np.errstate(invalid="ignore", divide="ignore"):
            push = np.where(close, (want - r) / 2.0 / r, 0.0)  # (N, N) half the overlap each
        t[:, :dims] += np.einsum("ij,ijk->ik", push, d)
    return t


def min_pairwise_distance(p: np.ndarray, planar: bool = True) -> float:
    p = np.asarray(p, dtype=float)[:, : (2 if planar else 3)]
    if len(p) < 2:
        return float("inf")
    r = np.linalg.norm(p[:, None] - p[None], axis=2)
    np.fill_diagonal(r, np.inf)
    return float(r.min())


class SafetyFilter:
    """Every setpoint the bridge sends goes through here.

    Args:
        fence: the geofence; max_step: horizontal limit from the current position (m);
        min_separation: between commanded targets (m); flies: whether z is commanded.
    """

    def __init__(self, fence: Fence, max_step: float, min_separation: float, flies: bool):
        self.fence, self.max_step, self.min_separation, self.flies = fence, float(max_step), float(min_separation), flies
        self.replaced = 0  # non-finite targets seen

    def __call__(self, targets: np.ndarray, current: np.ndarray) -> np.ndarray:
        """Safe targets ``(N, 3)``; rows whose current position is unknown (non-finite) stay NaN."""
        t = np.array(targets, dtype=float)
        cur = np.asarray(current, dtype=float)
        bad = ~np.isfinite(t).all(axis=1)
        self.replaced += int(bad.sum())
        t[bad] = cur[bad]
        known = np.isfinite(t).all(axis=1)
        out = np.full_like(t, np.nan)
        if not known.any():
            return out
        s = limit_step(t[known], cur[known], self.max_step)
        s = clamp_to_fence(s, self.fence, self.flies)
        s = separate(s, self.min_separation, planar=True)
        out[known] = clamp_to_fence(s, self.fence, self.flies)
        return out
