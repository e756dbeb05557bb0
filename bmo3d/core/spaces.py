"""Where Bflies live: a box-bounded Euclidean space or the surface of a sphere.

A space knows how to sample initial positions, keep points inside itself after a move, measure
distances, and take the movement step of the paper (straight in a box, geodesic on a sphere).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bmo3d.core.errors import BmoInputError

#: Distances below this count as this (coincident Bflies would otherwise divide by zero).
MIN_DISTANCE = 1e-9


def move_toward(positions: np.ndarray, targets: np.ndarray, step_size: float | np.ndarray) -> np.ndarray:
    """A step of ``step_size`` from each position toward its target, ``(N, D)``.

    ``step_size`` is a scalar or one per Bfly ``(N,)``. A Bfly whose target sits on top of it
    (distance below :data:`MIN_DISTANCE`) stays: it has no direction to go.
    """
    positions = np.asarray(positions, dtype=float)
    delta = np.asarray(targets, dtype=float) - positions  # (N, D)
    dist = np.linalg.norm(delta, axis=1)  # (N,)
    moving = dist > MIN_DISTANCE
    scale = np.zeros_like(dist)
    scale[moving] = (np.broadcast_to(step_size, dist.shape)[moving]) / dist[moving]
    return positions + delta * scale[:, None]


def move_toward_on_sphere(
    positions: np.ndarray, targets: np.ndarray, step_size: float | np.ndarray, radius: float | None = None
) -> np.ndarray:
    """A geodesic step of arc ``step_size`` from each position toward its target on a sphere.

    The sphere is centred at the origin; the result lies on the sphere of ``radius`` (default: each
    Bfly's own distance from the centre).
    """
    positions = np.asarray(positions, dtype=float)
    r = np.linalg.norm(positions, axis=1) if radius is None else np.full(len(positions), float(radius))
    u = positions / np.linalg.norm(positions, axis=1)[:, None]  # (N, D) unit
    m = np.asarray(targets, dtype=float)
    m = m / np.linalg.norm(m, axis=1)[:, None]
    tangent = m - np.sum(m * u, axis=1)[:, None] * u  # direction of the great circle at u
    tn = np.linalg.norm(tangent, axis=1)
    moving = tn > MIN_DISTANCE
    tangent[moving] /= tn[moving, None]
    theta = np.where(moving, np.broadcast_to(step_size, r.shape) / r, 0.0)
    new = np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * tangent
    new /= np.linalg.norm(new, axis=1)[:, None]
    return new * r[:, None]


@dataclass(frozen=True)
class Box:
    """An axis-aligned box ``[lo, hi]`` in D dimensions; ``mode`` keeps moved points inside.

    ``clip`` stops a Bfly at the wall; ``reflect`` mirrors the part of the step that crossed it.
    """

    lo: np.ndarray
    hi: np.ndarray
    mode: Literal["clip", "reflect", "none"] = "clip"

    def __post_init__(self):
        lo = np.atleast_1d(np.asarray(self.lo, dtype=float))
        hi = np.atleast_1d(np.asarray(self.hi, dtype=float))
        if lo.shape != hi.shape or lo.ndim != 1:
            raise BmoInputError(f"bounds: lo and hi must be equal-length vectors, got {lo.shape} and {hi.shape}")
        if not np.all(hi > lo):
            raise BmoInputError(f"bounds: every upper bound must exceed its lower bound, got lo={lo}, hi={hi}")
        if self.mode not in ("clip", "reflect", "none"):
            raise BmoInputError(f"bounds.mode: expected 'clip', 'reflect' or 'none', got {self.mode!r}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def dim(self) -> int:
        return self.lo.shape[0]

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` points uniformly in the box, ``(n, D)``."""
        if not (np.isfinite(self.lo).all() and np.isfinite(self.hi).all()):
            raise BmoInputError(f"bounds: sampling needs finite bounds, got lo={self.lo}, hi={self.hi}")
        return rng.uniform(self.lo, self.hi, size=(n, self.dim))

    def contain(self, points: np.ndarray) -> np.ndarray:
        """Points brought back inside the box by the box's mode."""
        if self.mode == "none":
            return points
        if self.mode == "clip":
            return np.clip(points, self.lo, self.hi)
        span = self.hi - self.lo
        u = np.mod(points - self.lo, 2 * span)  # unfold: reflect at both walls
        return self.lo + np.where(u > span, 2 * span - u, u)

    def step(self, positions, lmates, step_size):
        return self.toward(positions, np.asarray(positions)[lmates], step_size)

    def toward(self, positions, mates, step_size):
        """A straight step of ``step_size`` from each position toward its mate, kept inside."""
        return self.contain(move_toward(positions, mates, step_size))

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Euclidean distance between matching rows (or broadcast) of ``a`` and ``b``."""
        return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)


@dataclass(frozen=True)
class Disc:
    """A round arena: points kept within ``radius`` of ``center`` in x, y (any further axes free)."""

    center: np.ndarray
    radius: float
    dim: int = 2

    def contain(self, points: np.ndarray) -> np.ndarray:
        p = np.array(points, dtype=float)
        off = p[:, :2] - np.asarray(self.center, dtype=float)
        r = np.linalg.norm(off, axis=1)
        scale = np.minimum(1.0, self.radius / np.maximum(r, 1e-12))
        p[:, :2] = np.asarray(self.center, dtype=float) + off * scale[:, None]
        return p

    def toward(self, positions, mates, step_size):
        return self.contain(move_toward(positions, mates, step_size))

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)


@dataclass(frozen=True)
class Sphere:
    """The surface of a sphere of ``radius`` centred at the origin in 3-D; steps are geodesic."""

    radius: float = 1.0

    def __post_init__(self):
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise BmoInputError(f"sphere.radius: expected a number > 0, got {self.radius!r}")

    dim = 3

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` points uniformly on the sphere."""
        v = rng.normal(size=(n, 3))
        return self.radius * v / np.linalg.norm(v, axis=1)[:, None]

    def contain(self, points: np.ndarray) -> np.ndarray:
        return self.radius * points / np.linalg.norm(points, axis=1)[:, None]

    def step(self, positions, lmates, step_size):
        positions = np.asarray(positions, dtype=float)
        return move_toward_on_sphere(positions, positions[lmates], step_size, radius=self.radius)

    def toward(self, positions, mates, step_size):
        """A geodesic step of arc ``step_size`` from each position toward its mate."""
        return move_toward_on_sphere(
            self.contain(np.asarray(positions, dtype=float)),
            self.contain(np.asarray(mates, dtype=float)),
            step_size,
            radius=self.radius,
        )

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Great-circle distance (arc length on this sphere) between the directions of ``a`` and ``b``."""
        return self.radius * central_angle(a, b)


def central_angle(a, b) -> np.ndarray:
    """Great-circle angle (radians) between the directions of matching rows of ``a`` and ``b`` (``(..., 3)``,
    broadcast: ``a[:, None]`` and ``b[None]`` for every pair); the points may have any length.

    ``atan2(|a x b|, a . b)`` keeps full precision for tiny and near-antipodal angles, where the arccos of
    a dot product near +-1 loses half the digits.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))
