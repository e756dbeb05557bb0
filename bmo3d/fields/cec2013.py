"""The CEC'2013 niching benchmark: F1-F20 as maximisation fields, written from the technical report.

X. Li, A. Engelbrecht and M. G. Epitropakis, "Benchmark Functions for CEC'2013 Special Session and
Competition on Niching Methods for Multimodal Function Optimization", RMIT University, 2013.
:func:`problem` gives one function with what the competition fixes for it (:class:`Problem`: bounds,
number of global optima, their value, the niche radius ``rho`` its counting uses and the budget of
function evaluations); :func:`problems` gives all twenty. Every function is vectorised over the
points, ``value(points (N, D)) -> (N,)``, and knows its global optima (``peaks()``).

F11-F20 are the report's composition functions CF1-CF4: a weighted sum of shifted, scaled and rotated
basic functions. Their shifts ``o_i`` and rotations ``M_i`` are the competition's own numbers, shipped
in ``cec2013_data/`` (README there: source and licence); every ``o_i`` is a global optimum, value 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from importlib import resources

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.core.jit import kernel
from bmo3d.fields.base import Field

#: The competition's accuracy levels (``epsilon``): a seed within this of the optimum value counts.
ACCURACIES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)


@dataclass(frozen=True)
class Problem:
    """What the competition fixes for one function: ``index`` (1-20), ``name``, ``dim``, the box
    ``lo``/``hi`` (D,), ``optima`` (the number of global optima), ``value`` (their fitness), ``rho``
    (the niche radius of the counting) and ``max_fes`` (the budget of evaluations)."""

    index: int
    name: str
    dim: int
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    optima: int
    value: float
    rho: float
    max_fes: int


# index: (name, dim, lo, hi, optima, value, rho, max_fes): the report's Table I and its code's constants.
_TABLE = {
    1: ("five-uneven-peak-trap", 1, 0.0, 30.0, 2, 200.0, 0.01, 50_000),
    2: ("equal-maxima", 1, 0.0, 1.0, 5, 1.0, 0.01, 50_000),
    3: ("uneven-decreasing-maxima", 1, 0.0, 1.0, 1, 1.0, 0.01, 50_000),
    4: ("himmelblau", 2, -6.0, 6.0, 4, 200.0, 0.01, 50_000),
    5: ("six-hump-camel-back", 2, (-1.9, -1.1), (1.9, 1.1), 2, 1.031628453489877, 0.5, 50_000),
    6: ("shubert-2d", 2, -10.0, 10.0, 18, 186.7309088310239, 0.5, 200_000),
    7: ("vincent-2d", 2, 0.25, 10.0, 36, 1.0, 0.2, 200_000),
    8: ("shubert-3d", 3, -10.0, 10.0, 81, 2709.093505572820, 0.5, 400_000),
    9: ("vincent-3d", 3, 0.25, 10.0, 216, 1.0, 0.2, 400_000),
    10: ("modified-rastrigin-2d", 2, 0.0, 1.0, 12, -2.0, 0.01, 200_000),
    11: ("cf1-2d", 2, -5.0, 5.0, 6, 0.0, 0.01, 200_000),
    12: ("cf2-2d", 2, -5.0, 5.0, 8, 0.0, 0.01, 200_000),
    13: ("cf3-2d", 2, -5.0, 5.0, 6, 0.0, 0.01, 200_000),
    14: ("cf3-3d", 3, -5.0, 5.0, 6, 0.0, 0.01, 400_000),
    15: ("cf4-3d", 3, -5.0, 5.0, 8, 0.0, 0.01, 400_000),
    16: ("cf3-5d", 5, -5.0, 5.0, 6, 0.0, 0.01, 400_000),
    17: ("cf4-5d", 5, -5.0, 5.0, 8, 0.0, 0.01, 400_000),
    18: ("cf3-10d", 10, -5.0, 5.0, 6, 0.0, 0.01, 400_000),
    19: ("cf4-10d", 10, -5.0, 5.0, 8, 0.0, 0.01, 400_000),
    20: ("cf4-20d", 20, -5.0, 5.0, 8, 0.0, 0.01, 400_000),
}


def problem(index: int) -> Problem:
    """The competition's settings for F``index`` (1-20)."""
    if index not in _TABLE:
        raise BmoInputError(f"function: expected a CEC'2013 function number 1-20, got {index!r}")
    name, dim, lo, hi, optima, value, rho, fes = _TABLE[index]
    lo_ = tuple(np.broadcast_to(np.asarray(lo, dtype=float), (dim,)).tolist())
    hi_ = tuple(np.broadcast_to(np.asarray(hi, dtype=float), (dim,)).tolist())
    return Problem(index, name, dim, lo_, hi_, optima, value, rho, fes)


def problems() -> list[Problem]:
    return [problem(i) for i in _TABLE]


# --- F1-F10 -------------------------------------------------------------------------------------


def five_uneven_peak_trap(x: np.ndarray) -> np.ndarray:
    """F1 on [0, 30]: global maxima 200 at 0 and 30, three local ones (160 at 5, 140 at 12.5... )."""
    x = x[:, 0]
    pieces = [
        (x < 2.5, 80 * (2.5 - x)),
        (x < 5.0, 64 * (x - 2.5)),
        (x < 7.5, 64 * (7.5 - x)),
        (x < 12.5, 28 * (x - 7.5)),
        (x < 17.5, 28 * (17.5 - x)),
        (x < 22.5, 32 * (x - 17.5)),
        (x < 27.5, 32 * (27.5 - x)),
    ]
    return np.select([c for c, _ in pieces], [v for _, v in pieces], 80 * (x - 27.5))


def equal_maxima(x: np.ndarray) -> np.ndarray:
    """F2: ``sin^6(5 pi x)`` on [0, 1], five maxima of 1."""
    return np.sin(5 * np.pi * x[:, 0]) ** 6


def uneven_decreasing_maxima(x: np.ndarray) -> np.ndarray:
    """F3: Deb's uneven decreasing maxima on [0, 1]; one global maximum near 0.0797."""
    x = x[:, 0]
    return np.exp(-2 * np.log(2) * ((x - 0.08) / 0.854) ** 2) * np.sin(5 * np.pi * (x**0.75 - 0.05)) ** 6


def himmelblau(x: np.ndarray) -> np.ndarray:
    """F4: ``200 - (x^2 + y - 11)^2 - (x + y^2 - 7)^2`` on [-6, 6]^2, four maxima of 200."""
    a, b = x[:, 0], x[:, 1]
    return 200 - (a**2 + b - 11) ** 2 - (a + b**2 - 7) ** 2


def six_hump_camel_back(x: np.ndarray) -> np.ndarray:
    """F5: the negated six-hump camel back on [-1.9, 1.9] x [-1.1, 1.1]; two global maxima."""
    a, b = x[:, 0], x[:, 1]
    return -((4 - 2.1 * a**2 + a**4 / 3) * a**2 + a * b + (4 * b**2 - 4) * b**2)


def _shubert_axis(x: np.ndarray) -> np.ndarray:
    j = np.arange(1, 6)
    return np.sum(j * np.cos((j + 1) * x[..., None] + j), axis=-1)


def shubert(x: np.ndarray) -> np.ndarray:
    """F6/F8: ``-prod_i sum_j j cos((j + 1) x_i + j)`` on [-10, 10]^D; ``D 3^D`` global maxima."""
    return -np.prod(_shubert_axis(x), axis=1)


def vincent(x: np.ndarray) -> np.ndarray:
    """F7/F9: ``mean_i sin(10 ln x_i)`` on [0.25, 10]^D; ``6^D`` global maxima of 1."""
    return np.mean(np.sin(10 * np.log(x)), axis=1)


_RASTRIGIN_K = np.array([3.0, 4.0])


def modified_rastrigin(x: np.ndarray) -> np.ndarray:
    """F10: ``-sum_i (10 + 9 cos(2 pi k_i x_i))``, k = (3, 4), on [0, 1]^2; 12 global maxima of -2."""
    return -np.sum(10 + 9 * np.cos(2 * np.pi * _RASTRIGIN_K * x), axis=1)


# --- the composition functions' basic functions (minimised, 0 at z = 0), on rows z (N, D) ---------


def _sphere(z):
    return np.sum(z**2, axis=1)


def _rastrigin(z):
    return np.sum(z**2 - 10 * np.cos(2 * np.pi * z) + 10, axis=1)


def _griewank(z):
    root = np.sqrt(np.arange(1, z.shape[1] + 1))
    return np.sum(z**2, axis=1) / 4000 - np.prod(np.cos(z / root), axis=1) + 1


_WA, _WK = 0.5, np.arange(21)  # Weierstrass' a and k = 0..20 (its b = 3: the triple-angle rule below)
_WN = len(_WK) - 1  # the triple-angle steps, k = 1..20


@kernel
def _weierstrass_terms(z, out):
    """``out`` (N, D) = ``sum_k a^k cos(2 pi 3^k (z + 1/2))``, k = 0..20, a = 1/2, by the triple-angle rule.

    ``c_k = cos(2 pi 3^k (z + 1/2))`` gives ``c_{k+1} = 4 c_k^3 - 3 c_k`` (3^k is odd, so ``c_0 =
    -cos(2 pi z)``); carried as ``s = 1 - |c|`` and the sign of ``c``, the rule reads ``s <- s (2 s -
    3)^2`` (the same near +1 and -1), or ``s <- 2 u^2 (3 - 2 u)``, ``u = s - 1/2``, with the sign
    flipped where the first exceeds 1: each ``s`` to its own relative precision, so a reading near the
    optimum (every ``c_k`` near -1) is as exact as the cosines'. One sine per coordinate instead of 21
    cosines, most of them of arguments up to 2e10 (libm's slow reduction); against a long-double
    evaluation of the sum the error is below 1.1e-11 on [-5, 5] (the direct sum's: 2.4e-11), and 0 at
    z = 0 (docs/cec2013.md, sixth session)."""
    n, dim = z.shape
    for i in range(n):
        for j in range(dim):
            x = z[i, j]
            p = abs(x - math.floor(x + 0.5))  # the phase of x in [0, 1/2]
            if p <= 0.25:  # c_0 = -cos(2 pi p) nearer -1 than +1
                side, q = -1.0, p
            else:
                side, q = 1.0, 0.5 - p
            r = math.sin(math.pi * q)
            s = 2.0 * r * r  # 1 - |c_0|
            total = side * (1.0 - s)
            a = 1.0
            for _ in range(_WN):
                g = s * (2.0 * s - 3.0) ** 2
                if g > 1.0:
                    u = s - 0.5
                    s = 2.0 * u * u * (3.0 - 2.0 * u)
                    side = -side
                else:
                    s = g
                a *= _WA
                total += a * (side * (1.0 - s))
            out[i, j] = total


def _weierstrass(z):
    inner = np.empty(z.shape)
    _weierstrass_terms(np.ascontiguousarray(z, dtype=float), inner)  # (N, D)
    return np.sum(inner, axis=1) - z.shape[1] * _WEIERSTRASS_0


_WEIERSTRASS_0 = -float(np.sum(_WA**_WK))  # the sum at z = 0 (every cosine -1), exact in binary


def _griewank_rosenbrock(z):
    """Expanded Griewank's plus Rosenbrock's (F8F2) over the cyclic pairs (z_d, z_{d+1})."""
    a, b = z + 1, np.roll(z + 1, -1, axis=1)
    r = 100 * (a**2 - b) ** 2 + (1 - a) ** 2
    return np.sum(1 + r**2 / 4000 - np.cos(r), axis=1)


_BASIC = {"sphere": _sphere, "rastrigin": _rastrigin, "griewank": _griewank, "weierstrass": _weierstrass}
_BASIC["ef8f2"] = _griewank_rosenbrock

# CF index: (basic functions, sigma, lambda, rotated)
_COMPOSITIONS = {
    1: (("griewank",) * 2 + ("weierstrass",) * 2 + ("sphere",) * 2, (1.0,) * 6, (1, 1, 8, 8, 1 / 5, 1 / 5), False),
    2: (
        ("rastrigin",) * 2 + ("weierstrass",) * 2 + ("griewank",) * 2 + ("sphere",) * 2,
        (1.0,) * 8,
        (1, 1, 10, 10, 1 / 10, 1 / 10, 1 / 7, 1 / 7),
        False,
    ),
    3: (
        ("ef8f2",) * 2 + ("weierstrass",) * 2 + ("griewank",) * 2,
        (1, 1, 2, 2, 2, 2),
        (1 / 4, 1 / 10, 2, 1, 2, 5),
        True,
    ),
    4: (
        ("rastrigin",) * 2 + ("ef8f2",) * 2 + ("weierstrass",) * 2 + ("griewank",) * 2,
        (1, 1, 1, 1, 1, 2, 2, 2),
        (4, 1, 4, 1, 1 / 10, 1 / 5, 1 / 10, 1 / 40),
        True,
    ),
}

#: The composition's scale: each component is normalised to ``C f_i / f_max_i``.
_C = 2000.0


@cache
def _data(name: str) -> np.ndarray:
    with resources.files("bmo3d.fields").joinpath("cec2013_data", name).open() as fh:
        return np.loadtxt(fh)


class Composition:
    """CF``k`` in ``dim`` dimensions: ``-sum_i w_i(x) (C f_i(z_i) / f_max_i)`` with
    ``z_i = ((x - o_i) / lambda_i) M_i``; the weights are the report's Gaussian ones, the nearest
    component's kept whole and the others damped by ``1 - w_max^10``."""

    def __init__(self, k: int, dim: int):
        names, sigma, lam, rotated = _COMPOSITIONS[k]
        n = len(names)
        self.funcs = [_BASIC[s] for s in names]
        self.sigma = np.asarray(sigma, dtype=float)  # (n,)
        self.lam = np.asarray(lam, dtype=float)  # (n,)
        self.o = _data("optima.dat")[:n, :dim]  # (n, D)
        if rotated:
            m = _data(f"CF{k}_M_D{dim}.dat").reshape(-1, dim, dim)
            self.m = m[:n]  # (n, D, D)
        else:
            self.m = np.broadcast_to(np.eye(dim), (n, dim, dim))
        five = np.full((1, dim), 5.0)
        self.fmax = np.array(
            [f((five / lam_i) @ m_i)[0] for f, lam_i, m_i in zip(self.funcs, self.lam, self.m, strict=True)]
        )

    def __call__(self, x: np.ndarray) -> np.ndarray:
        d = x.shape[1]
        sq = np.sum((x[:, None, :] - self.o[None]) ** 2, axis=2)  # (N, n)
        w = np.exp(-sq / (2 * d * self.sigma**2))
        wmax = w.max(axis=1, keepdims=True)
        w = np.where(w == wmax, w, w * (1 - wmax**10))
        total = w.sum(axis=1, keepdims=True)
        w = np.where(total == 0, 1.0 / len(self.funcs), w / np.where(total == 0, 1.0, total))
        parts = np.empty_like(w)
        for i, f in enumerate(self.funcs):
            z = ((x - self.o[i]) / self.lam[i]) @ self.m[i]
            parts[:, i] = _C * f(z) / self.fmax[i]
        return -np.sum(w * parts, axis=1)


# --- the fields -----------------------------------------------------------------------------------


def _axis_optima(f, lo, hi, want, n=200_001) -> np.ndarray:
    """The ``want`` highest local maxima of a 1-D function on [lo, hi], refined (sorted by position)."""
    from scipy.optimize import fminbound

    x = np.linspace(lo, hi, n)
    g = f(x)
    i = np.flatnonzero((g[1:-1] > g[:-2]) & (g[1:-1] >= g[2:])) + 1
    h = x[1] - x[0]
    best = []
    for k in i:
        lo_k, hi_k = x[k] - h, x[k] + h
        at = np.asarray(fminbound(lambda v: -f(np.array([v]))[0], lo_k, hi_k, xtol=1e-13, disp=0)).item()
        best.append((float(f(np.array([at]))[0]), at))
    best.sort(reverse=True)
    return np.sort([b for _, b in best[:want]])


def _grid(*axes) -> np.ndarray:
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def _global_optima(p: Problem) -> np.ndarray:
    """(optima, D): where F``p.index`` takes its global value (exact, or refined numerically)."""
    i = p.index
    if i == 1:
        return np.array([[0.0], [30.0]])
    if i == 2:
        return np.array([[0.1], [0.3], [0.5], [0.7], [0.9]])
    if i == 3:
        return _axis_optima(lambda v: uneven_decreasing_maxima(v[:, None]), 0.0, 1.0, 1)[:, None]
    if i == 4:
        from scipy.optimize import minimize

        guesses = [(3.0, 2.0), (-2.805, 3.131), (-3.779, -3.283), (3.584, -1.848)]
        opts = {"xatol": 1e-12, "fatol": 1e-14}
        return np.array(
            [minimize(lambda v: -himmelblau(v[None])[0], g, method="Nelder-Mead", options=opts).x for g in guesses]
        )
    if i == 5:
        from scipy.optimize import minimize

        opts = {"xatol": 1e-12, "fatol": 1e-14}
        guesses = [(0.0898, -0.7126), (-0.0898, 0.7126)]
        return np.array(
            [
                minimize(lambda v: -six_hump_camel_back(v[None])[0], g, method="Nelder-Mead", options=opts).x
                for g in guesses
            ]
        )
    if i in (6, 8):
        top = _axis_optima(_shubert_axis, -10.0, 10.0, 3)  # where the axis sum is largest (14.5)
        low = _axis_optima(lambda v: -_shubert_axis(v), -10.0, 10.0, 3)  # and smallest (-12.9)
        if p.dim == 2:  # one axis at its highest, the other at its lowest
            return np.vstack([_grid(top, low), _grid(low, top)])
        return np.vstack([_grid(*[low if a == k else top for a in range(3)]) for k in range(3)])
    if i in (7, 9):
        axis = np.exp((np.pi / 2 + 2 * np.pi * np.arange(-2, 4)) / 10)  # sin(10 ln x) = 1 inside [0.25, 10]
        return _grid(*[axis] * p.dim)
    if i == 10:
        return _grid((2 * np.arange(3) + 1) / 6, (2 * np.arange(4) + 1) / 8)
    return _data("optima.dat")[: p.optima, : p.dim].copy()


def _function(p: Problem):
    simple = {1: five_uneven_peak_trap, 2: equal_maxima, 3: uneven_decreasing_maxima, 4: himmelblau}
    simple |= {5: six_hump_camel_back, 6: shubert, 7: vincent, 8: shubert, 9: vincent, 10: modified_rastrigin}
    if p.index in simple:
        return simple[p.index]
    k = {11: 1, 12: 2, 13: 3, 14: 3, 15: 4, 16: 3, 17: 4, 18: 3, 19: 4, 20: 4}[p.index]
    return Composition(k, p.dim)


class CEC2013Field(Field):
    """F``index`` of the CEC'2013 niching suite as a field (maximised); :attr:`problem` holds the
    competition's settings, :meth:`peaks` the global optima."""

    def __init__(self, index: int):
        self.problem = p = problem(index)
        self.dim = p.dim
        self.name = f"cec2013-f{index}"
        self.bounds = (np.array(p.lo), np.array(p.hi))
        self._f = _function(p)
        self._optima = _global_optima(p)

    def value(self, points, t=0.0):
        return self._f(self._points(points))

    def peaks(self, t=0.0):
        return self._optima.copy()
