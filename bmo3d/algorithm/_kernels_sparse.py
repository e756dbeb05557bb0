"""With a radio range and few neighbours: CSR neighbour lists, their S_j and the l-mate choice, O(N k)
(the same bits as the dense kernel; see :mod:`bmo3d.algorithm.bmo`)."""

from __future__ import annotations

from numba import prange

from bmo3d.algorithm._kernels_dense import inverse_distance
from bmo3d.core.jit import twins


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
    for r in prange(n):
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
    for j in prange(n):
        total = 0.0
        part = 0.0
        current = -1
        for e in range(indptr[j], indptr[j + 1]):
            k = indices[e]
            if k // block != current:
                total += part
                part = 0.0
                current = k // block
            v = inverse_distance(xt, j, k, radius)
            inv[e] = v
            part += v
        s[j] = total + part


def _choose_sparse(indptr, indices, inv, uv, f, w, heard, out):
    """Row i's l-mate among its listed neighbours within range: the largest ``inv * w``, lower index on ties."""
    n = uv.shape[0]
    use_heard = heard.shape[0] > 1
    for i in prange(n):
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


#: name -> (threaded, serial): each parallel kernel and its single-thread twin (see :func:`bmo3d.core.jit.twins`)
TWINS = {
    "_csr_from_pairs": twins(_csr_from_pairs),
    "_normalisers_sparse": twins(_normalisers_sparse),
    "_choose_sparse": twins(_choose_sparse),
}
