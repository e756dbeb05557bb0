"""S_j, globally or with a dense radius test: tiles of SUM_BLOCK x SUM_BLOCK pairs that compute each 1/d
once and yield the block sums of their rows and columns (see :mod:`bmo3d.algorithm.bmo`)."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from bmo3d.core.jit import kernel, twins
from bmo3d.core.spaces import MIN_DISTANCE


@kernel
def inverse_distance(xt, j, k, radius):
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


@kernel
def _tile_diagonal(xt, j0, j1, radius, acc):
    """``acc[j - j0]``: the sum over k in [j0, j1), k != j, in index order; each pair computed once."""
    for q in range(j1 - j0):
        acc[q] = 0.0
    for j in range(j0, j1):
        total = acc[j - j0]  # already holds every k < j of the block (added while row k ran)
        for k in range(j + 1, j1):
            v = inverse_distance(xt, j, k, radius)
            total += v
            acc[k - j0] += v
        acc[j - j0] = total


@kernel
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
            v = inverse_distance(xt, r, k0 + q, radius) if r != k0 + q else 0.0
            cols[q] += v
            total += v
        rows[r - j0] = total


@kernel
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


@kernel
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


@kernel
def _inverse3(t0, t1, t2, radius):
    """:func:`inverse_distance` from the three coordinate differences."""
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
    for t in prange(tile_rows.shape[0]):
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
    for j in prange(n):
        total = 0.0
        for b in range(partial.shape[1]):
            total += partial[j, b]
        s[j] = total


#: name -> (threaded, serial): each parallel kernel and its single-thread twin (see :func:`bmo3d.core.jit.twins`)
TWINS = {
    "_normalisers_dense": twins(_normalisers_dense),
}
