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
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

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
# Plain functions here, compiled by _compile() on first use (importing bmo3d.algorithm.bmo does not import
# numba). cache=True keeps the machine code on disk, so later runs start without compiling.
# No fast-math: every operation is the IEEE one in the order written, which the exactness above needs.

_prange = range  # numba.prange once compiled


def _inverse_distance(xt, j, k, radius):
    """``1 / d_jk`` (0 beyond ``radius``), ``xt`` (D, N): the formula of the module docstring."""
    d2 = 0.0
    for c in range(xt.shape[0]):
        t = xt[c, j] - xt[c, k]
        d2 += t * t
    d = math.sqrt(d2)
    if d < MIN_DISTANCE:
        d = MIN_DISTANCE
    if d > radius:
        return 0.0
    return 1.0 / d


def _tile_diagonal(xt, j0, j1, radius, acc):
    """``acc[j - j0]``: the sum over k in [j0, j1), k != j, in index order; each pair computed once."""
    for q in range(j1 - j0):
        acc[q] = 0.0
    for j in range(j0, j1):
        total = acc[j - j0]  # already holds every k < j of the block (added while row k ran)
        for k in range(j + 1, j1):
            v = _inverse_distance(xt, j, k, radius)
            total += v
            acc[k - j0] += v
        acc[j - j0] = total


def _tile_offdiagonal(xt, j0, j1, k0, k1, radius, rows, cols, vbuf, cbuf, diagonal):
    """The pairs (j, k), j in [j0, j1), k in [k0, k1): ``rows[j - j0]`` sums the k in order,
    ``cols[k - k0]`` the j in order; each pair computed once.

    D = 3 (callers pad a smaller D with zero coordinates, which changes no bit), eight rows at a
    time: two loops over the columns, four rows each, compute 1/d into ``vbuf`` and add them to the
    column sums in row order (one vectorised loop keeps the divider busy); then the eight row sums
    run as eight independent chains. ``diagonal`` (j0 == k0): the row sums only, each pair computed
    twice but vectorised (far faster than the triangle one term at a time), k == j adding 0.
    The columns are copied into ``cbuf`` (3 rows): with ``vbuf`` and ``cols`` rows of one scratch
    array whose row stride is not a multiple of 4 KiB, no load and store streams alias (4K aliasing
    made the time of a tile vary threefold with where its buffers happened to be allocated).
    """
    if xt.shape[0] != 3:
        _tile_offdiagonal_any(xt, j0, j1, k0, k1, radius, rows, cols, vbuf, cbuf[0])
        return
    nk = k1 - k0
    for q in range(nk):
        cols[q] = 0.0
    c0 = cbuf[0, :nk]
    c1 = cbuf[1, :nk]
    c2 = cbuf[2, :nk]
    for q in range(nk):
        c0[q] = xt[0, k0 + q]
        c1[q] = xt[1, k0 + q]
        c2[q] = xt[2, k0 + q]
    j = j0
    while j + 8 <= j1:
        _four_rows3(xt, j, c0, c1, c2, radius, cols, vbuf[0:4])
        _four_rows3(xt, j + 4, c0, c1, c2, radius, cols, vbuf[4:8])
        if diagonal:
            for r in range(8):
                vbuf[r, j + r - k0] = 0.0
        b0, b1, b2, b3, b4, b5, b6, b7 = vbuf[0], vbuf[1], vbuf[2], vbuf[3], vbuf[4], vbuf[5], vbuf[6], vbuf[7]
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
        for q in range(nk):
            s0 += b0[q]
            s1 += b1[q]
            s2 += b2[q]
            s3 += b3[q]
            s4 += b4[q]
            s5 += b5[q]
            s6 += b6[q]
            s7 += b7[q]
        o = j - j0
        rows[o] = s0
        rows[o + 1] = s1
        rows[o + 2] = s2
        rows[o + 3] = s3
        rows[o + 4] = s4
        rows[o + 5] = s5
        rows[o + 6] = s6
        rows[o + 7] = s7
        j += 8
    for r in range(j, j1):  # the last rows, one at a time
        total = 0.0
        for q in range(nk):
            v = _inverse_distance(xt, r, k0 + q, radius) if r != k0 + q else 0.0
            cols[q] += v
            total += v
        rows[r - j0] = total


def _tile_offdiagonal_any(xt, j0, j1, k0, k1, radius, rows, cols, vbuf, d2buf):
    """:func:`_tile_offdiagonal` for any D: four rows at a time, in vectorised loops over columns."""
    nd = xt.shape[0]
    nk = k1 - k0
    for q in range(nk):
        cols[q] = 0.0
    j = j0
    while j < j1:
        nr = min(4, j1 - j)
        for r in range(nr):
            vr = vbuf[r]
            for q in range(nk):
                d2buf[q] = 0.0
            for c in range(nd):
                a = xt[c, j + r]
                col = xt[c, k0:k1]
                for q in range(nk):
                    t = a - col[q]
                    d2buf[q] += t * t
            for q in range(nk):
                d = max(math.sqrt(d2buf[q]), MIN_DISTANCE)
                v = 1.0 / d
                vr[q] = v if d <= radius else 0.0
        for r in range(nr):
            vr = vbuf[r]
            for q in range(nk):
                cols[q] += vr[q]
        if nr == 4:
            v0 = vbuf[0]
            v1 = vbuf[1]
            v2 = vbuf[2]
            v3 = vbuf[3]
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            for q in range(nk):
                s0 += v0[q]
                s1 += v1[q]
                s2 += v2[q]
                s3 += v3[q]
            rows[j - j0] = s0
            rows[j - j0 + 1] = s1
            rows[j - j0 + 2] = s2
            rows[j - j0 + 3] = s3
        else:
            for r in range(nr):
                vr = vbuf[r]
                total = 0.0
                for q in range(nk):
                    total += vr[q]
                rows[j - j0 + r] = total
        j += nr


def _four_rows3(xt, j, c0, c1, c2, radius, cols, vbuf):
    """1/d of rows j..j+3 against the columns (c0, c1, c2) into ``vbuf``; ``cols`` gains them in row order."""
    a00, a01, a02 = xt[0, j], xt[1, j], xt[2, j]
    a10, a11, a12 = xt[0, j + 1], xt[1, j + 1], xt[2, j + 1]
    a20, a21, a22 = xt[0, j + 2], xt[1, j + 2], xt[2, j + 2]
    a30, a31, a32 = xt[0, j + 3], xt[1, j + 3], xt[2, j + 3]
    v0, v1, v2, v3 = vbuf[0], vbuf[1], vbuf[2], vbuf[3]
    for q in range(c0.shape[0]):
        x0 = c0[q]
        x1 = c1[q]
        x2 = c2[q]
        w0 = _inverse3(a00 - x0, a01 - x1, a02 - x2, radius)
        w1 = _inverse3(a10 - x0, a11 - x1, a12 - x2, radius)
        w2 = _inverse3(a20 - x0, a21 - x1, a22 - x2, radius)
        w3 = _inverse3(a30 - x0, a31 - x1, a32 - x2, radius)
        v0[q] = w0
        v1[q] = w1
        v2[q] = w2
        v3[q] = w3
        cols[q] = (((cols[q] + w0) + w1) + w2) + w3


def _inverse3(t0, t1, t2, radius):
    """:func:`_inverse_distance` from the three coordinate differences."""
    d = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    d = MIN_DISTANCE if d < MIN_DISTANCE else d
    v = 1.0 / d  # unconditionally: a select, not a branch, so the loop vectorises
    return v if d <= radius else 0.0


def _normalisers_dense(xt, radius, block, tile_rows, tile_cols, partial, s):
    """``s[j] = S_j`` over all pairs (within ``radius``; ``inf`` for global), O(N^2 / block) memory.

    ``partial[j, b]`` is the sum over the k of block b (:data:`SUM_BLOCK`). Tile (J, K), J <= K,
    gives ``partial[j, K]`` for its rows and ``partial[k, J]`` for its columns, so each pair is
    computed once and the tiles are independent: one parallel loop, no ordering between threads.
    """
    n = xt.shape[1]
    for t in _prange(tile_rows.shape[0]):
        jb = tile_rows[t]
        kb = tile_cols[t]
        j0 = jb * block
        j1 = min(n, j0 + block)
        rows = np.empty(block)
        stride = block + 16 if (block + 16) % 256 else block + 24  # not a multiple of 2 KiB: see _tile_offdiagonal
        scratch = np.empty((12, stride))
        vbuf = scratch[0:8]
        cols = scratch[8]
        cbuf = scratch[9:12]
        if jb == kb and xt.shape[0] == 3:
            _tile_offdiagonal(xt, j0, j1, j0, j1, radius, rows, cols, vbuf, cbuf, True)
        elif jb == kb:
            _tile_diagonal(xt, j0, j1, radius, rows)
        else:
            k0 = kb * block
            k1 = min(n, k0 + block)
            _tile_offdiagonal(xt, j0, j1, k0, k1, radius, rows, cols, vbuf, cbuf, False)
            for q in range(k1 - k0):
                partial[k0 + q, jb] = cols[q]
        for q in range(j1 - j0):
            partial[j0 + q, kb] = rows[q]
    for j in _prange(n):
        total = 0.0
        for b in range(partial.shape[1]):
            total += partial[j, b]
        s[j] = total


def _select_nth(perm, lo, hi, nth, xt, dim):
    """Reorder ``perm[lo:hi]`` so that ``xt[dim, perm[nth]]`` has no larger key before it and no
    smaller one after it (Hoare's selection, median-of-three pivot)."""
    while hi - lo > 2:
        size = hi - lo
        a = xt[dim, perm[lo]]
        b = xt[dim, perm[(lo + hi) // 2]]
        z = xt[dim, perm[hi - 1]]
        pivot = max(min(a, b), min(max(a, b), z))
        i = lo
        j = hi - 1
        while i <= j:
            while i < hi and xt[dim, perm[i]] < pivot:
                i += 1
            while j >= lo and xt[dim, perm[j]] > pivot:
                j -= 1
            if i <= j:
                t = perm[i]
                perm[i] = perm[j]
                perm[j] = t
                i += 1
                j -= 1
        if nth <= j:
            hi = j + 1
        elif nth >= i:
            lo = i
        if hi - lo == size:  # nth is in place (or NaN keys stopped progress: only the tree's shape suffers)
            return
    if hi - lo == 2 and xt[dim, perm[lo + 1]] < xt[dim, perm[lo]]:
        t = perm[lo]
        perm[lo] = perm[lo + 1]
        perm[lo + 1] = t


def _build_tree(xt, depth, perm, start, end):
    """A balanced k-d tree over the Bflies, implicit (node t has children 2t+1 and 2t+2): ``perm``
    is reordered so that node t holds ``perm[start[t]:end[t]]``; each split halves the count
    across the widest coordinate."""
    nd, n = xt.shape
    for p in range(n):
        perm[p] = p
    start[0] = 0
    end[0] = n
    first = 0
    for level in range(depth):
        count = 1 << level
        for u in range(count):
            t = first + u
            s = start[t]
            e = end[t]
            m = s + (e - s) // 2
            widest = 0
            extent = -1.0
            for c in range(nd):
                lo = math.inf
                hi = -math.inf
                for p in range(s, e):
                    v = xt[c, perm[p]]
                    lo = min(lo, v)
                    hi = max(hi, v)
                if hi - lo > extent:
                    extent = hi - lo
                    widest = c
            if nd > 0 and e - s > 1:
                _select_nth(perm, s, e, m, xt, widest)
            start[2 * t + 1] = s
            end[2 * t + 1] = m
            start[2 * t + 2] = m
            end[2 * t + 2] = e
        first += count


def _summarise_leaves(xs, ws, us, fs, lstart, lend, lo, hi, top):
    """Per leaf l: its bounding box ``lo[:, l]``/``hi[:, l]`` and ``top[:, l]``: the largest w, its
    square, the largest UV and fitness of its Bflies (-inf for an empty leaf)."""
    nd = xs.shape[0]
    for t in range(lstart.shape[0]):
        for c in range(nd):
            lo[c, t] = math.inf
            hi[c, t] = -math.inf
        w = -math.inf
        u = -math.inf
        g = -math.inf
        for p in range(lstart[t], lend[t]):
            for c in range(nd):
                lo[c, t] = min(lo[c, t], xs[c, p])
                hi[c, t] = max(hi[c, t], xs[c, p])
            w = max(w, ws[p])
            u = max(u, us[p])
            g = max(g, fs[p])
        top[0, t] = w
        top[1, t] = w * w
        top[2, t] = u
        top[3, t] = g


def _gap(lo, hi, a):
    """How far ``a`` lies outside ``[lo, hi]`` (conditional expressions, not max: they vectorise)."""
    g = lo - a if lo - a > a - hi else a - hi
    return g if g > 0.0 else 0.0


def _flag_leaf(xt, i, ui, fi, xs, ws2, us, fs, p0, p1, r2, bound, dbuf):
    """The vectorised pass of :func:`_scan_leaf`: ``dbuf[q]`` = d^2 of Bfly ``p0 + q`` when it
    qualifies (UV and fitness above row i's, maybe within range) and is not certainly below the
    best so far, else -1; returns how many are flagged."""
    nd = xt.shape[0]
    min2 = MIN_DISTANCE * MIN_DISTANCE
    flagged = 0
    if nd == 3:
        a0 = xt[0, i]
        a1 = xt[1, i]
        a2 = xt[2, i]
        for q in range(p1 - p0):
            p = p0 + q
            t0 = a0 - xs[0, p]
            t1 = a1 - xs[1, p]
            t2 = a2 - xs[2, p]
            dq = t0 * t0 + t1 * t1 + t2 * t2
            keep = (us[p] > ui) & (fs[p] > fi) & (dq <= r2) & (ws2[p] >= bound * (dq if dq > min2 else min2))
            dbuf[q] = dq if keep else -1.0
            flagged += keep
        return flagged
    for q in range(p1 - p0):
        p = p0 + q
        dq = 0.0
        for c in range(nd):
            g = xt[c, i] - xs[c, p]
            dq += g * g
        keep = (us[p] > ui) & (fs[p] > fi) & (dq <= r2) & (ws2[p] >= bound * (dq if dq > min2 else min2))
        dbuf[q] = dq if keep else -1.0
        flagged += keep
    return flagged


def _scan_leaf(xt, i, ui, fi, xs, ws, ws2, us, fs, ids, p0, p1, r2, radius, heard, use_heard, best, mate, bound, dbuf):
    """The Bflies ``[p0, p1)`` of one leaf as row i's candidates: ``(best, mate, bound)`` updated.

    :func:`_flag_leaf` flags the few worth it; they get the exact score.
    """
    if _flag_leaf(xt, i, ui, fi, xs, ws2, us, fs, p0, p1, r2, bound, dbuf) == 0:
        return best, mate, bound
    for q in range(p1 - p0):
        dq = dbuf[q]
        if dq < 0.0:
            continue
        p = p0 + q
        k = ids[p]
        if use_heard and not heard[i, k]:
            continue
        d = max(math.sqrt(dq), MIN_DISTANCE)
        if d > radius:
            continue
        score = (1.0 / d) * ws[p]
        if mate < 0 or score > best or (score == best and k < mate):
            best = score
            mate = k
            if best > 1e-100 and best < 1e100:
                bound = best * best * (1.0 - 1e-10)
    return best, mate, bound


def _choose_leaves(xt, uv, f, xs, ws, ws2, us, fs, ids, lstart, lend, lo, hi, top, own, radius, heard, rows, out):
    """Each Bfly's l-mate, ``rows`` rows per parallel task: its own leaf and its neighbours in the
    tree first, then the other leaves that may hold a better candidate, largest bound first.

    A candidate or a leaf is skipped only when it certainly cannot win: ``w^2 < b^2 d^2 (1 - 1e-10)``
    (b the best score so far) means ``w / d < b`` by far more than the few roundings of a score, and
    a leaf's box distance is never above the d^2 computed to any Bfly inside it (rounding is
    monotone). Leaves whose largest UV or fitness is not above row i's hold no candidate.
    ``heard`` (N, N) bool, or (1, 1) for "everyone".
    """
    nd, n = xt.shape
    nl = lstart.shape[0]
    r2 = radius * radius * (1.0 + 1e-12)  # d^2 above this: certainly d > radius
    min2 = MIN_DISTANCE * MIN_DISTANCE
    use_heard = heard.shape[0] > 1
    tw = top[0]
    tw2 = top[1]
    tu = top[2]
    tf = top[3]
    wide = 0
    for t in range(nl):
        wide = max(wide, lend[t] - lstart[t])
    for task in _prange((n + rows - 1) // rows):
        d2 = np.empty(nl)
        ok = np.zeros(-(-nl // 8) * 8, dtype=np.uint8)
        ok_words = ok.view(np.uint64)  # eight flags at a time: most are 0
        cand = np.empty(nl, dtype=np.int64)
        key = np.empty(nl)
        dbuf = np.empty(wide)
        for i in range(task * rows, min(n, (task + 1) * rows)):
            ui = uv[i]
            fi = f[i]
            l0 = own[i]
            best = 0.0
            mate = -1
            bound = 0.0
            seeds = 1
            for s in range(4):  # the own leaf, then its neighbours in the tree until a best is found
                t = l0 ^ s
                if s > 0 and (bound > 0.0 or t >= nl):
                    break
                seeds = s + 1
                best, mate, bound = _scan_leaf(
                    xt,
                    i,
                    ui,
                    fi,
                    xs,
                    ws,
                    ws2,
                    us,
                    fs,
                    ids,
                    lstart[t],
                    lend[t],
                    r2,
                    radius,
                    heard,
                    use_heard,
                    best,
                    mate,
                    bound,
                    dbuf,
                )
            if nd == 3:
                a0 = xt[0, i]
                a1 = xt[1, i]
                a2 = xt[2, i]
                for t in range(nl):
                    g0 = _gap(lo[0, t], hi[0, t], a0)
                    g1 = _gap(lo[1, t], hi[1, t], a1)
                    g2 = _gap(lo[2, t], hi[2, t], a2)
                    d2[t] = g0 * g0 + g1 * g1 + g2 * g2
            else:
                for t in range(nl):
                    d2[t] = 0.0
                for c in range(nd):
                    a = xt[c, i]
                    for t in range(nl):
                        g = _gap(lo[c, t], hi[c, t], a)
                        d2[t] += g * g
            for t in range(nl):
                dt = d2[t] if d2[t] > min2 else min2
                ok[t] = (
                    (tu[t] > ui)
                    & (tf[t] > fi)
                    & (d2[t] <= r2)
                    & ((bound == 0.0) | ((tw[t] > 0.0) & (tw2[t] >= bound * dt)))
                )
            for s in range(seeds):
                ok[l0 ^ s] = 0
            m = 0
            for e in range(ok_words.shape[0]):
                if ok_words[e] != 0:
                    for t in range(8 * e, 8 * e + 8):
                        cand[m] = t
                        m += ok[t]
            ordered = bound > 0.0
            if ordered:  # the largest bound w^2 / d^2 first, so the best is found early
                for e in range(m):
                    t = cand[e]
                    key[t] = tw2[t] / max(d2[t], min2)
                for e in range(1, m):
                    v = cand[e]
                    q = e - 1
                    while q >= 0 and key[cand[q]] < key[v]:
                        cand[q + 1] = cand[q]
                        q -= 1
                    cand[q + 1] = v
            for e in range(m):
                t = cand[e]
                if bound > 0.0:
                    if ordered and key[t] < bound * (1.0 - 1e-12):
                        break  # this leaf and every later one: certainly below
                    if tw[t] <= 0.0 or tw2[t] < bound * max(d2[t], min2):
                        continue
                best, mate, bound = _scan_leaf(
                    xt,
                    i,
                    ui,
                    fi,
                    xs,
                    ws,
                    ws2,
                    us,
                    fs,
                    ids,
                    lstart[t],
                    lend[t],
                    r2,
                    radius,
                    heard,
                    use_heard,
                    best,
                    mate,
                    bound,
                    dbuf,
                )
            out[i] = mate if mate >= 0 else i


def _csr_from_pairs(pairs, n, indptr, indices):
    """Both directions of the (P, 2) pairs as per-row neighbour lists, each sorted by index."""
    for r in range(n + 1):
        indptr[r] = 0
    for p in range(pairs.shape[0]):
        indptr[pairs[p, 0] + 1] += 1
        indptr[pairs[p, 1] + 1] += 1
    for r in range(n):
        indptr[r + 1] += indptr[r]
    fill = indptr[:n].copy()
    for p in range(pairs.shape[0]):
        a = pairs[p, 0]
        b = pairs[p, 1]
        indices[fill[a]] = b
        fill[a] += 1
        indices[fill[b]] = a
        fill[b] += 1
    for r in _prange(n):
        lo = indptr[r]
        hi = indptr[r + 1]
        if hi - lo > 48:
            indices[lo:hi].sort()
            continue
        for e in range(lo + 1, hi):  # insertion sort: the lists are short
            v = indices[e]
            q = e - 1
            while q >= lo and indices[q] > v:
                indices[q + 1] = indices[q]
                q -= 1
            indices[q + 1] = v


def _normalisers_sparse(xt, indptr, indices, radius, block, inv, s):
    """``inv[e] = 1 / d`` of every list entry (0 beyond ``radius``) and ``s[j] = S_j``, summed as
    the dense kernel does: in index order within each block of ``block`` indices, then block after
    block (a block with no neighbour adds 0, which changes nothing)."""
    n = xt.shape[1]
    for j in _prange(n):
        total = 0.0
        part = 0.0
        current = -1
        for e in range(indptr[j], indptr[j + 1]):
            k = indices[e]
            if k // block != current:
                total += part
                part = 0.0
                current = k // block
            v = _inverse_distance(xt, j, k, radius)
            inv[e] = v
            part += v
        s[j] = total + part


def _choose_sparse(indptr, indices, inv, uv, f, w, heard, out):
    """Row i's l-mate among its listed neighbours within range: the largest ``inv * w``, lower index on ties."""
    n = uv.shape[0]
    use_heard = heard.shape[0] > 1
    for i in _prange(n):
        best = 0.0
        mate = -1
        for e in range(indptr[i], indptr[i + 1]):
            k = indices[e]
            if not (uv[k] > uv[i] and f[k] > f[i] and inv[e] > 0.0):
                continue
            if use_heard and not heard[i, k]:
                continue
            score = inv[e] * w[k]
            if mate < 0 or score > best or (score == best and k < mate):
                best = score
                mate = k
        out[i] = mate if mate >= 0 else i


_HELPERS = (
    "_inverse_distance",
    "_inverse3",
    "_four_rows3",
    "_tile_diagonal",
    "_tile_offdiagonal_any",
    "_tile_offdiagonal",
    "_select_nth",
    "_gap",
    "_flag_leaf",
    "_build_tree",
    "_summarise_leaves",
    "_scan_leaf",
)
_PARALLEL = (
    "_normalisers_dense",
    "_choose_leaves",
    "_csr_from_pairs",
    "_normalisers_sparse",
    "_choose_sparse",
)
_INLINE = ("_flag_leaf", "_scan_leaf")  # inlined in numba's IR: their short loops vectorise better
_COMPILE_LOCK = threading.Lock()
_COMPILED = False
_SERIAL = {}  # name -> the same kernel compiled without threads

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


def _renamed(fn, name: str):
    """``fn`` under another name. numba's disk cache keys a kernel by its name and line, not by
    ``parallel=``: without this the serial and the threaded twin load each other's machine code
    (whichever was saved last), so N < SERIAL_BELOW ran threaded, or every N ran on one thread."""
    import types

    copy = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = name
    return copy


def _compile() -> None:
    """Turn the kernels above into numba functions (once; cached on disk by numba)."""
    global _COMPILED
    with _COMPILE_LOCK:
        if _COMPILED:
            return
        import numba

        g = globals()
        g["_prange"] = numba.prange
        for name in _HELPERS:
            inline = "always" if name in _INLINE else "never"
            g[name] = numba.njit(cache=True, fastmath=False, inline=inline)(g[name])
        for name in _PARALLEL:
            _SERIAL[name] = numba.njit(cache=True, fastmath=False)(_renamed(g[name], name + "_serial"))
            g[name] = numba.njit(cache=True, parallel=True, fastmath=False)(g[name])
        _COMPILED = True


def _run(name: str, n: int, *args) -> None:
    """Kernel ``name`` on all cores with dynamic scheduling, or on this thread when N is small."""
    if n < SERIAL_BELOW:
        _SERIAL[name](*args)
        return
    import numba

    previous = numba.set_parallel_chunksize(_PARALLEL_CHUNK[name])
    try:
        globals()[name](*args)
    finally:
        numba.set_parallel_chunksize(previous)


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
    _compile()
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
    _build_tree(xt, depth, perm, start, end)  # serial: about 2 ms at N = 10 000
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
    _summarise_leaves(xs, ws, us, fs, lstart, lend, lo, hi, top)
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
