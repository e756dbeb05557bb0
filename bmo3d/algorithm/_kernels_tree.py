"""The l-mate choice on a balanced k-d tree: leaves with their boxes and best w, UV and fitness; a row
scans only the leaves that may hold a better candidate (see :mod:`bmo3d.algorithm.bmo`)."""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from bmo3d.core.jit import kernel, twins
from bmo3d.core.spaces import MIN_DISTANCE


@kernel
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


@kernel
def build_tree(xt, depth, perm, start, end):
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


@kernel
def summarise_leaves(xs, ws, us, fs, lstart, lend, lo, hi, top):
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


@kernel
def _gap(lo, hi, a):
    """How far ``a`` lies outside ``[lo, hi]`` (conditional expressions, not max: they vectorise)."""
    g = lo - a if lo - a > a - hi else a - hi
    return g if g > 0.0 else 0.0


@kernel(inline="always")  # inlined in numba's IR: its short loop vectorises better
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


@kernel(inline="always")  # inlined in numba's IR: its short loop vectorises better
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
    for task in prange((n + rows - 1) // rows):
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


#: name -> (threaded, serial): each parallel kernel and its single-thread twin (see :func:`bmo3d.core.jit.twins`)
TWINS = {
    "_choose_leaves": twins(_choose_leaves),
}
