"""Butterfly Mating Optimization: the paper's four phases as pure, vectorised functions.

Arrays are batch-first: positions ``(N, D)``, fitness and UV ``(N,)``. Nothing here knows about
robots, MuJoCo or time; :mod:`bmo3d.swarm` wraps these functions in a small stateful swarm.

The phases (paper, section 2):

1. :func:`update_uv`: ``UV_i <- max(0, b1 UV_i + b2 f_i)``.
2. :func:`distribute_uv`: Bfly j reflects to i the share ``UV_j d_ij^-1 / sum_{k != j} d_jk^-1``.
3. :func:`select_lmates`: i orders the others by the UV it received from them, largest first, and
   takes the first j with ``UV_i < UV_j`` and ``f_i < f_j``; i is its own l-mate when none qualifies.
4. :func:`move`: a step of length ``Bs`` toward the l-mate (:func:`move_on_sphere`: a geodesic step).

Ordering by received UV and taking the first that passes both tests is the same as taking, among
the j that pass both tests, the largest received UV; ties go to the lower index. So selection needs
no sort and no N x N matrix: rows are processed in chunks and memory stays O(N x chunk).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial.distance import cdist

#: Distances below this count as this (coincident Bflies would otherwise divide by zero).
MIN_DISTANCE = 1e-9

#: Elements per chunk of the pairwise work (rows x N): about 16 MB per float64 buffer.
CHUNK_ELEMENTS = 1 << 21


def update_uv(uv: np.ndarray, fitness: np.ndarray, b1: float, b2: float) -> np.ndarray:
    """Phase 1: the new UV of every Bfly, ``max(0, b1 * uv + b2 * fitness)``."""
    return np.maximum(0.0, b1 * np.asarray(uv, dtype=float) + b2 * np.asarray(fitness, dtype=float))


def _distances(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Distances from every point of ``a`` to every point of ``b``, into ``out``, floored.

    scipy's cdist sums the squared coordinate differences in index order, so a plain loop over
    the same formula gives the same bits (the reference tests rely on it).
    """
    cdist(a, b, "euclidean", out=out)
    return np.maximum(out, MIN_DISTANCE, out=out)


def _chunks(n: int, chunk: int | None) -> list[slice]:
    rows = chunk or max(1, CHUNK_ELEMENTS // max(n, 1))
    return [slice(start, min(n, start + rows)) for start in range(0, n, rows)]


def _inverse_distances(positions: np.ndarray, rows: slice, radius: float | None, out: np.ndarray) -> np.ndarray:
    """``out[r, j] = 1 / d_rj`` for the Bflies in ``rows``; zero on the diagonal and beyond ``radius``."""
    d = _distances(positions[rows], positions, out)
    if radius is not None:
        far = d > radius
    inv = np.divide(1.0, d, out=d)
    if radius is not None:
        inv[far] = 0.0
    idx = np.arange(rows.stop - rows.start)
    inv[idx, rows.start + idx] = 0.0
    return inv


def map_row_chunks(fn, n: int, chunk: int | None) -> None:
    """Run ``fn(rows, buffer)`` over row chunks on two threads (numpy and cdist release the GIL)."""
    chunks = _chunks(n, chunk)
    rows = chunks[0].stop - chunks[0].start
    if len(chunks) < 4:
        buf = np.empty((rows, n))
        for c in chunks:
            fn(c, buf[: c.stop - c.start])
        return
    buffers = [np.empty((rows, n)) for _ in range(_WORKERS)]

    def work(k):
        for c in chunks[k::_WORKERS]:
            fn(c, buffers[k][: c.stop - c.start])

    list(_pool().map(work, range(_WORKERS)))


_WORKERS = 2
_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_WORKERS, thread_name_prefix="bmo")
    return _POOL


def share_normalisers(positions: np.ndarray, radius: float | None = None, chunk: int | None = None) -> np.ndarray:
    """``S_j = sum_{k != j} 1 / d_jk`` for every Bfly (only over k within ``radius`` when given)."""
    positions = np.asarray(positions, dtype=float)
    s = np.empty(positions.shape[0])

    def rows_sum(rows, buf):
        s[rows] = _inverse_distances(positions, rows, radius, buf).sum(axis=1)

    map_row_chunks(rows_sum, positions.shape[0], chunk)
    return s


def distribute_uv(uv: np.ndarray, positions: np.ndarray, radius: float | None = None) -> np.ndarray:
    """Phase 2 as a full matrix: ``R[i, j] = UV_{j->i}``, the UV that Bfly i receives from Bfly j.

    N x N: meant for small swarms and for inspection; :func:`select_lmates` never builds it.
    A Bfly keeps no share of its own UV (``R[i, i] = 0``). With ``radius``, j shares its UV only
    among the Bflies within that distance.
    """
    uv = np.asarray(uv, dtype=float)
    positions = np.asarray(positions, dtype=float)
    n = positions.shape[0]
    inv = _inverse_distances(positions, slice(0, n), radius, np.empty((n, n)))
    return inv * _received_weights(uv, inv.sum(axis=1))[None, :]


def _received_weights(uv: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``w_j = UV_j / S_j``, so that the UV i receives from j is ``w_j / d_ij`` (0 when S_j is 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s > 0, uv / s, 0.0)


def select_lmates(
    uv: np.ndarray,
    fitness: np.ndarray,
    positions: np.ndarray,
    *,
    radius: float | None = None,
    heard: np.ndarray | None = None,
    chunk: int | None = None,
) -> np.ndarray:
    """Phase 3: the index of every Bfly's l-mate, ``(N,)`` int; i itself when none qualifies.

    Among the j that i can hear with ``UV_i < UV_j`` and ``f_i < f_j``, the l-mate is the one whose
    received UV ``UV_j d_ij^-1 / S_j`` is largest, ties to the lower index. Works in row chunks:
    memory is O(N x chunk), never N x N (unless ``heard``, an optional (N, N) bool mask of who
    received whose message, is given: that is for small robot swarms).
    """
    uv = np.asarray(uv, dtype=float)
    fitness = np.asarray(fitness, dtype=float)
    positions = np.asarray(positions, dtype=float)
    n = positions.shape[0]
    lmates = np.arange(n)
    heard = None if heard is None else np.asarray(heard, dtype=bool)

    def choose(rows, inv, w):
        # The strict UV test already excludes i itself; beyond the radius inv is 0 (not heard).
        ok = np.greater(uv[None, :], uv[rows, None])
        ok &= np.greater(fitness[None, :], fitness[rows, None])
        if radius is not None:
            ok &= inv > 0.0
        if heard is not None:
            ok &= heard[rows]
        score = np.multiply(inv, w[None, :], out=inv)  # (rows, N) received UV
        # A qualifying j has UV_j > UV_i >= 0, so its received UV is > 0; zero marks the rest.
        np.multiply(score, ok, out=score)
        best = np.argmax(score, axis=1)  # first maximum: ties go to the lower index
        found = score[np.arange(rows.stop - rows.start), best] > 0.0
        lmates[rows] = np.where(found, best, lmates[rows])

    if len(_chunks(n, chunk)) == 1:  # small swarm: one pass over the whole matrix
        everyone = slice(0, n)
        inv = _inverse_distances(positions, everyone, radius, np.empty((n, n)))
        choose(everyone, inv, _received_weights(uv, inv.sum(axis=1)))
        return lmates
    w = _received_weights(uv, share_normalisers(positions, radius, chunk))
    map_row_chunks(lambda rows, buf: choose(rows, _inverse_distances(positions, rows, radius, buf), w), n, chunk)
    return lmates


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


def move(positions: np.ndarray, lmates: np.ndarray, step_size: float | np.ndarray) -> np.ndarray:
    """Phase 4: ``x_i + Bs (x_m - x_i) / ||x_m - x_i||``; a Bfly that is its own l-mate stays."""
    positions = np.asarray(positions, dtype=float)
    return move_toward(positions, positions[lmates], step_size)


def move_toward_on_sphere(positions: np.ndarray, targets: np.ndarray, step_size: float | np.ndarray,
                          radius: float | None = None) -> np.ndarray:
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


def move_on_sphere(positions: np.ndarray, lmates: np.ndarray, step_size: float | np.ndarray,
                   radius: float | None = None) -> np.ndarray:
    """Phase 4 on a sphere centred at the origin: a geodesic step of arc ``step_size`` toward the l-mate."""
    positions = np.asarray(positions, dtype=float)
    return move_toward_on_sphere(positions, positions[lmates], step_size, radius)


def received_share_normalisers(own_positions: np.ndarray, rx_positions: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``S_j`` as robot j computes it from the positions it received: ``sum_k valid[j, k] / d_jk``.

    ``own_positions`` (N, D) each robot's own estimate; ``rx_positions`` (N, D) the positions as
    broadcast; ``valid`` (N, N) who received whom. Equals :func:`share_normalisers` when every
    message arrives and the estimates are the broadcast positions.
    """
    n = own_positions.shape[0]
    inv = np.divide(1.0, _distances(own_positions, rx_positions, np.empty((n, n))))
    return (inv * valid).sum(axis=1)


def select_lmates_received(uv: np.ndarray, fitness: np.ndarray, positions: np.ndarray, rx_uv: np.ndarray,
                           rx_fitness: np.ndarray, rx_positions: np.ndarray, rx_norms: np.ndarray,
                           valid: np.ndarray) -> np.ndarray:
    """l-mates chosen from received messages only (robots): ``(N,)``, i itself when none qualifies.

    Robot i knows its own ``uv[i]``, ``fitness[i]`` and estimated ``positions[i]``; from sender j it
    has, when ``valid[i, j]``, the broadcast ``rx_uv[j]``, ``rx_fitness[j]``, ``rx_positions[j]`` and
    ``rx_norms[j]`` (j's ``S_j``). The rule is the paper's: largest received UV
    ``rx_uv[j] / rx_norms[j] / d_ij`` among the j with ``UV_i < UV_j`` and ``f_i < f_j``, ties to the
    lower index. O(N^2) memory: for robot swarms, not for the 10^4-Bfly benchmarks.
    """
    n = positions.shape[0]
    inv = np.divide(1.0, _distances(positions, rx_positions, np.empty((n, n))))
    w = _received_weights(np.asarray(rx_uv, dtype=float), np.asarray(rx_norms, dtype=float))
    score = inv * w[None, :]
    ok = valid & (rx_uv[None, :] > uv[:, None]) & (rx_fitness[None, :] > fitness[:, None])
    np.copyto(score, -1.0, where=~ok)
    best = np.argmax(score, axis=1)
    found = score[np.arange(n), best] >= 0.0
    return np.where(found, best, np.arange(n))
