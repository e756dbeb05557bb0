"""Butterfly Mating Optimization: the paper's four phases as pure, vectorised functions.

Arrays are batch-first: positions ``(N, D)``, fitness and UV ``(N,)``. Nothing here knows about
robots, MuJoCo or time; :mod:`bmo3d.algorithm.swarm` wraps these functions in a small stateful swarm.

The phases (paper, section 2):

1. :func:`update_uv`: ``UV_i <- max(0, b1 UV_i + b2 f_i)``.
2. :func:`distribute_uv`: Bfly j reflects to i the share ``UV_j d_ij^-1 / sum_{k != j} d_jk^-1``.
3. :func:`select_lmates`: i orders the others by the UV it received from them, largest first, and
   takes the first j with ``UV_i < UV_j`` and ``f_i < f_j``; i is its own l-mate when none qualifies.
4. :func:`move`: a step of length ``Bs`` toward the l-mate (:func:`move_on_sphere`: a geodesic step).

Ordering by received UV and taking the first that passes both tests is the same as taking, among
the j that pass both tests, the largest received UV; ties go to the lower index. So selection needs
no sort and no N x N matrix.

Exact arithmetic (the plain loops of :mod:`bmo3d.algorithm.reference` give the same bits, so the same
l-mates): ``d_ij = max(sqrt(sum_c (x_ic - x_jc)^2), MIN_DISTANCE)`` with the squares summed in
coordinate order; ``S_j = sum_{k != j} 1 / d_jk`` summed in blocks of :data:`SUM_BLOCK`
consecutive k, one term at a time in index order within a block, then the block sums one after
another (terms beyond a radio range are 0, which changes no sum); the received UV is
``(1 / d_ij) * (UV_j / S_j)``. The order never depends on the number of threads.

How it runs (numba kernels, compiled on first use and cached on disk; float64, no fast-math):

* ``S_j``, global or with a dense radius test: tile (J, K), J <= K, of SUM_BLOCK x SUM_BLOCK
  pairs computes each 1/d once (``1/d_jk = 1/d_kj`` bit for bit) and yields the block sums of its
  rows and of its columns; the tiles are independent, so they run on all cores in one loop. One
  square root and one division a pair: the divider bounds it, and the kernel runs near that bound
  (about 1.6 ns a pair on these machines).
* The choice: a balanced k-d tree with leaves of about :data:`LEAF_SIZE` Bflies, each leaf with
  its box and its largest w = UV / S, UV and fitness. Row i scans its own leaf, then only the
  leaves that may hold a better candidate (largest UV and fitness above row i's, and the bound
  "largest w over box distance" not certainly below the best so far), largest bound first; a
  squared-distance bound skips the candidates that cannot beat the best by a wide margin, the rest
  get the exact score. A few dozen candidates a row instead of N / 2, so S_j is most of the work.
* With a radio range and few neighbours: k-d tree (``scipy.spatial.KDTree``) neighbour lists in
  CSR form, ``O(N k)`` time and memory; the same bits as the dense kernel.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from bmo3d.algorithm import _kernels_dense, _kernels_sparse, _kernels_tree
from bmo3d.algorithm._kernels_tree import build_tree, summarise_leaves
from bmo3d.core.jit import chunks_per_thread
from bmo3d.core.spaces import MIN_DISTANCE, move_toward, move_toward_on_sphere  # noqa: F401  (re-exported)

#: Elements per chunk of the row-chunked numpy work (rows x N), see :func:`map_row_chunks`.
CHUNK_ELEMENTS = 1 << 21

#: ``S_j`` is summed in blocks of this many consecutive indices k: one term at a time within a
#: block, then the block sums one after another (the kernels' tiles; :mod:`bmo3d.algorithm.reference` too).
SUM_BLOCK = 256

#: Bflies per leaf of the choice's k-d tree, at most (``chunk=``; the same l-mates for any).
LEAF_SIZE = 64

#: Rows of the choice handed to a thread at a time.
ROWS_PER_TASK = 32

#: With a radio range, neighbour lists are used when they hold at most this many entries (about
#: 24 bytes each) and the mean neighbour count is below N / 8; otherwise the dense kernel.
SPARSE_MAX_ENTRIES = 10_000_000

#: "auto", "always" (neighbour lists whenever there is a radius) or "never" (always dense).
NEIGHBOUR_LISTS = "auto"


# --- compiled kernels ---------------------------------------------------------------------------
# In _kernels_dense, _kernels_tree and _kernels_sparse, compiled by bmo3d.core.jit (numba, cached on
# disk, no fast-math: every operation is the IEEE one in the order written, which the exactness above needs).

#: Below this many Bflies the kernels run on the calling thread only: starting threads would cost
#: more than it saves, and small robot swarms then leave the other cores to the simulation.
SERIAL_BELOW = 1000

#: Loop iterations handed to a thread at a time (dynamic scheduling: a thread slowed down by other
#: work on the machine takes fewer, instead of holding up the others).
_PARALLEL_CHUNK = {
    "_normalisers_dense": 1,
    "_choose_leaves": 1,
    "_csr_from_pairs": 256,
    "_normalisers_sparse": 256,
    "_choose_sparse": 256,
}

#: name -> (threaded, serial) kernel
_TWINS = {**_kernels_dense.TWINS, **_kernels_tree.TWINS, **_kernels_sparse.TWINS}


def _run(name: str, n: int, *args) -> None:
    """Kernel ``name`` on all cores with dynamic scheduling, or on this thread when N is small."""
    threaded, serial = _TWINS[name]
    if n < SERIAL_BELOW:
        serial(*args)
        return
    with chunks_per_thread(_PARALLEL_CHUNK[name]):
        threaded(*args)


def update_uv(uv: np.ndarray, fitness: np.ndarray, b1: float, b2: float) -> np.ndarray:
    """Phase 1: the new UV of every Bfly, ``max(0, b1 * uv + b2 * fitness)``."""
    return np.maximum(0.0, b1 * np.asarray(uv, dtype=float) + b2 * np.asarray(fitness, dtype=float))


def _distances(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Distances from every point of ``a`` to every point of ``b``, into ``out``, floored.

    scipy's cdist sums the squared coordinate differences in index order, so a plain loop over
    the same formula gives the same bits (the reference tests rely on it).
    """
    from scipy.spatial.distance import cdist  # here, not at import: scipy.spatial costs ~40 MB

    cdist(a, b, "euclidean", out=out)
    return np.maximum(out, MIN_DISTANCE, out=out)


def _chunks(n: int, chunk: int | None) -> list[slice]:
    rows = chunk or max(1, CHUNK_ELEMENTS // max(n, 1))
    return [slice(start, min(n, start + rows)) for start in range(0, n, rows)]


def _inverse_distances(positions: np.ndarray, rows: slice, radius: float | None, out: np.ndarray) -> np.ndarray:
    """``out[r, j] = 1 / d_rj`` for the Bflies in ``rows``; zero on the diagonal and beyond ``radius``."""
    d = _distances(positions[rows], positions, out)
    far = None if radius is None else d > radius
    inv = np.divide(1.0, d, out=d)
    if far is not None:
        inv[far] = 0.0
    idx = np.arange(rows.stop - rows.start)
    inv[idx, rows.start + idx] = 0.0
    return inv


def _row_sums_in_order(a: np.ndarray) -> np.ndarray:
    """Each row of ``a`` summed as :data:`SUM_BLOCK` describes (``sum`` would add pairwise)."""
    n, m = a.shape
    nb = -(-m // SUM_BLOCK)
    if nb == 0:
        return np.zeros(n)
    padded = np.zeros((n, nb * SUM_BLOCK))  # trailing zeros change no sum
    padded[:, :m] = a
    parts = np.cumsum(padded.reshape(n, nb, SUM_BLOCK), axis=2)[:, :, -1]  # one term at a time
    return np.cumsum(parts, axis=1)[:, -1].copy()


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


def _neighbour_lists(positions: np.ndarray, radius: float | None):
    """``(indptr, indices)``: who is near whom (CSR, sorted by index), or None for the dense kernel.

    The k-d tree is asked for a slightly larger range, so the lists hold every pair within
    ``radius`` whatever the tree's own rounding; the kernels then apply ``d <= radius`` exactly.
    Which way is taken depends only on the positions, and both give the same bits.
    """
    n = positions.shape[0]
    if radius is None or NEIGHBOUR_LISTS == "never" or n < 2 or positions.shape[1] == 0:
        return None
    from scipy.spatial import KDTree  # here, not at import: the global path needs no scipy

    tree = KDTree(positions, leafsize=16)  # cKDTree's leaf size: the same tree, so the same pair order
    reach = float(radius) * (1.0 + 1e-9) + 1e-300
    if NEIGHBOUR_LISTS == "auto":
        sample = positions[:: max(1, n // 256)]
        mean = float(np.mean(tree.query_ball_point(sample, reach, return_length=True)))
        if mean * n > SPARSE_MAX_ENTRIES or mean > n / 8:
            return None
    pairs = tree.query_pairs(reach, output_type="ndarray")
    indptr = np.empty(n + 1, dtype=np.int64)
    indices = np.empty(2 * pairs.shape[0], dtype=np.int64)
    _run("_csr_from_pairs", n, pairs, n, indptr, indices)
    return indptr, indices


def _normalisers(xt: np.ndarray, radius: float, lists):
    """``(S, inv)``: S_j for every Bfly and, with neighbour lists, ``1/d`` of every list entry."""
    n = xt.shape[1]
    s = np.empty(n)
    if lists is None:
        nb = -(-n // SUM_BLOCK)
        tile_rows, tile_cols = np.triu_indices(nb)
        partial = np.empty((n, nb))
        if xt.shape[0] < 3:  # zero coordinates add +0.0 to d^2: the same bits, and the D = 3 kernel
            xt = np.concatenate([xt, np.zeros((3 - xt.shape[0], n))])
        _run(
            "_normalisers_dense",
            n,
            xt,
            radius,
            SUM_BLOCK,
            tile_rows.astype(np.int64),
            tile_cols.astype(np.int64),
            partial,
            s,
        )
        return s, None
    indptr, indices = lists
    inv = np.empty(indices.shape[0])
    _run("_normalisers_sparse", n, xt, indptr, indices, radius, SUM_BLOCK, inv, s)
    return s, inv


def _prepare(positions: np.ndarray, radius: float | None):
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2:
        raise ValueError(f"positions must be (N, D), got shape {positions.shape}")
    xt = np.ascontiguousarray(positions.T)  # (D, N): each coordinate contiguous for the kernels
    return positions, xt, (math.inf if radius is None else float(radius))


def share_normalisers(positions: np.ndarray, radius: float | None = None, chunk: int | None = None) -> np.ndarray:
    """``S_j = sum_{k != j} 1 / d_jk`` for every Bfly (only over k within ``radius`` when given).

    Summed in index order k as :data:`SUM_BLOCK` describes. ``chunk`` is accepted for
    compatibility and changes nothing.
    """
    positions, xt, r = _prepare(positions, radius)
    return _normalisers(xt, r, _neighbour_lists(positions, radius))[0]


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
    return inv * _received_weights(uv, share_normalisers(positions, radius))[None, :]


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
    received UV ``(1 / d_ij) (UV_j / S_j)`` is largest, ties to the lower index. ``radius``: j
    counts for i only if ``d_ij <= radius`` and ``S_j`` sums only over the k within it; then
    neighbour lists make it O(N k). ``heard``: an optional (N, N) bool mask of who received whose
    message (for small robot swarms). ``chunk``: Bflies per leaf of the choice's k-d tree, at most
    (the same l-mates for any).
    Memory: the N x N / SUM_BLOCK block sums of S_j without neighbour lists (13 MB at N = 20 000)
    and O(N) for the tree, O(N k) with neighbour lists; never N x N (unless ``heard``).
    """
    positions, xt, r = _prepare(positions, radius)
    n = positions.shape[0]
    uv = np.ascontiguousarray(uv, dtype=float)
    fitness = np.ascontiguousarray(fitness, dtype=float)
    if uv.shape != (n,) or fitness.shape != (n,):
        raise ValueError(f"uv and fitness must be ({n},), got {uv.shape} and {fitness.shape}")
    if heard is None:
        heard = np.ones((1, 1), dtype=bool)  # the kernels read (1, 1) as "everyone hears everyone"
    else:
        heard = np.ascontiguousarray(heard, dtype=bool)
        if heard.shape != (n, n):
            raise ValueError(f"heard must be ({n}, {n}), got {heard.shape}")
    lists = _neighbour_lists(positions, radius)
    s, inv = _normalisers(xt, r, lists)
    w = _received_weights(uv, s)
    lmates = np.empty(n, dtype=np.int64)
    if lists is None:
        _choose_with_tree(xt, uv, fitness, w, r, heard, int(chunk or LEAF_SIZE), lmates)
    else:
        _run("_choose_sparse", n, lists[0], lists[1], inv, uv, fitness, w, heard, lmates)
    return lmates


def select_lmates_listed(
    uv: np.ndarray, fitness: np.ndarray, positions: np.ndarray, indptr: np.ndarray, indices: np.ndarray
) -> np.ndarray:
    """Phase 3 when Bfly i hears exactly ``indices[indptr[i]:indptr[i + 1]]`` (CSR, sorted; a radio's
    neighbour lists): ``S_j`` sums over j's list and i chooses among its own, O(N k) time and memory.
    The same bits as :func:`select_lmates_received` given the same links as its ``valid``."""
    positions, xt, _ = _prepare(positions, None)
    n = positions.shape[0]
    uv = np.ascontiguousarray(uv, dtype=float)
    fitness = np.ascontiguousarray(fitness, dtype=float)
    indptr = np.ascontiguousarray(indptr, dtype=np.int64)
    indices = np.ascontiguousarray(indices, dtype=np.int64)
    s = np.empty(n)
    inv = np.empty(indices.shape[0])
    _run("_normalisers_sparse", n, xt, indptr, indices, math.inf, SUM_BLOCK, inv, s)
    lmates = np.empty(n, dtype=np.int64)
    everyone = np.ones((1, 1), dtype=bool)
    _run("_choose_sparse", n, indptr, indices, inv, uv, fitness, _received_weights(uv, s), everyone, lmates)
    return lmates


def _choose_with_tree(xt, uv, fitness, w, radius, heard, leaf, lmates):
    """The dense choice: a k-d tree with at most ``leaf`` Bflies a leaf, then :func:`_choose_leaves`."""
    if xt.shape[0] < 3:  # zero coordinates change no d^2 (nor any box distance): the D = 3 kernels
        xt = np.concatenate([xt, np.zeros((3 - xt.shape[0], xt.shape[1]))])
    nd, n = xt.shape
    depth = 0
    while -(-n // (1 << depth)) > leaf:
        depth += 1
    nodes = (2 << depth) - 1
    perm = np.empty(n, dtype=np.int64)
    start = np.empty(nodes, dtype=np.int64)
    end = np.empty(nodes, dtype=np.int64)
    build_tree(xt, depth, perm, start, end)  # serial: about 2 ms at N = 10 000
    first = (1 << depth) - 1
    lstart = start[first:].copy()
    lend = end[first:].copy()
    nl = lstart.shape[0]
    own = np.empty(n, dtype=np.int64)
    own[perm] = np.repeat(np.arange(nl), lend - lstart)
    xs = np.ascontiguousarray(xt[:, perm])
    ws = w[perm]
    us = uv[perm]
    fs = fitness[perm]
    lo = np.empty((nd, nl))
    hi = np.empty((nd, nl))
    top = np.empty((4, nl))
    summarise_leaves(xs, ws, us, fs, lstart, lend, lo, hi, top)
    args = (xt, uv, fitness, xs, ws, ws * ws, us, fs, perm, lstart, lend, lo, hi, top, own, radius, heard)
    _run("_choose_leaves", n, *args, ROWS_PER_TASK, lmates)


def move(positions: np.ndarray, lmates: np.ndarray, step_size: float | np.ndarray) -> np.ndarray:
    """Phase 4: ``x_i + Bs (x_m - x_i) / ||x_m - x_i||``; a Bfly that is its own l-mate stays."""
    positions = np.asarray(positions, dtype=float)
    return move_toward(positions, positions[lmates], step_size)


def move_on_sphere(
    positions: np.ndarray, lmates: np.ndarray, step_size: float | np.ndarray, radius: float | None = None
) -> np.ndarray:
    """Phase 4 on a sphere centred at the origin: a geodesic step of arc ``step_size`` toward the l-mate."""
    positions = np.asarray(positions, dtype=float)
    return move_toward_on_sphere(positions, positions[lmates], step_size, radius)


def received_share_normalisers(own_positions: np.ndarray, rx_positions: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """``S_j`` as robot j computes it from the positions it received: ``sum_k valid[j, k] / d_jk``.

    ``own_positions`` (N, D) each robot's own estimate; ``rx_positions`` (N, D) the positions as
    broadcast; ``valid`` (N, N) who received whom. Equals :func:`share_normalisers` bit for bit when
    every message arrives and the estimates are the broadcast positions.
    """
    n = own_positions.shape[0]
    inv = np.divide(1.0, _distances(own_positions, rx_positions, np.empty((n, n))))
    return _row_sums_in_order(inv * valid)  # in index order, like share_normalisers


def select_lmates_received(
    uv: np.ndarray,
    fitness: np.ndarray,
    positions: np.ndarray,
    rx_uv: np.ndarray,
    rx_fitness: np.ndarray,
    rx_positions: np.ndarray,
    rx_norms: np.ndarray,
    valid: np.ndarray,
) -> np.ndarray:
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
