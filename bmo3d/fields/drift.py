"""Floating patches (an oil spill, garbage) that drift with a current and spread on the water.

Each patch is the exact solution of the 2-D advection-diffusion equation for a Gaussian initial
patch in a uniform current ``u`` with diffusivity ``D``: a Gaussian of mass ``m`` whose centre
moves as ``c(t) = c0 + u t`` and whose variance per axis grows as ``sigma(t)^2 = sigma0^2 + 2 D t``.
Its surface concentration, in mass per square metre, is

    C(x, t) = m / (2 pi sigma(t)^2) exp(-|x - c(t)|^2 / (2 sigma(t)^2)),

so each patch keeps its mass while it spreads. Positions are metres on the water plane, t seconds.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bmo3d.core.errors import BmoInputError
from bmo3d.fields.base import Field


def _array(name: str, value, shape: tuple[int, ...], positive: bool = False) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    try:
        a = np.broadcast_to(a, shape).copy()
    except ValueError:
        raise BmoInputError(f"{name}: expected shape {shape} (or a scalar), got {a.shape}") from None
    if not np.all(np.isfinite(a)) or (positive and np.any(a <= 0)):
        raise BmoInputError(f"{name}: expected finite numbers{' > 0' if positive else ''}, got {a.tolist()}")
    return a


class DriftingPatches(Field):
    """Gaussian patches (P of them) carried by a uniform ``current`` (2,) m/s, spreading with ``diffusivity``.

    ``centres`` (P, 2) m at t = 0, ``masses`` (P,) (any unit, default 1), ``sigma0`` (P,) initial
    standard deviation in m, ``diffusivity`` D in m^2/s (>= 0). ``peaks(t)`` are the centres.
    """

    dim = 2
    name = "drift"

    def __init__(
        self,
        centers,
        masses: ArrayLike = 1.0,
        sigma0: ArrayLike = 5.0,
        current=(0.0, 0.0),
        diffusivity: float = 0.1,
        bounds: tuple | None = None,
    ):
        c = np.asarray(centers, dtype=float)
        if c.ndim == 1:
            c = c[None, :]
        if c.ndim != 2 or c.shape[1] != 2 or len(c) == 0 or not np.all(np.isfinite(c)):
            raise BmoInputError(f"drift.centers: expected finite (P, 2) positions, got shape {np.shape(centers)}")
        p = len(c)
        self.centers0 = c
        self.masses = _array("drift.masses", masses, (p,), positive=True)
        self.sigma0 = _array("drift.sigma0", sigma0, (p,), positive=True)
        self.current = _array("drift.current", current, (2,))
        d = float(np.asarray(diffusivity, float)) if np.ndim(diffusivity) == 0 else np.nan
        if not np.isfinite(d) or d < 0:
            raise BmoInputError(f"drift.diffusivity: expected a number >= 0, got {diffusivity!r}")
        self.diffusivity = d
        if bounds is not None:
            self.bounds = (np.asarray(bounds[0], float), np.asarray(bounds[1], float))

    def centers(self, t: float = 0.0) -> np.ndarray:
        """Patch centres (P, 2) at time ``t``."""
        return self.centers0 + float(t) * self.current

    def sigma(self, t: float = 0.0) -> np.ndarray:
        """Standard deviation (P,) per axis at time ``t`` (clamped at 0 variance before t = 0)."""
        return np.sqrt(np.maximum(self.sigma0**2 + 2.0 * self.diffusivity * float(t), 0.0))

    def mass(self, t: float = 0.0) -> np.ndarray:
        """Mass (P,) of each patch at ``t``: conserved, the same at every time."""
        return self.masses.copy()

    def value(self, points: np.ndarray, t: float = 0.0) -> np.ndarray:
        x = self._points(points)
        s2 = self.sigma(t) ** 2  # (P,)
        d2 = np.sum((x[:, None, :] - self.centers(t)[None, :, :]) ** 2, axis=2)  # (N, P)
        return np.exp(-0.5 * d2 / s2) @ (self.masses / (2 * np.pi * s2))

    def peaks(self, t: float = 0.0) -> np.ndarray:
        return self.centers(t)
