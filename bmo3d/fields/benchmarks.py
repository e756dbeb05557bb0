"""The paper's multimodal benchmarks, as maximisation targets in 2-D.

- :class:`ThreePeaks`: MATLAB's ``peaks`` on ``[-3, 3]^2``; three maxima, the highest 8.106 near
  (-0.009, 1.581).
- :class:`Rastrigin`: ``20 + sum(x^2 - 10 cos(2 pi x))`` on ``[-5, 5]^2``. Its local maxima sit
  near the half-integers (+-0.5, ..., +-4.5) of each axis: 10 x 10 = 100 peaks, the paper's count.
- :class:`Schwefel`: ``sum(x sin(sqrt|x|))`` on ``[-50, 500] x [50, 500]``. Per axis it has
  maxima where ``sqrt|x|`` meets the crests of the sine; the domain is chosen so the count is the
  paper's 15 (5 along x: -25.9, 5.2, 65.5, 203.8, 421.0; 3 along y: 65.5, 203.8, 421.0). On the
  usual [-500, 500]^2 it has 7 x 7 = 49. The peak count is checked on a fine grid in the tests.

Each class knows its peak positions exactly (refined numerically from the analytic conditions).
"""

from __future__ import annotations

import numpy as np

from bmo3d.fields.base import Field


def three_peaks(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """MATLAB's ``peaks(x, y)``."""
    return (
        3 * (1 - x) ** 2 * np.exp(-(x**2) - (y + 1) ** 2)
        - 10 * (x / 5 - x**3 - y**5) * np.exp(-(x**2) - y**2)
        - np.exp(-((x + 1) ** 2) - y**2) / 3
    )


class ThreePeaks(Field):
    """MATLAB's ``peaks`` on ``[-3, 3]^2``: maxima 8.106, 3.777 and 3.593."""

    dim = 2
    name = "three-peaks"
    bounds = (np.array([-3.0, -3.0]), np.array([3.0, 3.0]))
    _GUESSES = ((-0.009, 1.581), (-0.460, -0.629), (1.286, -0.005))

    def __init__(self):
        from scipy.optimize import minimize  # here: scipy.optimize is a third of a second to import

        def refine(g):
            opts = {"xatol": 1e-10, "fatol": 1e-12}
            return minimize(lambda p: -three_peaks(p[0], p[1]), g, method="Nelder-Mead", options=opts).x

        self._peaks = np.array([refine(g) for g in self._GUESSES])

    def value(self, points, t=0.0):
        p = self._points(points)
        return three_peaks(p[:, 0], p[:, 1])

    def peaks(self, t=0.0):
        return self._peaks.copy()


def _axis_maxima(derivative, second, lo, hi, n=200_001):
    """Interior zeros of ``derivative`` on [lo, hi] where ``second`` < 0: the 1-D local maxima."""
    from scipy.optimize import brentq

    x = np.linspace(lo, hi, n)
    g = derivative(x)
    roots = [brentq(derivative, x[i], x[i + 1], xtol=1e-14) for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]]
    return np.array([r for r in roots if second(r) < 0 and lo < r < hi])


def _grid_peaks(per_axis: list[np.ndarray]) -> np.ndarray:
    mesh = np.meshgrid(*per_axis, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


class Rastrigin(Field):
    """``20 + sum_d (x_d^2 - 10 cos(2 pi x_d))`` maximised on ``[-5, 5]^2``: 100 peaks."""

    dim = 2
    name = "rastrigin"
    bounds = (np.array([-5.0, -5.0]), np.array([5.0, 5.0]))

    def __init__(self):
        def d1(x):
            return 2 * x + 20 * np.pi * np.sin(2 * np.pi * x)

        def d2(x):
            return 2 + 40 * np.pi**2 * np.cos(2 * np.pi * x)

        axis = _axis_maxima(d1, d2, -5.0, 5.0)
        self._peaks = _grid_peaks([axis, axis])

    def value(self, points, t=0.0):
        p = self._points(points)
        return 10.0 * self.dim + np.sum(p**2 - 10 * np.cos(2 * np.pi * p), axis=1)

    def peaks(self, t=0.0):
        return self._peaks.copy()


_SCHWEFEL_BOUNDS = (np.array([-50.0, 50.0]), np.array([500.0, 500.0]))


class Schwefel(Field):
    """``sum_d x_d sin(sqrt|x_d|)`` maximised on ``[-50, 500] x [50, 500]``: 15 peaks."""

    dim = 2
    name = "schwefel"
    bounds = _SCHWEFEL_BOUNDS

    def __init__(self):
        def d1(x):
            s = np.sqrt(np.abs(x))
            return np.sin(s) + 0.5 * s * np.cos(s)

        def d2(x):
            h = 1e-4
            return (d1(x + h) - d1(x - h)) / (2 * h)

        lo, hi = _SCHWEFEL_BOUNDS
        self._peaks = _grid_peaks([_axis_maxima(d1, d2, lo[d], hi[d]) for d in range(2)])

    def value(self, points, t=0.0):
        p = self._points(points)
        return np.sum(p * np.sin(np.sqrt(np.abs(p))), axis=1)

    def peaks(self, t=0.0):
        return self._peaks.copy()
