"""The safety layer's compiled kernels (numba, compiled on first use and cached on disk).

- ``near_pairs``: every pair closer than a distance, from a cell list over x, y (cells at least that
  wide, so only robots in neighbouring cells are compared): O(N) for a swarm of bounded density, in
  the same lexicographic order as a loop over all pairs; ``nearest``: the smallest centre distance,
  the cells widened until they hold the nearest pair.
- ``screen``: the fast path. Every fence face and every pair that could break its constraint (the
  pairs closer than the reach of the fastest velocity) checked against the nominal velocities, and the
  smallest centre distance (the cell list widened until it holds the nearest pair); robots that
  nothing puts at risk keep their nominal velocity exactly.
- ``close_pairs`` and ``rows``: the constraint rows ``a_i . u_i + a_j . u_j <= b`` of the pairs that
  can break within a period (``j = -1`` for a row of one robot: a fence face, or a partner that is not
  commanded and only drifts), written once here for every caller.
- ``grow_solve``: the exact QP on the rows that matter. It starts from the rows the nominal
  velocities violate and grows that working set with every row the answer still violates (a
  relaxation's optimum that is feasible is the optimum, so this is exact); each round splits the
  working rows into the connected components of the robots they couple (union-find) and solves each
  ``min 1/2 ||x - t||^2 s.t. G x <= h`` through its dual, a non-negative quadratic program solved by an
  active-set method (Lawson-Hanson's, for a quadratic, with Goldfarb-Idnani's pure dual step when a
  new row depends on the active ones) that ends with the exact active set; per-axis speed bounds join
  as rows only when the answer breaks them. A component with no solution (an unsafe state with no way
  out) stops: ``u = 0``. A component too large or not settled is reported, and :mod:`bmo3d.safety.layer`
  solves the whole problem with its general solvers.
"""

from __future__ import annotations

import threading
from types import SimpleNamespace

import numpy as np

TOL = 1e-9  # constraint slack treated as satisfied (m^2/s or m/s)
MAX_ROWS = 400  # a component with more working rows than this goes to the general solvers
_KERNELS = None
_KERNELS_LOCK = threading.Lock()  # a simulator thread and the bridge may ask at once


_NAMES = ("residual", "root", "cholesky_solve", "dual_qp", "solve_component", "grow_solve", "fence_rows")
_NAMES += ("grid", "near_pairs", "scan", "nearest", "screen", "close_pairs", "rows")


def kernels() -> SimpleNamespace:
    """The compiled ``near_pairs``, ``nearest``, ``screen``, ``close_pairs``, ``rows`` and ``grow_solve`` (functions
    turned into numba functions once, so that numba's disk cache finds them in the next process)."""
    global _KERNELS
    if _KERNELS is not None:  # every control step asks: no lock once compiled
        return _KERNELS
    with _KERNELS_LOCK:
        if _KERNELS is None:
            import numba

            g = globals()
            for name in _NAMES:
                g[name] = numba.njit(cache=True, fastmath=False)(g[name])
            public = ("near_pairs", "nearest", "screen", "close_pairs", "rows", "grow_solve")
            _KERNELS = SimpleNamespace(**{name: g[name] for name in public})
    return _KERNELS


_LAST_CONSTS: list = [None, None, 0, ()]  # the last (cfg, fence, dims) and its constants


def fence_consts(cfg, fence, dims: int) -> tuple:
    """The constants the kernels take after the arrays: radius^2, rates, speed bounds and the
    fence's faces (``kind`` 0 none, 1 box, 2 cylinder; a cylinder's radius shortened by the
    tangential excursion over one period, ``v_max sqrt(dims) dt``, so its chord stays inside).

    ``cfg`` and ``fence`` are frozen, so the last call's answer is kept for the same objects (a
    world asks every control period with the same two)."""
    last = _LAST_CONSTS
    if last[0] is cfg and last[1] is fence and last[2] == dims:
        return last[3]
    consts = _fence_consts(cfg, fence, dims)
    last[:] = [cfg, fence, dims, consts]
    return consts


def _fence_consts(cfg, fence, dims: int) -> tuple:
    inf = np.inf
    if fence is None:
        kind, lo, hi, center, r_eff, floor, ceiling = 0, np.full(2, -inf), np.full(2, inf), np.zeros(2), inf, -inf, inf
    else:
        excursion = cfg.v_max * np.sqrt(dims) * cfg.dt
        kind = 1 if fence.shape == "box" else 2
        lo, hi = np.asarray(fence.lo, dtype=float), np.asarray(fence.hi, dtype=float)
        center = np.asarray(fence.center, dtype=float)
        r_eff = float(np.sqrt(max(fence.radius**2 - excursion**2, 0.0)))
        floor, ceiling = float(fence.floor), float(fence.ceiling)
    return (cfg.radius**2, cfg.gamma, cfg.fence_rate, float(cfg.v_max), cfg.rest_speed**2) + (
        kind,
        lo,
        hi,
        center,
        r_eff,
        floor,
        ceiling,
    )


def residual(ri, rj, ai, aj, b, u, k):
    s = -b[k]
    for q in range(ai.shape[1]):
        s += ai[k, q] * u[ri[k], q]
        if rj[k] >= 0:
            s += aj[k, q] * u[rj[k], q]
    return s


def root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


def cholesky_solve(Q, c):
    """Q z = c for a symmetric positive definite Q; ok False when Q is not (dependent rows)."""
    m = Q.shape[0]
    L = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            s = Q[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 1e-12 * max(1.0, Q[i, i]):
                    return c, False
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(m)
    for i in range(m):
        s = c[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    z = np.empty(m)
    for i in range(m - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, m):
            s -= L[k, i] * z[k]
        z[i] = s / L[i, i]
    return z, True


def dual_qp(G, h, t):
    """min 1/2 ||x - t||^2 s.t. G x <= h through its dual (non-negative QP, active set) ->
    (x, status): 0 solved, 1 infeasible (the dual is unbounded), 2 not settled (let others solve it)."""
    m = G.shape[0]
    Q = G @ G.T
    c = G @ t - h
    lam = np.zeros(m)
    passive = np.zeros(m, dtype=np.bool_)
    scale = 1.0
    for k in range(m):
        scale = max(scale, abs(c[k]))
    for _outer in range(4 * m + 8):
        w = c - Q @ lam
        pick, best = -1, 1e-13 * scale
        for k in range(m):
            if not passive[k] and w[k] > best:
                pick, best = k, w[k]
        if pick < 0:
            return t - G.T @ lam, 0
        passive[pick] = True
        for _inner in range(4 * m + 8):
            idx = np.flatnonzero(passive)
            z, ok = cholesky_solve(Q[idx][:, idx], c[idx])
            if not ok:  # the new row is a combination of the others: a pure dual step (Goldfarb-Idnani's)
                others = idx[idx != pick]
                r, ok = cholesky_solve(Q[others][:, others], Q[others, pick])
                if not ok:
                    return t, 2
                step, block = np.inf, -1
                for q in range(len(others)):
                    if r[q] > 1e-12 and lam[others[q]] / r[q] < step:
                        step, block = lam[others[q]] / r[q], others[q]
                if block < 0:
                    return t, 1
                for q in range(len(others)):
                    lam[others[q]] = max(lam[others[q]] - step * r[q], 0.0)
                lam[pick] += step
                lam[block] = 0.0
                passive[block] = False
                continue
            if np.all(z > 0):
                lam[:] = 0.0
                lam[idx] = z
                break
            alpha = 1.0
            for q in range(len(idx)):
                if z[q] <= 0:
                    alpha = min(alpha, lam[idx[q]] / (lam[idx[q]] - z[q]))
            for q in range(len(idx)):
                lam[idx[q]] += alpha * (z[q] - lam[idx[q]])
                if lam[idx[q]] <= 1e-15 * scale:
                    lam[idx[q]] = 0.0
                    passive[idx[q]] = False
        else:
            return t, 2
    return t, 2


def solve_component(robots, rows, ri, rj, ai, aj, b, u0, v_max, slot):
    """The component's exact QP over its robots' stacked velocities, speed bounds as needed ->
    (x, status) as :func:`dual_qp`'s."""
    d = ai.shape[1]
    nv = len(robots) * d
    for q in range(len(robots)):
        slot[robots[q]] = q
    m = len(rows)
    G = np.zeros((m + nv, nv))
    h = np.zeros(m + nv)
    for q in range(m):
        k = rows[q]
        for p in range(d):
            G[q, slot[ri[k]] * d + p] += ai[k, p]
            if rj[k] >= 0:
                G[q, slot[rj[k]] * d + p] += aj[k, p]
        # solve slightly inside, so the answer satisfies the real bound
        h[q] = b[k] - (1e-9 + 1e-7 * abs(b[k]))
    t = np.empty(nv)
    for q in range(len(robots)):
        for p in range(d):
            t[q * d + p] = u0[robots[q], p]
    used = m
    bound = np.zeros(nv, dtype=np.int64)  # 0 free, +1 / -1 bounded above / below
    for _ in range(nv + 1):
        x, status = dual_qp(G[:used], h[:used], t)
        if status != 0:
            return x, status
        grew = False
        for v in range(nv):
            if bound[v] == 0 and abs(x[v]) > v_max * (1 + 1e-12):
                bound[v] = 1 if x[v] > 0 else -1
                G[used, v] = float(bound[v])
                h[used] = v_max
                used += 1
                grew = True
        if not grew:
            return np.minimum(np.maximum(x, -v_max), v_max), 0
    return t, 2


def grow_solve(ri, rj, ai, aj, b, u0, v_max):
    m, d = ai.shape
    n = u0.shape[0]
    working = np.zeros(m, dtype=np.bool_)
    for k in range(m):
        working[k] = residual(ri, rj, ai, aj, b, u0, k) > TOL
    parent = np.empty(n, dtype=np.int64)
    slot = np.full(n, -1, dtype=np.int64)
    u = u0.copy()
    for _round in range(m + 1):
        for a in range(n):
            parent[a] = a
        for k in range(m):
            if working[k] and rj[k] >= 0:
                ra, rb = root(parent, ri[k]), root(parent, rj[k])
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
        label = np.empty(n, dtype=np.int64)
        for a in range(n):
            label[a] = root(parent, a)
        wrows = np.flatnonzero(working)
        wlab = label[ri[wrows]]
        order = np.argsort(wlab, kind="mergesort")
        u = u0.copy()
        start = 0
        while start < len(order):
            stop = start
            while stop < len(order) and wlab[order[stop]] == wlab[order[start]]:
                stop += 1
            rows = wrows[order[start:stop]]
            if len(rows) > MAX_ROWS:
                return u, False
            members = np.zeros(n, dtype=np.bool_)
            for k in rows:
                members[ri[k]] = True
                if rj[k] >= 0:
                    members[rj[k]] = True
            robots = np.flatnonzero(members)
            x, status = solve_component(robots, rows, ri, rj, ai, aj, b, u0, v_max, slot)
            if status == 2:
                return u, False
            if status == 1:  # an unsafe state with no way out: the component stops (u = 0)
                for q in range(len(robots)):
                    for p in range(d):
                        u[robots[q], p] = 0.0
                start = stop
                continue
            for q in range(len(robots)):
                for p in range(d):
                    u[robots[q], p] = x[q * d + p]
            for k in rows:
                if residual(ri, rj, ai, aj, b, u, k) > 1e-6:
                    return u, False
            start = stop
        grew = False
        for k in range(m):
            if not working[k] and residual(ri, rj, ai, aj, b, u, k) > 1e-6:
                working[k] = True
                grew = True
        if not grew:
            return u, True
    return u, False


def fence_rows(pos, i, gf, kind, lo, hi, center, r_eff, floor, ceiling, out_a, out_b):
    """The fence faces of robot ``i`` at ``pos[i]``: rows ``n . u <= gf * slack`` written to ``out``."""
    d = pos.shape[1]
    m = 0
    if kind == 2:
        qx, qy = pos[i, 0] - center[0], pos[i, 1] - center[1]
        rad = np.sqrt(qx * qx + qy * qy)
        nx, ny = (qx / rad, qy / rad) if rad > 1e-12 else (1.0, 0.0)
        out_a[m, :] = 0.0
        out_a[m, 0], out_a[m, 1] = nx, ny
        out_b[m] = gf * (r_eff - rad)
        m += 1
    if kind == 1:
        for k in range(2):
            if np.isfinite(lo[k]):
                out_a[m, :] = 0.0
                out_a[m, k] = -1.0
                out_b[m] = gf * (pos[i, k] - lo[k])
                m += 1
            if np.isfinite(hi[k]):
                out_a[m, :] = 0.0
                out_a[m, k] = 1.0
                out_b[m] = gf * (hi[k] - pos[i, k])
                m += 1
    if d == 3 and kind > 0:
        if np.isfinite(floor):
            out_a[m, :] = 0.0
            out_a[m, 2] = -1.0
            out_b[m] = gf * (pos[i, 2] - floor)
            m += 1
        if np.isfinite(ceiling):
            out_a[m, :] = 0.0
            out_a[m, 2] = 1.0
            out_b[m] = gf * (ceiling - pos[i, 2])
            m += 1
    return m


def grid(pos, h):
    """A cell list over x, y (x alone in 1-D) with square cells wider than ``h`` (widened so there are at most about
    4 N + 64): ``(cx, cy)`` (N,) each robot's cell, ``start`` (cells + 1,) and ``order`` (N,) the robots
    of cell ``c = cx * ny + cy`` as ``order[start[c]:start[c + 1]]``, and ``ny``. A robot with a
    coordinate that is not finite goes to cell (0, 0) (its distances are not finite either)."""
    n, d = pos.shape
    lo0, lo1, hi0, hi1 = np.inf, np.inf, -np.inf, -np.inf
    for i in range(n):
        x, y = pos[i, 0], pos[i, 1] if d > 1 else 0.0
        if np.isfinite(x) and np.isfinite(y):
            lo0, hi0, lo1, hi1 = min(lo0, x), max(hi0, x), min(lo1, y), max(hi1, y)
    if lo0 > hi0:
        lo0 = hi0 = lo1 = hi1 = 0.0
    s0, s1 = hi0 - lo0, hi1 - lo1
    cap = 4.0 * n + 64.0
    # the margin keeps robots closer than h in neighbouring cells despite rounding
    w = max(h * (1.0 + 1e-9), max(s0, s1) / cap, 1e-300)
    nx = ny = 1
    if w < np.inf:
        while (s0 / w + 1.0) * (s1 / w + 1.0) > cap:
            w *= 2.0
        nx, ny = int(s0 / w) + 1, int(s1 / w) + 1
    cx, cy = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        x, y = pos[i, 0], pos[i, 1] if d > 1 else 0.0
        if nx * ny > 1 and np.isfinite(x) and np.isfinite(y):
            cx[i], cy[i] = min(int((x - lo0) / w), nx - 1), min(int((y - lo1) / w), ny - 1)
        start[cx[i] * ny + cy[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = cx[i] * ny + cy[i]
        order[fill[c]] = i
        fill[c] += 1
    return cx, cy, start, order, ny


def near_pairs(pos, h):
    """(P, 2) every pair ``i < j`` with centre distance below ``h``, sorted by ``i`` then ``j`` (the
    order of a loop over all pairs)."""
    n, d = pos.shape
    cx, cy, start, order, ny = grid(pos, h)
    nx = (len(start) - 1) // ny
    out = np.empty((max(n, 16), 2), dtype=np.int64)
    m = 0
    h2 = h * h
    for i in range(n):
        first = m
        for ax in range(max(cx[i] - 1, 0), min(cx[i] + 2, nx)):
            for ay in range(max(cy[i] - 1, 0), min(cy[i] + 2, ny)):
                c = ax * ny + ay
                for q in range(start[c], start[c + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    d2 = 0.0
                    for k in range(d):
                        rk = pos[i, k] - pos[j, k]
                        d2 += rk * rk
                    if d2 < h2:
                        if m == out.shape[0]:
                            grown = np.empty((2 * m, 2), dtype=np.int64)
                            grown[:m] = out
                            out = grown
                        out[m, 0], out[m, 1] = i, j
                        m += 1
        for a in range(first + 1, m):  # the partners of i in increasing order (insertion sort: few)
            j = out[a, 1]
            b = a
            while b > first and out[b - 1, 1] > j:
                out[b, 1] = out[b - 1, 1]
                b -= 1
            out[b, 1] = j
    return out[:m]


def scan(pos, h, u, moving, r2, gamma):
    """``(bad, best)`` over the pairs of neighbouring cells of a cell list wider than ``h`` (each pair
    once, every pair closer than ``h`` among them): whether one with a moving robot breaks its row
    under the velocities ``u``, and the smallest squared centre distance seen (exact if below h^2)."""
    n, d = pos.shape
    cx, cy, start, order, ny = grid(pos, h)
    nx = (len(start) - 1) // ny
    ps, pu, pm = np.empty((n, d)), np.empty((n, d)), np.empty(n, dtype=np.bool_)  # in cell order
    for q in range(n):
        o = order[q]
        pm[q] = moving[o]
        for k in range(d):
            ps[q, k], pu[q, k] = pos[o, k], u[o, k]
    bad, best = False, np.inf
    for ax in range(nx):
        for ay in range(ny):
            c = ax * ny + ay
            for s in range(5):  # the cell itself and four neighbours: each pair of cells once
                bx, by = ax + (0, 0, 1, 1, 1)[s], ay + (0, 1, -1, 0, 1)[s]
                if bx >= nx or by < 0 or by >= ny:
                    continue
                c2 = bx * ny + by
                for q in range(start[c], start[c + 1]):
                    for q2 in range(q + 1 if s == 0 else start[c2], start[c2 + 1]):
                        d2 = 0.0
                        rdu = 0.0
                        for k in range(d):
                            rk = ps[q, k] - ps[q2, k]
                            d2 += rk * rk
                            rdu += rk * (pu[q, k] - pu[q2, k])
                        best = min(best, d2)
                        if (pm[q] or pm[q2]) and -2.0 * rdu - gamma * (d2 - r2) > TOL:
                            bad = True
    return bad, best


def nearest(pos, h):
    """The smallest squared centre distance between two robots (``inf`` with fewer than two): the
    pairs closer than ``h``, the cells widened until they hold the nearest pair (or every pair)."""
    n, d = pos.shape
    span2 = 0.0
    for k in range(d):
        lo_k, hi_k = np.inf, -np.inf
        for i in range(n):
            if np.isfinite(pos[i, k]):
                lo_k, hi_k = min(lo_k, pos[i, k]), max(hi_k, pos[i, k])
        if lo_k <= hi_k:
            span2 += (hi_k - lo_k) ** 2
    h = max(h, 1e-9)
    still, zero = np.zeros(n, dtype=np.bool_), np.zeros((n, d))
    best = np.inf
    while n >= 2:
        best = min(best, scan(pos, h, zero, still, 0.0, 1.0)[1])
        if best < h * h or h * h > 2.0 * span2 or not h < 1e150:
            break
        h *= 2.0
    return best


def screen(pos, v, drift, active, r2, gamma, gf, v_max, rest2, kind, lo, hi, center, r_eff, floor, ceiling):
    """``(any row broken, smallest centre distance, u0, moving)``: ``u0`` is the nominal velocity
    of the robots that are active and not at rest (``moving``), and the others' drift."""
    n, d = pos.shape
    u = drift.copy()
    moving = np.zeros(n, dtype=np.bool_)
    bad = False
    fa, fb = np.zeros((6, d)), np.zeros(6)
    fastest = 0.0
    for i in range(n):
        s2 = 0.0
        for k in range(d):
            s2 += v[i, k] * v[i, k]
        moving[i] = active[i] and s2 >= rest2
        if moving[i]:
            for k in range(d):
                u[i, k] = v[i, k]
            if kind > 0 and not bad:  # (the call alone costs ~10x the rest of this loop)
                for f in range(fence_rows(pos, i, gf, kind, lo, hi, center, r_eff, floor, ceiling, fa, fb)):
                    lhs = 0.0
                    for k in range(d):
                        lhs += fa[f, k] * u[i, k]
                    if lhs - fb[f] > TOL:
                        bad = True
        s2 = 0.0
        for k in range(d):
            s2 += u[i, k] * u[i, k]
        fastest = max(fastest, np.sqrt(s2))
    # a pair breaks its row only if gamma (d^2 - R^2) < 2 d |u_i - u_j| <= 4 d fastest: closer than h
    h = (2.0 * fastest + np.sqrt(4.0 * fastest * fastest + gamma * gamma * r2)) / gamma * (1 + 1e-9) + 1e-9
    pair_bad, best = scan(pos, h, u, moving, r2, gamma)
    bad = bad or pair_bad
    if not best < h * h:  # no pair closer than h: the nearest pair is farther out
        best = nearest(pos, 2.0 * h)
    return bad, np.sqrt(best), u, moving


def close_pairs(pos, moving, reach):
    """(P, 2) the pairs closer than ``reach`` with at least one moving robot, sorted."""
    pairs = near_pairs(pos, reach)
    keep = np.zeros(len(pairs), dtype=np.bool_)
    for q in range(len(pairs)):
        keep[q] = moving[pairs[q, 0]] or moving[pairs[q, 1]]
    return pairs[keep]


def rows(pos, pairs, moving, drift, r2, gamma, gf, v_max, rest2, kind, lo, hi, center, r_eff, floor, ceiling):
    """Every constraint row ``(i, j, a_i, a_j, b)``: pairs between moving robots, pairs with a robot
    that only drifts (its partner alone keeps clear of it), and the fence faces of moving robots."""
    n, d = pos.shape
    cap = len(pairs) + 6 * n
    ri, rj = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    ai, aj, b = np.zeros((cap, d)), np.zeros((cap, d)), np.empty(cap)
    m = 0
    for q in range(len(pairs)):
        i, j = pairs[q, 0], pairs[q, 1]
        if not (moving[i] or moving[j]):
            continue
        if not moving[i]:  # keep the moving robot first
            i, j = j, i
        d2 = 0.0
        for k in range(d):
            ai[m, k] = -2.0 * (pos[i, k] - pos[j, k])
            d2 += (pos[i, k] - pos[j, k]) ** 2
        if d2 < 1e-18:  # coincident: a tiny difference along a direction fixed by the indices
            ang = 2.399963 * (min(i, j) + 1)
            sign = 1.0 if i < j else -1.0
            ai[m, :] = 0.0
            ai[m, 0], ai[m, 1] = -2e-6 * sign * np.cos(ang), -2e-6 * sign * np.sin(ang)
        b[m] = gamma * (d2 - r2)
        ri[m] = i
        if moving[j]:
            rj[m] = j
            for k in range(d):
                aj[m, k] = -ai[m, k]
        else:  # a_i . u_i - a_i . drift_j <= b: the partner's drift moves to the right-hand side
            rj[m] = -1
            for k in range(d):
                b[m] += ai[m, k] * drift[j, k]
        m += 1
    fa, fb = np.zeros((6, d)), np.zeros(6)
    for i in range(n):
        if moving[i]:
            for f in range(fence_rows(pos, i, gf, kind, lo, hi, center, r_eff, floor, ceiling, fa, fb)):
                ri[m], rj[m] = i, -1
                ai[m, :] = fa[f]
                b[m] = fb[f]
                m += 1
    return ri[:m], rj[:m], ai[:m], aj[:m], b[:m]
