"""The safety layer's constraints (compiled): the fast screen and the constraint rows.

- :func:`screen_robots` and :func:`screen_pairs`: the fast path. Every fence face and every pair that
  could break its constraint (the pairs closer than the reach of the fastest velocity, the same pairs
  the rows are built from) checked against the nominal velocities, and the smallest centre distance
  (the cell list widened until it holds the nearest pair); robots that nothing puts at risk keep their
  nominal velocity exactly.
- :func:`close_pairs` and :func:`rows`: the constraint rows ``a_i . u_i + a_j . u_j <= b`` of the pairs
  that can break within a period (``j = -1`` for a row of one robot: a fence face, or a partner that is
  not commanded and only drifts), written once here for every caller; :func:`fence_consts` the
  constants they take after the arrays.
- :func:`nearest`: the smallest squared centre distance, the cell list widened until it holds the
  nearest pair.
"""

from __future__ import annotations

import numpy as np

from bmo3d.core.cells import grid, near_pairs
from bmo3d.core.jit import kernel
from bmo3d.safety.qp import TOL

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


@kernel(inline="always")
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


@kernel
def closest_in_cells(pos, h):
    """The smallest squared centre distance over the pairs of neighbouring cells of a cell list wider
    than ``h`` (each pair once, every pair closer than ``h`` among them): exact if below h^2."""
    n, d = pos.shape
    cx, cy, start, order, ny = grid(pos, h)
    nx = (len(start) - 1) // ny
    ps = np.empty((n, d))  # in cell order
    for q in range(n):
        for k in range(d):
            ps[q, k] = pos[order[q], k]
    best = np.inf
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
                        for k in range(d):
                            rk = ps[q, k] - ps[q2, k]
                            d2 += rk * rk
                        best = min(best, d2)
    return best


@kernel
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
    best = np.inf
    while n >= 2:
        best = min(best, closest_in_cells(pos, h))
        if best < h * h or h * h > 2.0 * span2 or not h < 1e150:
            break
        h *= 2.0
    return best


@kernel
def screen_robots(pos, v, drift, active, r2, gamma, gf, v_max, rest2, kind, lo, hi, center, r_eff, floor, ceiling):
    """The screen's robots: ``(a fence row broken, u0, moving, the fastest |u0|)``; ``u0`` is the nominal
    velocity of the robots that are active and not at rest (``moving``), and the others' drift."""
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
    return bad, u, moving, fastest


@kernel
def screen_pairs(pos, listed, reach, u, moving, fastest, r2, gamma):
    """The screen's pairs: ``(the pairs closer than reach, a pair's row broken, smallest centre
    distance)``. ``listed`` (P, 2) holds every pair closer than ``reach`` (a
    :class:`~bmo3d.core.cells.NearPairs`' list: those closer are kept in its order, the distance summed
    as :func:`~bmo3d.core.cells.within` sums it), ``reach`` at least that of the fastest velocity (the
    rows of pairs farther apart cannot break); the nearest pair (the cells widened until they hold it)
    gives the distance."""
    d = pos.shape[1]
    # a pair breaks its row only if gamma (d^2 - R^2) < 2 d |u_i - u_j| <= 4 d fastest: closer than h
    h = (2.0 * fastest + np.sqrt(4.0 * fastest * fastest + gamma * gamma * r2)) / gamma * (1 + 1e-9) + 1e-9
    keep = np.zeros(len(listed), dtype=np.bool_)
    reach2 = reach * reach
    bad, best = False, np.inf
    for q in range(len(listed)):
        i, j = listed[q, 0], listed[q, 1]
        d2 = 0.0
        rdu = 0.0
        for k in range(d):
            rk = pos[i, k] - pos[j, k]
            d2 += rk * rk
            rdu += rk * (u[i, k] - u[j, k])
        if not d2 < reach2:
            continue
        keep[q] = True
        best = min(best, d2)
        if (moving[i] or moving[j]) and -2.0 * rdu - gamma * (d2 - r2) > TOL:
            bad = True
    if not best < h * h:  # no pair closer than h: the nearest pair is farther out
        best = nearest(pos, 2.0 * h)
    return listed[keep], bad, np.sqrt(best)


def close_pairs(pos, moving, reach, near=None):
    """(P, 2) the pairs closer than ``reach`` with at least one moving robot, sorted; ``near`` finds
    the pairs within a distance (default :func:`~bmo3d.core.cells.near_pairs`; a swarm's
    :class:`~bmo3d.core.cells.NearPairs` gives the same pairs faster)."""
    return _with_moving((near_pairs if near is None else near)(pos, reach), moving)


@kernel
def _with_moving(pairs, moving):
    keep = np.zeros(len(pairs), dtype=np.bool_)
    for q in range(len(pairs)):
        keep[q] = moving[pairs[q, 0]] or moving[pairs[q, 1]]
    return pairs[keep]


@kernel(inline="always")
def _l1(a, m):
    """``|a[m]|_1``."""
    s = 0.0
    for k in range(a.shape[1]):
        s += abs(a[m, k])
    return s


@kernel(inline="always")
def can_bind(b, most):
    """Whether a row ``a . u <= b`` whose left side reaches at most ``most`` can ever be broken, as
    the QP solves it (slightly inside) and checks it (``TOL``)."""
    return b - (1e-9 + 1e-7 * abs(b)) <= most * (1.0 + 1e-9) + TOL


@kernel
def rows(pos, pairs, moving, drift, r2, gamma, gf, v_max, rest2, kind, lo, hi, center, r_eff, floor, ceiling, v_cap):
    """Every constraint row ``(i, j, a_i, a_j, b)``: pairs between moving robots, pairs with a robot
    that only drifts (its partner alone keeps clear of it), and the fence faces of moving robots; only
    rows that velocities no faster on any axis than ``v_cap`` (N,) (each robot's: the speed box's
    bound, or its nominal velocity's largest component when that is more) could break: the others
    can never enter the QP's working set (the same answer to the bit, and most of a large swarm's
    rows)."""
    n, d = pos.shape
    cap = len(pairs) + 6 * n
    # empty, not zeros: only the rows written are touched (a large swarm keeps few of its pairs' rows)
    ri, rj = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    ai, aj, b = np.empty((cap, d)), np.empty((cap, d)), np.empty(cap)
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
                aj[m, k] = 0.0
                b[m] += ai[m, k] * drift[j, k]
        most = v_cap[i] * _l1(ai, m) + (v_cap[j] * _l1(aj, m) if moving[j] else 0.0)
        if can_bind(b[m], most):  # else no velocity within the box reaches it: the slot is reused
            m += 1
    fa, fb = np.zeros((6, d)), np.zeros(6)
    for i in range(n):
        if moving[i]:
            for f in range(fence_rows(pos, i, gf, kind, lo, hi, center, r_eff, floor, ceiling, fa, fb)):
                if not can_bind(fb[f], v_cap[i] * _l1(fa, f)):
                    continue
                ri[m], rj[m] = i, -1
                ai[m, :] = fa[f]
                aj[m, :] = 0.0
                b[m] = fb[f]
                m += 1
    return ri[:m], rj[:m], ai[:m], aj[:m], b[:m]
