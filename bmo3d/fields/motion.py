"""How sources move: static, back and forth between two points, on a circle, up and down, drifting.

A motion maps time to a position, ``position(t) -> (D,)``. Time is whatever the field's caller
uses (seconds in missions, iterations in ``bmo3d optimize``); speeds are per that unit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmo3d.core.errors import BmoInputError


def _vec(v, name) -> np.ndarray:
    a = np.atleast_1d(np.asarray(v, dtype=float))
    if a.ndim != 1 or not np.all(np.isfinite(a)):
        raise BmoInputError(f"{name}: expected a finite vector, got {v!r}")
    return a


def _positive(v, name) -> float:
    if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
        raise BmoInputError(f"{name}: expected a number >= 0, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Static:
    """A source that stays at ``start``."""

    start: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "start", _vec(self.start, "motion.start"))

    def position(self, t: float) -> np.ndarray:
        return self.start.copy()


@dataclass(frozen=True)
class Linear:
    """Back and forth between ``start`` and ``end`` at ``speed``; ``bounce=False`` stops at ``end``."""

    start: np.ndarray
    end: np.ndarray
    speed: float
    bounce: bool = True

    def __post_init__(self):
        object.__setattr__(self, "start", _vec(self.start, "motion.start"))
        object.__setattr__(self, "end", _vec(self.end, "motion.end"))
        _positive(self.speed, "motion.speed")
        if self.start.shape != self.end.shape:
            raise BmoInputError("motion.end: must have the same length as motion.start")

    def position(self, t: float) -> np.ndarray:
        length = float(np.linalg.norm(self.end - self.start))
        if length == 0.0:
            return self.start.copy()
        s = self.speed * t / length  # path fraction travelled
        s = (1.0 - abs(np.mod(s, 2.0) - 1.0)) if self.bounce else min(s, 1.0)
        return self.start + s * (self.end - self.start)


@dataclass(frozen=True)
class Drift:
    """Moves forever with constant ``velocity`` from ``start`` (the paper's shifting 3-peaks)."""

    start: np.ndarray
    velocity: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "start", _vec(self.start, "motion.start"))
        object.__setattr__(self, "velocity", _vec(self.velocity, "motion.velocity"))

    def position(self, t: float) -> np.ndarray:
        return self.start + self.velocity * t


@dataclass(frozen=True)
class Circle:
    """On a circle in the first two axes around ``center`` with ``radius``, at ``speed`` along the path."""

    center: np.ndarray
    radius: float
    speed: float
    phase: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "center", _vec(self.center, "motion.center"))
        if _positive(self.radius, "motion.radius") == 0.0:
            raise BmoInputError("motion.radius: expected a number > 0, got 0")
        _positive(self.speed, "motion.speed")
        if self.center.shape[0] < 2:
            raise BmoInputError("motion.center: a circle needs at least 2 dimensions")

    def position(self, t: float) -> np.ndarray:
        a = self.phase + self.speed * t / self.radius
        p = self.center.copy()
        p[0] += self.radius * np.cos(a)
        p[1] += self.radius * np.sin(a)
        return p


@dataclass(frozen=True)
class UpDown:
    """Back and forth along ``axis`` (0 = x, 1 = y, 2 = z) by ``amplitude`` either side of ``center``."""

    center: np.ndarray
    amplitude: float
    speed: float
    axis: int = 1

    def __post_init__(self):
        object.__setattr__(self, "center", _vec(self.center, "motion.center"))
        _positive(self.amplitude, "motion.amplitude")
        _positive(self.speed, "motion.speed")
        if not 0 <= self.axis < self.center.shape[0]:
            raise BmoInputError(f"motion.axis: expected 0..{self.center.shape[0] - 1}, got {self.axis}")

    def position(self, t: float) -> np.ndarray:
        p = self.center.copy()
        if self.amplitude > 0:
            s = self.speed * t / (2 * self.amplitude)  # in half-periods of the full swing
            p[self.axis] += self.amplitude * (2 * (1.0 - abs(np.mod(s + 0.5, 2.0) - 1.0)) - 1.0)
        return p
