"""Point sources in any dimension: Gaussian bumps and lamps, each with its own motion.

:class:`GaussianSources` is a sum of Gaussian bumps (any D). :class:`Lamps` models the paper's
14 W lamps hung above the arena floor: irradiance at a floor point falls with the inverse square of
the distance to the bulb and the cosine of the angle of incidence (Lambert), so it is highest
straight below the lamp. Both keep the true source positions for metrics (``peaks(t)``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from bmo3d.core.errors import BmoInputError
from bmo3d.fields.base import Field
from bmo3d.fields.motion import Static


class _MovingSources(Field):
    def __init__(self, motions, amplitudes, name):
        self.motions = list(motions)
        if not self.motions:
            raise BmoInputError(f"{name}: needs at least one source")
        self.amplitudes = np.asarray(amplitudes, dtype=float).reshape(-1)
        if self.amplitudes.shape[0] != len(self.motions):
            raise BmoInputError(f"{name}: one amplitude per source expected")
        if np.any(~np.isfinite(self.amplitudes)) or np.any(self.amplitudes <= 0):
            raise BmoInputError(f"{name}.intensity: expected numbers > 0, got {self.amplitudes.tolist()}")
        self.name = name

    def centers(self, t: float = 0.0) -> np.ndarray:
        """Source positions at ``t``, ``(P, D_source)``."""
        return np.stack([m.position(t) for m in self.motions])


class GaussianSources(_MovingSources):
    """``f(x) = sum_p a_p exp(-|x - c_p(t)|^2 / (2 s_p^2))`` in D dimensions."""

    def __init__(
        self, centers=None, amplitudes: ArrayLike = 1.0, widths: ArrayLike = 1.0, *, motions=None, bounds=None
    ):
        if motions is None:
            motions = [Static(c) for c in np.atleast_2d(np.asarray(centers, dtype=float))]
        p = len(motions)
        super().__init__(motions, np.broadcast_to(amplitudes, (p,)), "gaussian")
        self.widths = np.broadcast_to(np.asarray(widths, dtype=float), (p,)).copy()
        if np.any(~(self.widths > 0)):
            raise BmoInputError(f"gaussian.width: expected numbers > 0, got {self.widths.tolist()}")
        self.dim = self.centers(0.0).shape[1]
        self.bounds = bounds

    def value(self, points, t=0.0):
        x = self._points(points)
        c = self.centers(t)  # (P, D)
        d2 = np.sum((x[:, None, :] - c[None, :, :]) ** 2, axis=2)  # (N, P)
        return np.exp(-d2 / (2 * self.widths**2)) @ self.amplitudes

    def peaks(self, t=0.0):
        return self.centers(t)


class Lamps(_MovingSources):
    """Lamps at 3-D positions (x, y, height) lighting a floor; points are floor positions (x, y).

    Irradiance ``E = P h / d^3`` (inverse square times the cosine of incidence), in W/m^2 per watt of
    ``power`` with ``d`` the bulb-to-point distance and ``h`` the bulb's height above the point.
    Points may also be 3-D (a sensor above the floor): then ``h`` is the height difference.
    """

    dim = 2

    def __init__(self, motions, powers, *, bounds=None, efficiency: float = 1.0 / (4 * np.pi)):
        super().__init__(motions, powers, "lamps")
        c = self.centers(0.0)
        if c.shape[1] != 3:
            raise BmoInputError("lamps.position: expected [x, y, height] for every lamp")
        self.bounds = bounds
        self.efficiency = efficiency

    def value(self, points, t=0.0):
        x = np.asarray(points, dtype=float)
        x = x[None, :] if x.ndim == 1 else x
        if x.shape[1] not in (2, 3):
            raise BmoInputError(f"lamps: points must be (N, 2) or (N, 3), got {x.shape}")
        c = self.centers(t)  # (P, 3)
        z = x[:, 2] if x.shape[1] == 3 else np.zeros(len(x))
        h = np.maximum(c[None, :, 2] - z[:, None], 1e-3)  # (N, P)
        r2 = np.sum((x[:, None, :2] - c[None, :, :2]) ** 2, axis=2)
        d = np.sqrt(r2 + h**2)
        return (self.efficiency * self.amplitudes[None, :] * h / d**3).sum(axis=1)

    def peaks(self, t=0.0):
        return self.centers(t)[:, :2]
