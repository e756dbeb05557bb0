"""Each Bfly's own probe shape: the covariance update of the (1+1)-CMA-ES, batched over the Bflies.

``BMOCfg.probe_shape = "cma"`` (niching variant, off by default): a polishing Bfly draws its probe as
``home + probe * A z / sqrt(D)`` with ``z ~ N(0, I)`` and its own matrix ``A`` (D, D), instead of
``home + probe * u`` with ``u`` a random unit direction. After a probe that read better than its home,
``A`` takes the rank-one update of the (1+1)-CMA-ES (C. Igel, T. Suttorp and N. Hansen, *A computational
efficient covariance matrix update and a (1+1)-CMA for evolution strategies*, GECCO 2006): ``C = A A^T``
becomes ``(1 - c_cov) C + c_cov y y^T`` for its successful step ``y = A z``, applied as
``A <- a A + b y z^T`` without forming ``C`` (``"cma-path"``: toward ``p p^T`` for the evolution path
``p`` of its successful steps, with ``w = A^-1 p`` in place of ``z``), while the Bfly's
smoothed success rate is below ``P_THRESH`` (beyond it the step size, not the shape, is what is
wrong). The step size stays the variant's own success rule (``probe_grow`` / ``probe_shrink``: 1.5 /
0.9 is a 1/5 rule), so ``A`` is kept at ``trace(A A^T) = D``: it carries the probe's shape, ``probe``
its length (the mean squared length of a probe is ``probe^2`` with either shape, and the probe floor
and the filing rules mean what they did).

Optionally *active* (Arnold and Hansen, GECCO 2010): after a probe that read worse, ``C`` becomes
``(1 + c_minus) C - c_minus y y^T`` (here only when it keeps ``C`` positive definite), so the directions
that fail shrink as the ones that succeed grow; a narrow ridge is learned in fewer probes.

Only the Bfly's own probes and readings enter its matrix: nothing a robot does not know. Arrays
(N, D, D), no loop over the Bflies.
"""

from __future__ import annotations

import numpy as np

#: (1+1)-CMA-ES constants (Igel et al. 2006): the smoothed success rate's target and learning rate,
#: and the rate above which the covariance is not updated.
P_TARGET = 2.0 / 11.0
P_THRESH = 0.44
C_P = P_TARGET / (2.0 + P_TARGET)


def c_cov(dim: int) -> float:
    """The covariance learning rate of the (1+1)-CMA-ES, ``2 / (D^2 + 6)``."""
    return 2.0 / (dim * dim + 6.0)


def c_minus(dim: int) -> float:
    """The active update's rate (Arnold and Hansen 2010), ``0.4 / (D^1.6 + 1)``."""
    return 0.4 / (dim**1.6 + 1.0)


def identity(n: int, dim: int) -> np.ndarray:
    """(N, D, D) identity shapes."""
    return np.broadcast_to(np.eye(dim), (n, dim, dim)).copy()


def draw(shape: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, D) probe directions ``A z / sqrt(D)``, ``z ~ N(0, I)`` (mean squared length 1 when
    ``trace(A A^T) = D``)."""
    n, dim, _ = shape.shape
    z = rng.normal(size=(n, dim))
    return np.einsum("nij,nj->ni", shape, z) / np.sqrt(dim)


def normalise(shape: np.ndarray) -> np.ndarray:
    """``shape`` scaled so that ``trace(A A^T) = D`` for every Bfly."""
    dim = shape.shape[-1]
    fro2 = np.einsum("nij,nij->n", shape, shape)
    return shape * np.sqrt(dim / np.maximum(fro2, 1e-300))[:, None, None]


def update(
    shape: np.ndarray,
    psucc: np.ndarray,
    path: np.ndarray,
    steps: np.ndarray,
    rows: np.ndarray,
    success: np.ndarray,
    active: bool = False,
    cumulate: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shapes, smoothed success rates and evolution paths after the probes of the Bflies ``rows``
    (N,) bool, whose probe displacements were ``steps`` (N, D) in units of their probe (``A z /
    sqrt(D)``) and which read better than their homes where ``success`` (N,) bool. A success moves
    ``C`` toward ``y y^T`` for its step ``y`` (the (1+1)-Cholesky-CMA-ES of Igel et al. 2006); with
    ``cumulate``, toward ``p p^T`` for the evolution path ``p <- (1 - c_c) p + sqrt(c_c (2 - c_c)) y``,
    ``c_c = 2 / (D + 2)`` (their (1+1)-CMA-ES): successive steps along a valley add up, so a smooth
    valley is learned in fewer probes (on the CEC'2013 suite it did worse: docs/cec2013.md)."""
    if not rows.any():
        return shape, psucc, path
    n, dim, _ = shape.shape
    psucc = np.where(rows, (1 - C_P) * psucc + C_P * success, psucc)
    shape = shape.copy()
    y = steps * np.sqrt(dim)  # = A z
    cc = c_cov(dim)
    c_c = 2.0 / (dim + 2.0)
    learn = rows & success & (psucc < P_THRESH)
    if cumulate:
        path = np.where(
            learn[:, None],
            (1 - c_c) * path + np.sqrt(c_c * (2 - c_c)) * y,
            np.where((rows & success)[:, None], (1 - c_c) * path, path),
        )
    good = np.flatnonzero(learn)
    bad = np.flatnonzero(rows & ~success) if active else np.zeros(0, dtype=int)
    for which, rate, vec in ((good, cc, path if cumulate else y), (bad, -c_minus(dim), y)):
        if not len(which):
            continue
        a_ = shape[which]
        yy = vec[which]
        z = np.linalg.solve(a_, yy[:, :, None])[:, :, 0]
        z2 = np.einsum("ni,ni->n", z, z)
        ok = np.isfinite(z2) & (z2 > 0)
        if rate < 0:  # active: only where C stays positive definite (1 - |c-| z2 / (1 + |c-|) > 0)
            ok &= 1 + rate * z2 / (1 - rate) > 0.05
        z2 = np.where(ok, z2, 1.0)
        a = np.sqrt(1 - rate)
        b = a / z2 * (np.sqrt(1 + rate / (1 - rate) * z2) - 1)
        new = a * a_ + b[:, None, None] * yy[:, :, None] * z[:, None, :]
        shape[which] = np.where(ok[:, None, None], new, a_)
    return normalise(shape), psucc, path
