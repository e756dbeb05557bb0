"""The field contract: a signal that Bflies sense, ``value(points (N, D), t) -> (N,)``.

Every field in bmo3d, from the 3-peaks benchmark to a spreading forest fire, is a :class:`Field`.
A field knows its dimension, a suggested search domain, and, where they are known, the positions of
its peaks (the sources) at time ``t``, which metrics use as ground truth. Fields know nothing of
robots or MuJoCo.
"""

from __future__ import annotations

import numpy as np


class Field:
    """Base class of all signal fields. Subclasses implement :meth:`value`.

    Attributes:
        dim: dimension D of the points the field takes.
        bounds: suggested search domain ``(lo (D,), hi (D,))``, or ``None``.
        name: short name used in reports.
        source_cfgs: a mission-built field's per-source configs (``name``, ``rgba``), or ``None``.
    """

    dim: int = 2
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    name: str = "field"
    source_cfgs: list | None = None

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The field at ``points`` (N, D) and time ``t`` (s or iterations): ``(N,)`` float64."""
        raise NotImplementedError

    def peaks(self, t: float = 0.0) -> np.ndarray | None:
        """Known peak (source) positions at time ``t``, ``(P, D)``, or ``None`` when unknown."""
        return None

    def __call__(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        return self.value(points, t)

    def _points(self, points: np.ndarray) -> np.ndarray:
        """``points`` as a float64 (N, D) array; one clear ValueError on the wrong dimension."""
        p = np.asarray(points, dtype=float)
        if p.ndim == 1:
            p = p[None, :]
        if p.ndim != 2 or p.shape[1] != self.dim:
            raise ValueError(f"{self.name}: points must have shape (N, {self.dim}), got {np.shape(points)}")
        return p
