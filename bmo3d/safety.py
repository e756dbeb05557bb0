"""The one safety layer: robots never closer than a safety radius, and never outside the fence.

Shared by the simulator (between the planner's targets and each vehicle's controller) and the
MAVLink bridge (between the planner and the setpoints it streams). It is a *safety barrier
certificate* filter (Wang, Ames and Egerstedt, "Safety barrier certificates for collisions-free
multirobot systems", IEEE T-RO 2017; the filter the Robotarium runs on every experiment): each
control period it changes the robots' nominal velocities ``v_nom`` as little as possible,

    min sum_i ||u_i - v_nom,i||^2
    s.t. -2 (x_i - x_j) . (u_i - u_j) <= gamma h_ij,  h_ij = ||x_i - x_j||^2 - R^2   (every close pair)
         fence faces:  n . u_i <= gamma (distance of x_i to the face)                   (every robot)
         |u_i,k| <= v_max                                                               (every axis)

Why barrier certificates and not ORCA: the QP couples the fence and every pair in one convex
problem with a single, minimally invasive answer (ORCA solves one linear program per robot and has
no notion of a shared fence), it leaves the nominal velocity untouched whenever nothing is at risk,
and with a linear class-K function and ``gamma * dt <= 1`` it holds *along the path*, not only at
the sampling instants: for robots that move at ``u`` for ``dt``, ``||r(t)||^2 >= R^2 + h (1 - gamma t)
>= R^2`` for every ``t`` in ``[0, dt]`` (expand ``||r + t du||^2``), and a convex fence holds the
segment when it holds both ends. ``u = 0`` satisfies every constraint of a safe state, so the QP is
always feasible there.

It is solved exactly and cheaply: neighbours come from a k-d tree (only pairs that could reach the
radius within one period); robots whose nominal velocities already satisfy every constraint keep
them; the rest are split into the connected components of the constraint graph; a component with
one violated constraint is projected in closed form (exact when the projection satisfies the
others); the rest are solved exactly by quadprog (Goldfarb-Idnani, dense: ~15 us for a handful of
robots, where building a sparse OSQP problem costs ~400 us) or, for a large crowd, by OSQP (sparse,
polished to the exact active set).

Differential-drive robots (Bflybots) use the near-identity diffeomorphism the Robotarium uses: the
point ``l`` ahead of the axle is a single integrator whose velocity maps to ``(v, omega)`` exactly
(:func:`unicycle_point`, :func:`unicycle_to_point`, :func:`point_to_unicycle`); keep those points
``R`` apart and the robots' centres stay at least ``R - 2 l`` apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import quadprog
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

_TOL = 1e-9  # constraint slack treated as satisfied (m^2/s or m/s)


@dataclass(frozen=True)
class Fence:
    """A geofence in the swarm's ENU frame (metres): a ``box`` [lo, hi] or a ``cylinder`` (centre,
    radius) in x, y, and a floor and ceiling in z (checked only for robots that fly)."""

    shape: str  # "box" | "cylinder"
    lo: np.ndarray  # (2,) box min x, y
    hi: np.ndarray  # (2,) box max x, y
    center: np.ndarray  # (2,) cylinder centre
    radius: float  # cylinder radius
    floor: float = -np.inf  # lowest z
    ceiling: float = np.inf  # highest z

    @classmethod
    def box(cls, lo, hi, floor: float = -np.inf, ceiling: float = np.inf) -> Fence:
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        return cls("box", lo, hi, (lo + hi) / 2, float(np.min(hi - lo)) / 2, floor, ceiling)

    @classmethod
    def cylinder(cls, center, radius: float, floor: float = -np.inf, ceiling: float = np.inf) -> Fence:
        c = np.asarray(center, dtype=float)
        return cls("cylinder", c - radius, c + radius, c, float(radius), floor, ceiling)

    def shifted(self, dxy) -> Fence:
        """The same fence moved by ``dxy`` (2,) in x, y."""
        d = np.asarray(dxy, dtype=float)[:2]
        return Fence(self.shape, self.lo + d, self.hi + d, self.center + d, self.radius, self.floor, self.ceiling)

    def grown(self, by: float) -> Fence:
        """The same fence ``by`` metres larger on every side (smaller when negative)."""
        return Fence(
            self.shape, self.lo - by, self.hi + by, self.center, self.radius + by, self.floor - by, self.ceiling + by
        )

    def describe(self) -> str:
        if self.shape == "box":
            return f"x {self.lo[0]:g}..{self.hi[0]:g}, y {self.lo[1]:g}..{self.hi[1]:g} m"
        return f"radius {self.radius:g} m about ({self.center[0]:g}, {self.center[1]:g})"

    def contains(self, p: np.ndarray, tol: float = 1e-9, vertical: bool = True) -> np.ndarray:
        """(N,) whether each point lies inside (z checked only when ``vertical``)."""
        p = np.asarray(p, dtype=float)
        if self.shape == "box":
            ok = np.all((p[:, :2] >= self.lo - tol) & (p[:, :2] <= self.hi + tol), axis=1)
        else:
            ok = np.linalg.norm(p[:, :2] - self.center, axis=1) <= self.radius + tol
        if vertical and p.shape[1] > 2:
            ok &= (p[:, 2] >= self.floor - tol) & (p[:, 2] <= self.ceiling + tol)
        return ok

    def clamp(self, p: np.ndarray, vertical: bool = True) -> np.ndarray:
        """Points moved to the nearest point of the fence."""
        t = np.array(p, dtype=float)
        if self.shape == "box":
            t[:, :2] = np.clip(t[:, :2], self.lo, self.hi)
        else:
            d = t[:, :2] - self.center
            r = np.linalg.norm(d, axis=1)
            out = r > self.radius
            t[out, :2] = self.center + d[out] * (self.radius / r[out])[:, None]
        if vertical and t.shape[1] > 2:
            t[:, 2] = np.clip(t[:, 2], self.floor, self.ceiling)
        return t


@dataclass(frozen=True)
class BarrierCfg:
    """The filter's constants.

    Attributes:
        radius: the safety radius R, the smallest centre distance kept between two robots (m).
        gamma: how fast a pair may close in on R, 1/s; ``gamma * dt <= 1`` makes the guarantee hold
            along the path. Smaller is more cautious (a robot with lag or inertia needs room to brake).
        dt: the control period over which a filtered velocity is held (s).
        v_max: bound on every velocity component (m/s).
        fence_gamma: the same rate for the fence faces (default ``gamma``).
        rest_speed: a robot whose nominal speed is below this (m/s) is at rest: it holds its place
            and the moving robots give way (a Bfly settled on a source is not pushed off it).
    """

    radius: float
    gamma: float
    dt: float
    v_max: float
    fence_gamma: float | None = None
    rest_speed: float = 0.01

    def __post_init__(self):
        if not (self.radius >= 0 and self.gamma > 0 and self.dt > 0 and self.v_max > 0):
            raise ValueError(f"BarrierCfg: expected radius >= 0 and gamma, dt, v_max > 0, got {self}")
        if self.gamma * self.dt > 1 + 1e-12 or self.fence_rate * self.dt > 1 + 1e-12:
            raise ValueError(f"BarrierCfg: gamma * dt must be <= 1 for the guarantee along the path, got {self}")

    @property
    def fence_rate(self) -> float:
        return self.gamma if self.fence_gamma is None else self.fence_gamma

    def reach(self, dims: int, speed: float | None = None) -> float:
        """Centre distance beyond which a pair of robots moving at most at ``speed`` (m/s, default
        the box's corner, ``v_max sqrt(dims)``) can never violate its constraint."""
        v = 2.0 * (self.v_max * np.sqrt(dims) if speed is None else speed)  # the largest closing speed
        g, r = self.gamma, self.radius
        return float((2 * v + np.sqrt(4 * v * v + g * g * r * r)) / g) * (1 + 1e-9) + 1e-9


@dataclass(frozen=True)
class Filtered:
    """The filter's answer: safe velocities ``u`` (N, D), which robots it ``changed`` (N,) bool, and
    the smallest centre distance between two robots it saw (``inf`` with fewer than two)."""

    u: np.ndarray
    changed: np.ndarray
    min_distance: float


@dataclass
class _Constraints:
    """Rows ``a_i . u_i + a_j . u_j <= b``; ``j = -1`` for single-robot rows (fence, fixed partner)."""

    i: np.ndarray
    j: np.ndarray
    a_i: np.ndarray  # (M, D)
    a_j: np.ndarray  # (M, D)
    b: np.ndarray  # (M,)

    def residual(self, u: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """``lhs - b`` of every row (or of ``rows``): positive where ``u`` violates it."""
        if rows is None:
            rows = slice(None)
        i, j, a_i, a_j = self.i[rows], self.j[rows], self.a_i[rows], self.a_j[rows]
        lhs = np.einsum("md,md->m", a_i, u[i]) + np.einsum("md,md->m", a_j, u[np.maximum(j, 0)])
        return lhs - self.b[rows]


def _pairs(tree: cKDTree, pos: np.ndarray, reach: float, dims: int):
    """Pairs (i, j) closer than ``reach``, their difference r = x_i - x_j and ||r||^2; coincident pairs
    get a tiny difference along a direction fixed by the index (deterministic)."""
    pairs = tree.query_pairs(reach, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r = pos[i] - pos[j]
    d2 = np.einsum("ij,ij->i", r, r)
    small = d2 < 1e-18
    if small.any():
        ang = 2.399963 * (i[small] + 1)
        r[small] = 0.0
        r[small, 0], r[small, 1] = 1e-6 * np.cos(ang), 1e-6 * np.sin(ang)
    return i, j, r, d2


def _fence_slack(pos: np.ndarray, fence: Fence | None, cfg: BarrierCfg, dims: int):
    """Single-robot fence rows ``normal . u <= b`` as (normals (N, F, D), b (N, F)); F = 0 without a fence."""
    n = len(pos)
    if fence is None:
        return np.zeros((n, 0, dims)), np.zeros((n, 0))
    g = cfg.fence_rate
    eye = np.eye(dims)
    walls_lo, walls_hi, axes = [], [], []
    if fence.shape == "box":
        walls_lo += [fence.lo[0], fence.lo[1]]
        walls_hi += [fence.hi[0], fence.hi[1]]
        axes += [0, 1]
    if dims == 3 and np.isfinite(fence.floor):
        walls_lo.append(fence.floor), walls_hi.append(np.inf), axes.append(2)
    if dims == 3 and np.isfinite(fence.ceiling):
        walls_lo.append(-np.inf), walls_hi.append(fence.ceiling), axes.append(2)
    ax = np.array(axes, dtype=int)
    lo, hi = np.array(walls_lo, dtype=float), np.array(walls_hi, dtype=float)
    keep_lo, keep_hi = np.isfinite(lo), np.isfinite(hi)
    normals = np.concatenate([-eye[ax[keep_lo]], eye[ax[keep_hi]]]) if len(ax) else np.zeros((0, dims))
    b = (
        np.concatenate([pos[:, ax[keep_lo]] - lo[keep_lo], hi[keep_hi] - pos[:, ax[keep_hi]]], axis=1)
        if len(ax)
        else np.zeros((n, 0))
    )
    nrm = np.broadcast_to(normals[None], (n,) + normals.shape)
    if fence.shape == "cylinder":
        q = pos[:, :2] - fence.center
        rad = np.linalg.norm(q, axis=1)
        unit = np.zeros((n, dims))
        unit[:, :2] = q / np.maximum(rad, 1e-12)[:, None]
        unit[rad < 1e-12, 0] = 1.0
        # the tangential excursion over one period is at most v_max sqrt(dims) dt: stop short of it
        excursion = cfg.v_max * np.sqrt(dims) * cfg.dt
        r_eff = np.sqrt(max(fence.radius**2 - excursion**2, 0.0))
        nrm = np.concatenate([unit[:, None, :], nrm], axis=1)
        b = np.concatenate([(r_eff - rad)[:, None], b], axis=1)
    return nrm, g * b


def _constraints(i, j, r, d2, fence_n, fence_b, cfg: BarrierCfg, active, drift) -> _Constraints:
    """Every constraint row: pairs between controlled robots, pairs with a robot not commanded (its
    partner alone must keep clear of it as it drifts), and the fence faces of the controlled robots."""
    a = -2.0 * r
    b = cfg.gamma * (d2 - cfg.radius**2)
    ai, aj = active[i], active[j]
    swap = ~ai & aj  # keep the controlled robot first
    first, second = np.where(swap, j, i), np.where(swap, i, j)
    a_first = np.where(swap[:, None], -a, a)
    keep = ai | aj
    second = np.where(ai & aj, second, -1)[keep]
    a_second = np.where((ai & aj)[:, None], -a_first, 0.0)[keep]
    # a_first . u_f - a_first . u_s <= b: a partner's own drift moves to the right-hand side
    b = np.where(ai & aj, b, b + np.einsum("md,md->m", a_first, drift[np.where(swap, i, j)]))
    rob = np.flatnonzero(active)
    nf = fence_b.shape[1]
    return _Constraints(
        np.concatenate([first[keep], np.repeat(rob, nf)]),
        np.concatenate([second, np.full(len(rob) * nf, -1)]),
        np.concatenate([a_first[keep], fence_n[rob].reshape(-1, r.shape[1])]),
        np.concatenate([a_second, np.zeros((len(rob) * nf, r.shape[1]))]),
        np.concatenate([b[keep], fence_b[rob].ravel()]),
    )


#: Components with more velocity components than this go to the sparse solver (OSQP).
DENSE_MAX_VARS = 90


def _qp_matrix(robots: np.ndarray, c: _Constraints, rows: np.ndarray, dims: int, n: int):
    """The rows of the component's constraints over its stacked velocities: (rows, cols, data) triplets."""
    slot = np.full(n, -1)
    slot[robots] = np.arange(len(robots))
    m = len(rows)
    ri, rj = c.i[rows], c.j[rows]
    pair = rj >= 0
    r_idx = np.concatenate([np.repeat(np.arange(m), dims), np.repeat(np.flatnonzero(pair), dims)])
    c_idx = np.concatenate(
        [
            (slot[ri][:, None] * dims + np.arange(dims)).ravel(),
            (slot[rj[pair]][:, None] * dims + np.arange(dims)).ravel(),
        ]
    )
    data = np.concatenate([c.a_i[rows].ravel(), c.a_j[rows][pair].ravel()])
    return r_idx, c_idx, data


def _solve_qp(
    robots: np.ndarray, c: _Constraints, rows: np.ndarray, u_nom: np.ndarray, v_max: float, relax: bool
) -> np.ndarray | None:
    """The component's QP, exactly: quadprog (dense Goldfarb-Idnani) when small, OSQP (sparse,
    polished) when large; None when it has no solution (an unsafe state with no way out)."""
    dims = u_nom.shape[1]
    nv = len(robots) * dims
    m = len(rows)
    b = c.b[rows]
    if relax:
        b = np.maximum(b, 0.0)
    b = b - (1e-9 + 1e-7 * np.abs(b))  # solve slightly inside, so the answer satisfies the real bound
    r_idx, c_idx, data = _qp_matrix(robots, c, rows, dims, len(u_nom))
    target = u_nom[robots].ravel()
    if nv <= DENSE_MAX_VARS:
        A = np.zeros((m, nv))
        np.add.at(A, (r_idx, c_idx), data)
        C = np.concatenate([-A, np.eye(nv), -np.eye(nv)]).T  # quadprog: C^T x >= rhs
        rhs = np.concatenate([-b, np.full(nv, -v_max), np.full(nv, -v_max)])
        try:
            x = quadprog.solve_qp(np.eye(nv), target, C, rhs, 0)[0]
        except ValueError:  # "constraints are inconsistent, no solution"
            return None
    else:
        A = sp.csc_matrix(
            (
                np.concatenate([data, np.ones(nv)]),
                (np.concatenate([r_idx, m + np.arange(nv)]), np.concatenate([c_idx, np.arange(nv)])),
            ),
            shape=(m + nv, nv),
        )
        solver = osqp.OSQP()
        solver.setup(
            sp.eye(nv, format="csc"),
            -target,
            A,
            np.concatenate([np.full(m, -np.inf), np.full(nv, -v_max)]),
            np.concatenate([b, np.full(nv, v_max)]),
            verbose=False,
            polishing=True,
            eps_abs=1e-9,
            eps_rel=1e-9,
            max_iter=20000,
            warm_starting=True,
        )
        solver.warm_start(x=np.clip(target, -v_max, v_max))
        res = solver.solve()
        if res.x is None or res.info.status_val not in (1, 2):
            return None
        x = res.x
    if not np.all(np.isfinite(x)):
        return None
    return np.clip(x.reshape(len(robots), dims), -v_max, v_max)


def barrier_filter(
    positions: np.ndarray,
    v_nom: np.ndarray,
    cfg: BarrierCfg,
    fence: Fence | None = None,
    active: np.ndarray | None = None,
    drift: np.ndarray | None = None,
) -> Filtered:
    """Safe velocities for robots at ``positions`` (N, D) wanting ``v_nom`` (N, D); D is 2 or 3.

    Robots that are not ``active`` (failed, landed, not ours) and robots at rest (nominal speed
    below ``cfg.rest_speed``) are not commanded: they keep the velocity ``drift`` (N, D) they have
    on their own (default 0: held still), and the others keep clear of them. The answer is ``v_nom``
    itself for every moving robot that nothing puts at risk; the robots at risk get the velocities,
    within ``v_max`` per axis, that change theirs least while every constraint holds.
    """
    pos = np.ascontiguousarray(positions, dtype=float)
    n, dims = pos.shape
    v_nom = np.ascontiguousarray(v_nom, dtype=float)
    drift = np.zeros((n, dims)) if drift is None else np.ascontiguousarray(drift, dtype=float)
    active = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    screened = 2 <= n <= SCREEN_MAX
    if screened:  # the fast path: every pair and every face in one compiled loop
        bad, min_d, u0, active = _screen()(pos, v_nom, drift, active, *_screen_args(cfg, fence, dims))
        if not bad:
            return Filtered(u0, np.zeros(n, dtype=bool), float(min_d))
    active = active & (np.einsum("ij,ij->i", v_nom, v_nom) >= cfg.rest_speed**2)
    u_nom = u0 = np.where(active[:, None], v_nom, drift)
    fence_n, fence_b = _fence_slack(pos, fence, cfg, dims)
    tree = cKDTree(pos) if n >= 2 else None
    # the pairs that can break: closing at most at twice the fastest of the nominal speeds and the box
    speed = max(float(np.sqrt(np.einsum("ij,ij->i", u0, u0).max())) if n else 0.0, cfg.v_max * np.sqrt(dims))
    i, j, r, d2 = (
        _pairs(tree, pos, cfg.reach(dims, speed), dims)
        if tree is not None
        else (np.zeros(0, int), np.zeros(0, int), np.zeros((0, dims)), np.zeros(0))
    )
    u = u0
    if screened or _violated(i, j, r, d2, fence_n, fence_b, u0, cfg, active):  # the screen found a break
        u = _solve_growing(_constraints(i, j, r, d2, fence_n, fence_b, cfg, active, drift), u_nom, u0, cfg.v_max, n)
    if not screened:
        min_d = float(tree.query(pos, k=2)[0][:, 1].min()) if tree is not None else np.inf
    return Filtered(u, np.any(u != u0, axis=1), float(min_d))


#: Up to this many robots the fast path checks every pair in a compiled loop (cheaper than a tree).
SCREEN_MAX = 1500
_SCREEN = None


def _screen_args(cfg: BarrierCfg, fence: Fence | None, dims: int) -> tuple:
    """The constants of the compiled check: radius^2, rates, speed bounds and the fence's faces."""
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
    return (
        cfg.radius**2,
        cfg.gamma,
        cfg.fence_rate,
        cfg.v_max,
        cfg.rest_speed**2,
        kind,
        lo,
        hi,
        center,
        r_eff,
        floor,
        ceiling,
    )


def _screen():
    """The compiled fast path: ``(any constraint broken, smallest centre distance, u0, moving)`` where
    ``u0`` is the nominal velocity of the robots that are active and not at rest, and the others'
    drift. The same
    rows as :func:`_constraints` builds, checked in one pass. Compiled on first use, cached on disk."""
    global _SCREEN
    if _SCREEN is None:
        import numba

        @numba.njit(cache=True, fastmath=False)
        def screen(pos, v, drift, active, r2, gamma, gf, v_max, rest2, kind, lo, hi, center, r_eff, floor, ceiling):
            n, d = pos.shape
            u = drift.copy()
            moving = np.zeros(n, dtype=np.bool_)
            bad = False
            for i in range(n):
                s2 = 0.0
                for k in range(d):
                    s2 += v[i, k] * v[i, k]
                moving[i] = active[i] and s2 >= rest2
                if moving[i]:
                    for k in range(d):
                        u[i, k] = v[i, k]
                    if kind == 1:
                        for k in range(2):
                            if -u[i, k] - gf * (pos[i, k] - lo[k]) > 1e-9 or u[i, k] - gf * (hi[k] - pos[i, k]) > 1e-9:
                                bad = True
                    elif kind == 2:
                        qx, qy = pos[i, 0] - center[0], pos[i, 1] - center[1]
                        rad = np.sqrt(qx * qx + qy * qy)
                        nx, ny = (qx / rad, qy / rad) if rad > 1e-12 else (1.0, 0.0)
                        if nx * u[i, 0] + ny * u[i, 1] - gf * (r_eff - rad) > 1e-9:
                            bad = True
                    if d == 3 and kind > 0:
                        if floor > -np.inf and -u[i, 2] - gf * (pos[i, 2] - floor) > 1e-9:
                            bad = True
                        if ceiling < np.inf and u[i, 2] - gf * (ceiling - pos[i, 2]) > 1e-9:
                            bad = True
            best = np.inf
            for i in range(n):
                for j in range(i + 1, n):
                    d2 = 0.0
                    rdu = 0.0
                    for k in range(d):
                        rk = pos[i, k] - pos[j, k]
                        d2 += rk * rk
                        rdu += rk * (u[i, k] - u[j, k])
                    if d2 < best:
                        best = d2
                    if not bad and (moving[i] or moving[j]) and -2.0 * rdu - gamma * (d2 - r2) > 1e-9:
                        bad = True
            return bad, np.sqrt(best), u, moving

        _SCREEN = screen
    return _SCREEN


def _violated(i, j, r, d2, fence_n, fence_b, u0, cfg: BarrierCfg, active) -> bool:
    """Whether the nominal velocities ``u0`` break any constraint (the fast path's question)."""
    pair = -2.0 * np.einsum("ij,ij->i", r, u0[i] - u0[j]) - cfg.gamma * (d2 - cfg.radius**2) > _TOL
    if (pair & (active[i] | active[j])).any():
        return True
    return bool(((np.einsum("nfd,nd->nf", fence_n, u0) - fence_b > _TOL) & active[:, None]).any())


def _components(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(N,) a component label per robot for the edges (i, j): a small union-find for the few edges
    of a typical step (scipy's graph routines cost ~0.3 ms to set up), scipy's for many."""
    if len(i) > 64:
        return connected_components(sp.coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n)), directed=False)[1]
    parent = list(range(n))

    def root(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(i.tolist(), j.tolist(), strict=True):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    return np.array([root(a) for a in range(n)])


def _solve_growing(c: _Constraints, u_nom, u0, v_max: float, n: int) -> np.ndarray:
    """The QP over every row of ``c``, solved on the violated rows only, growing that set until the
    answer satisfies every row: a relaxation's optimum that is feasible is the optimum, so this is
    exact, and each solve couples only the robots that are really at risk."""
    u = u0.copy()
    working = c.residual(u0) > _TOL
    solved: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}  # a component's rows -> (robots, velocities)
    for _ in range(len(c.b) + 1):
        pair = working & (c.j >= 0)
        label = _components(n, c.i[pair], c.j[pair])
        rows_w = np.flatnonzero(working)
        u = u0.copy()
        for comp in np.unique(label[c.i[rows_w]]):
            rows = rows_w[label[c.i[rows_w]] == comp]
            key = rows.tobytes()
            if key not in solved:  # components the new rows did not touch keep their answer
                robots = np.unique(np.concatenate([c.i[rows], c.j[rows][c.j[rows] >= 0]]))
                solved[key] = robots, _solve_component(robots, c, rows, u_nom, u0, v_max)
            robots, sol = solved[key]
            u[robots] = sol
        new = (c.residual(u) > 1e-6) & ~working
        if not new.any():
            return u
        working |= new
    return u


def _solve_component(robots, c: _Constraints, rows, u_nom, u0, v_max) -> np.ndarray:
    """Exact safe velocities of ``robots`` under constraint ``rows``: closed form for one row, else a QP."""
    unclipped = np.array_equal(u_nom[robots], u0[robots])
    if len(rows) == 1 and unclipped:
        k = rows[0]
        trial = u0.copy()
        excess = c.residual(u0, rows)[0]
        norm2 = (c.a_i[k] ** 2).sum() + ((c.a_j[k] ** 2).sum() if c.j[k] >= 0 else 0.0)
        if norm2 > 0:
            step = excess * (1 + 1e-9) / norm2 + 1e-12
            trial[c.i[k]] -= step * c.a_i[k]
            if c.j[k] >= 0:
                trial[c.j[k]] -= step * c.a_j[k]
            if np.all(c.residual(trial, rows) <= _TOL) and np.all(np.abs(trial[robots]) <= v_max):
                return trial[robots]
    for relax in (False, True):
        sol = _solve_qp(robots, c, rows, u_nom, v_max, relax)
        if sol is not None:
            trial = u0.copy()
            trial[robots] = sol
            if np.all(c.residual(trial, rows) <= 1e-6):
                return sol
    return np.zeros((len(robots), u0.shape[1]))  # u = 0 keeps every safe state safe


# --- differential drive: the near-identity diffeomorphism -------------------------------------
def unicycle_point(pos_xy: np.ndarray, yaw: np.ndarray, offset: float) -> np.ndarray:
    """(N, 2) the point ``offset`` ahead of each robot's axle centre."""
    return pos_xy + offset * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)


def unicycle_to_point(v: np.ndarray, omega: np.ndarray, yaw: np.ndarray, offset: float) -> np.ndarray:
    """(N, 2) the velocity of that point for forward speed ``v`` and turn rate ``omega``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([v * c - offset * omega * s, v * s + offset * omega * c], axis=1)


def point_to_unicycle(u: np.ndarray, yaw: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """(v (N,), omega (N,)) that move the point at ``u`` (N, 2): the exact inverse of the above."""
    c, s = np.cos(yaw), np.sin(yaw)
    return u[:, 0] * c + u[:, 1] * s, (-u[:, 0] * s + u[:, 1] * c) / offset


def min_pairwise_distance(p: np.ndarray) -> float:
    """The smallest distance between two rows of ``p`` (``inf`` with fewer than two)."""
    p = np.asarray(p, dtype=float)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 2:
        return float("inf")
    d, _ = cKDTree(p).query(p, k=2)
    return float(d[:, 1].min())
