"""The safety layer's exact QP (compiled): :func:`grow_solve`.

It starts from the rows the nominal velocities violate and grows that working set with every row the
answer still violates (a relaxation's optimum that is feasible is the optimum, so this is exact). The
working rows split into the connected components of the robots they couple (a union-find kept across
rounds); a round solves again only the components that gained rows (the others' answers would be the
same bits) and checks only the rows of the robots it solved, so a call costs O(rows + robots) however
many small components a large swarm splits into. A component is solved as ``min 1/2 ||x - t||^2 s.t.
G x <= h`` through its dual, a non-negative quadratic program solved by an active-set method
(Lawson-Hanson's, for a quadratic, with Goldfarb-Idnani's pure dual step when a new row depends on the
active ones) that ends with the exact active set; per-axis speed bounds join as rows only when the
answer breaks them. A component with no solution (an unsafe state with no way out) stops: ``u = 0``.
A component too large or not settled is reported, and :mod:`bmo3d.safety.layer` solves the whole
problem with its general solvers.
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.jit import kernel

TOL = 1e-9  # constraint slack treated as satisfied (m^2/s or m/s)
MAX_ROWS = 400  # a component with more working rows than this goes to the general solvers


@kernel
def residual(ri, rj, ai, aj, b, u, k):
    s = -b[k]
    for q in range(ai.shape[1]):
        s += ai[k, q] * u[ri[k], q]
        if rj[k] >= 0:
            s += aj[k, q] * u[rj[k], q]
    return s


@kernel
def root(parent, a):
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@kernel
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


@kernel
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


@kernel
def solve_component(robots, rows, ri, rj, ai, aj, b, u0, box, slot):
    """The component's exact QP over its robots' stacked velocities, speed bounds (``box`` (D,), one
    per axis) as needed -> (x, status) as :func:`dual_qp`'s."""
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
            v_max = box[v % d]
            if bound[v] == 0 and abs(x[v]) > v_max * (1 + 1e-12):
                bound[v] = 1 if x[v] > 0 else -1
                G[used, v] = float(bound[v])
                h[used] = v_max
                used += 1
                grew = True
        if not grew:
            for v in range(nv):
                x[v] = min(max(x[v], -box[v % d]), box[v % d])
            return x, 0
    return t, 2


@kernel
def _rows_of(ri, rj, n):
    """(start, rows): CSR lists of every robot's rows (ascending)."""
    m = len(ri)
    count = np.zeros(n + 1, dtype=np.int64)
    for k in range(m):
        count[ri[k] + 1] += 1
        if rj[k] >= 0:
            count[rj[k] + 1] += 1
    for a in range(n):
        count[a + 1] += count[a]
    fill = count[:-1].copy()
    rows = np.empty(count[n], dtype=np.int64)
    for k in range(m):
        rows[fill[ri[k]]] = k
        fill[ri[k]] += 1
        if rj[k] >= 0:
            rows[fill[rj[k]]] = k
            fill[rj[k]] += 1
    return count, rows


@kernel
def grow_solve(ri, rj, ai, aj, b, u0, box):
    """The exact QP of rows ``ai . u_i + aj . u_j <= b`` near ``u0`` -> ``(u, settled)``; not settled:
    let the general solvers decide. Linear in the robots and rows: after the first round only the
    components that gained rows are solved again (the others' answers are the same bits), and only
    the rows of the robots they moved are checked."""
    m, d = ai.shape
    n = u0.shape[0]
    working = np.zeros(m, dtype=np.bool_)
    fresh = np.empty(m, dtype=np.int64)  # the rows that joined the working set this round
    nf = 0
    for k in range(m):
        if residual(ri, rj, ai, aj, b, u0, k) > TOL:
            working[k] = True
            fresh[nf] = k
            nf += 1
    parent = np.arange(n)
    head = np.full(n, -1, dtype=np.int64)  # each component's working rows: a linked list at its root
    tail = np.full(n, -1, dtype=np.int64)
    after = np.full(m, -1, dtype=np.int64)
    size = np.zeros(n, dtype=np.int64)
    slot = np.full(n, -1, dtype=np.int64)
    dirty = np.zeros(n, dtype=np.bool_)
    roots = np.empty(max(m, 1), dtype=np.int64)
    moved = np.empty(n, dtype=np.int64)
    start, by_robot = _rows_of(ri, rj, n)
    u = u0.copy()
    if nf == 0:
        return u, True
    for _round in range(m + 1):
        nr = 0
        for f in range(nf):
            k = fresh[f]
            ra = root(parent, ri[k])
            if rj[k] >= 0:
                rb = root(parent, rj[k])
                if ra != rb:  # the larger root joins the smaller, its rows appended
                    lo, hi = min(ra, rb), max(ra, rb)
                    parent[hi] = lo
                    if head[hi] >= 0:
                        if head[lo] >= 0:
                            after[tail[lo]] = head[hi]
                        else:
                            head[lo] = head[hi]
                        tail[lo] = tail[hi]
                    size[lo] += size[hi]
                    ra = lo
            if head[ra] >= 0:
                after[tail[ra]] = k
            else:
                head[ra] = k
            tail[ra] = k
            size[ra] += 1
            roots[nr] = ri[k]
            nr += 1
        nroot = 0
        for q in range(nr):  # the components that gained rows, each once
            r = root(parent, roots[q])
            if not dirty[r]:
                dirty[r] = True
                roots[nroot] = r
                nroot += 1
        nf = 0
        nmoved = 0
        for q in range(nroot):
            r = roots[q]
            dirty[r] = False
            if size[r] > MAX_ROWS:
                return u, False
            rows = np.empty(size[r], dtype=np.int64)
            k, e = head[r], 0
            while k >= 0:
                rows[e] = k
                e += 1
                k = after[k]
            rows.sort()  # the component's rows in ascending order, as every round solved them
            ends = np.empty(2 * len(rows), dtype=np.int64)
            e = 0
            for k in rows:
                ends[e] = ri[k]
                e += 1
                if rj[k] >= 0:
                    ends[e] = rj[k]
                    e += 1
            robots = np.unique(ends[:e])
            x, status = solve_component(robots, rows, ri, rj, ai, aj, b, u0, box, slot)
            if status == 2:
                return u, False
            for q2 in range(len(robots)):
                moved[nmoved] = robots[q2]
                nmoved += 1
                for p in range(d):
                    u[robots[q2], p] = 0.0 if status == 1 else x[q2 * d + p]
            if status == 0:
                for k in rows:
                    if residual(ri, rj, ai, aj, b, u, k) > 1e-6:
                        return u, False
        for q in range(nmoved):  # only rows of a robot whose velocity was solved again can break
            a = moved[q]
            for e in range(start[a], start[a + 1]):
                k = by_robot[e]
                if not working[k] and residual(ri, rj, ai, aj, b, u, k) > 1e-6:
                    working[k] = True
                    fresh[nf] = k
                    nf += 1
        if nf == 0:
            return u, True
    return u, False
