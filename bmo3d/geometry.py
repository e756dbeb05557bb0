"""Where Bflies live: a box-bounded Euclidean space or the surface of a sphere.

A space knows how to sample initial positions, keep points inside itself after a move, measure
distances, and take the movement step of the paper (straight in a box, geodesic on a sphere).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from bmo3d import bmo
from bmo3d.errors import BmoInputError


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
        return self.contain(bmo.move_toward(positions, mates, step_size))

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
        return self.contain(bmo.move_toward(positions, mates, step_size))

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
        return bmo.move_on_sphere(positions, lmates, step_size, radius=self.radius)

    def toward(self, positions, mates, step_size):
        """A geodesic step of arc ``step_size`` from each position toward its mate."""
        return bmo.move_toward_on_sphere(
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


#: Targets stay this far (m) inside a mission arena's walls.
ARENA_INSET = 0.02


def mission_space(mission) -> tuple[Box | Disc | Sphere, int]:
    """(space, planning dimension) of a mission's robots: a sphere, the round arena or the arena box
    (inset by :data:`ARENA_INSET`); quadrotors plan in 3-D, everything else on the plane."""
    a = mission.arena
    if a.shape == "sphere":
        return Sphere(a.radius), 3
    dim = 3 if mission.vehicles.type == "quadrotor" else 2
    lo = np.asarray(a.origin, dtype=float) + ARENA_INSET
    hi = np.asarray(a.origin, dtype=float) + np.asarray(a.size, dtype=float) - ARENA_INSET
    if a.boundary == "circle":
        center = np.asarray(a.origin, dtype=float) + np.asarray(a.size, dtype=float) / 2
        return Disc(center, float(min(a.size)) / 2 - ARENA_INSET, dim), dim
    if dim == 3:
        lo, hi = np.append(lo, -np.inf), np.append(hi, np.inf)
    return Box(lo, hi), dim
