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

It is solved exactly and cheaply, in compiled kernels (:mod:`bmo3d.safety.constraints`,
:mod:`bmo3d.safety.qp`): a screen
checks every fence face and every pair near enough to break its constraint (a cell list finds them
in O(N)) against the nominal velocities, and robots that nothing puts at risk keep theirs;
otherwise the rows of the pairs that could reach the radius within one period are built, the rows
the nominal velocities break are solved first and that set grows with every row the answer breaks
(exact: a relaxation's optimum that is feasible is the optimum), component by component of the
robots they couple, each by an active-set method on its dual. A degenerate or
infeasible component (an unsafe state) goes to quadprog (dense Goldfarb-Idnani) or, for a large
crowd, OSQP (sparse, polished) over every row.

Drones that model each other's downwash keep out of an *ellipsoid* instead (``vertical_radius`` of
:class:`BarrierCfg` larger than ``radius``: a drone's wake reaches farther below it than beside it,
which is why Crazyswarm keeps its Crazyflies in ellipsoids). It is the same filter in coordinates
where that ellipsoid is the sphere of radius ``radius`` (z scaled by ``radius / vertical_radius``, a
linear map, so the guarantee along the path carries over); the vertical bound of the box shrinks by
that factor too (``v_max_z``) and the horizontal ones do not, so no axis is ever asked for more than
``v_max`` in the world, and a drone the filter corrects keeps its horizontal speed.

Differential-drive robots (Bflybots) use the near-identity diffeomorphism the Robotarium uses: the
point ``l`` ahead of the axle is a single integrator whose velocity maps to ``(v, omega)`` exactly
(:func:`unicycle_point`, :func:`unicycle_to_point`, :func:`point_to_unicycle`); keep those points
``R`` apart and the robots' centres stay at least ``R - 2 l`` apart.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
import osqp
import quadprog
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from bmo3d.core.cells import NearPairs, near_pairs
from bmo3d.core.jit import kernel
from bmo3d.safety import constraints, qp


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

    def scaled_z(self, k: float) -> Fence:
        """The same fence with its floor and ceiling scaled by ``k`` (z stretched, x and y kept)."""
        return Fence(self.shape, self.lo, self.hi, self.center, self.radius, self.floor * k, self.ceiling * k)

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
        vertical_radius: in 3-D, the vertical semi-axis of the ellipsoid kept about each robot (m;
            None: the sphere of ``radius``); the distances the filter reports are then in the
            ellipsoid's metric (horizontal metres: ``radius`` is its surface).
        v_max_z: in 3-D, the bound on the vertical component instead (m/s; None: ``v_max``). The
            ellipsoid's filter uses it: in its stretched coordinates the vertical bound is scaled and
            the horizontal ones are not.
    """

    radius: float
    gamma: float
    dt: float
    v_max: float
    fence_gamma: float | None = None
    rest_speed: float = 0.01
    vertical_radius: float | None = None
    v_max_z: float | None = None

    def __post_init__(self):
        if not (self.radius >= 0 and self.gamma > 0 and self.dt > 0 and self.v_max > 0):
            raise ValueError(f"BarrierCfg: expected radius >= 0 and gamma, dt, v_max > 0, got {self}")
        if self.gamma * self.dt > 1 + 1e-12 or self.fence_rate * self.dt > 1 + 1e-12:
            raise ValueError(f"BarrierCfg: gamma * dt must be <= 1 for the guarantee along the path, got {self}")
        if self.vertical_radius is not None and not self.vertical_radius > 0:
            raise ValueError(f"BarrierCfg: expected vertical_radius > 0 or None, got {self}")
        if self.v_max_z is not None and not 0 < self.v_max_z <= self.v_max:
            raise ValueError(f"BarrierCfg: expected 0 < v_max_z <= v_max or None, got {self}")

    def box(self, dims: int) -> np.ndarray:
        """(dims,) the bound on each velocity component (m/s): ``v_max``, and ``v_max_z`` on z in 3-D."""
        b = np.full(dims, float(self.v_max))
        if dims == 3 and self.v_max_z is not None:
            b[2] = float(self.v_max_z)
        return b

    def stretch(self, dims: int) -> np.ndarray:
        """(dims,) the per-axis scale into the coordinates where the kept region is a sphere."""
        s = np.ones(dims)
        if dims == 3 and self.vertical_radius is not None and self.radius > 0:
            s[2] = self.radius / self.vertical_radius
        return s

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

    def residual(self, u: np.ndarray) -> np.ndarray:
        """``lhs - b`` of every row: positive where ``u`` violates it."""
        lhs = np.einsum("md,md->m", self.a_i, u[self.i]) + np.einsum("md,md->m", self.a_j, u[np.maximum(self.j, 0)])
        return lhs - self.b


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
    robots: np.ndarray, c: _Constraints, rows: np.ndarray, u_nom: np.ndarray, box: np.ndarray
) -> np.ndarray | None:
    """The component's QP, exactly: quadprog (dense Goldfarb-Idnani) when small, OSQP (sparse,
    polished) when large; None when it has no solution (an unsafe state with no way out)."""
    dims = u_nom.shape[1]
    nv = len(robots) * dims
    m = len(rows)
    b = c.b[rows]
    b = b - (1e-9 + 1e-7 * np.abs(b))  # solve slightly inside, so the answer satisfies the real bound
    r_idx, c_idx, data = _qp_matrix(robots, c, rows, dims, len(u_nom))
    target = u_nom[robots].ravel()
    v_max = np.tile(box, len(robots))  # (nv,) each variable's bound
    if nv <= DENSE_MAX_VARS:
        A = np.zeros((m, nv))
        np.add.at(A, (r_idx, c_idx), data)
        C = np.concatenate([-A, np.eye(nv), -np.eye(nv)]).T  # quadprog: C^T x >= rhs
        rhs = np.concatenate([-b, -v_max, -v_max])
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
            np.concatenate([np.full(m, -np.inf), -v_max]),
            np.concatenate([b, v_max]),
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
    return np.clip(x.reshape(len(robots), dims), -box, box)


def screen(pos, v_nom, drift, active, cfg: BarrierCfg, consts: tuple, near=None) -> tuple:
    """The fast path: ``(any row broken, smallest centre distance, u0, moving, pairs)``. ``u0`` is the
    nominal velocity of the robots that are active and not at rest (``moving``), and the others'
    drift; every fence face of a moving robot and every pair within the reach of the fastest of
    ``u0`` and the box (``pairs`` (P, 2), which the rows are built from when one is broken) are
    checked against it. ``consts`` are :func:`~bmo3d.safety.constraints.fence_consts`'."""
    n, dims = pos.shape
    fence_bad, u0, moving, fastest = constraints.screen_robots(pos, v_nom, drift, active, *consts)
    # the pairs that can break: closing at most at twice the fastest of the nominal speeds and the box
    speed = max(float(np.sqrt(np.einsum("ij,ij->i", u0, u0).max())) if n else 0.0, cfg.v_max * np.sqrt(dims))
    reach = cfg.reach(dims, speed)
    listed = near_pairs(pos, reach) if near is None else near.listed(pos, reach)
    pairs, pair_bad, min_d = constraints.screen_pairs(pos, listed, reach, u0, moving, fastest, consts[0], consts[1])
    return fence_bad or pair_bad, min_d, u0, moving, pairs


def barrier_filter(
    positions: np.ndarray,
    v_nom: np.ndarray,
    cfg: BarrierCfg,
    fence: Fence | None = None,
    active: np.ndarray | None = None,
    drift: np.ndarray | None = None,
    near: NearPairs | None = None,
) -> Filtered:
    """Safe velocities for robots at ``positions`` (N, D) wanting ``v_nom`` (N, D); D is 2 or 3.

    Robots that are not ``active`` (failed, landed, not ours) and robots at rest (nominal speed
    below ``cfg.rest_speed``) are not commanded: they keep the velocity ``drift`` (N, D) they have
    on their own (default 0: held still), and the others keep clear of them. The answer is ``v_nom``
    itself for every moving robot that nothing puts at risk; the robots at risk get the velocities,
    within ``v_max`` per axis, that change theirs least while every constraint holds. A caller that
    filters the same swarm again and again passes its :class:`~bmo3d.core.cells.NearPairs` as
    ``near`` (the same answer, faster).
    """
    pos = np.ascontiguousarray(positions, dtype=float)
    n, dims = pos.shape
    if dims == 3 and cfg.vertical_radius is not None:
        return _ellipsoid_filter(pos, v_nom, cfg, fence, active, drift, near)
    v_nom = np.ascontiguousarray(v_nom, dtype=float)
    drift = np.zeros((n, dims)) if drift is None else np.ascontiguousarray(drift, dtype=float)
    active = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
    consts = constraints.fence_consts(cfg, fence, dims)
    bad, min_d, u0, moving, pairs = screen(pos, v_nom, drift, active, cfg, consts, near)
    if not bad:  # the fast path
        return Filtered(u0, np.zeros(n, dtype=bool), float(min_d))
    box = cfg.box(dims)
    v_cap = _fastest_component(u0, float(box.max()))  # each robot's fastest component within reach
    c = _Constraints(*constraints.rows(pos, pairs, moving, drift, *consts, v_cap))  # (pairs at rest: no row)
    u, ok = qp.grow_solve(c.i, c.j, c.a_i, c.a_j, c.b, u0, box)
    if not ok:  # an unsafe state or a degenerate crowd: the general solvers decide
        u = _solve_all(c, u0, box)
    return Filtered(u, _rows_differ(u, u0), float(min_d))


@kernel
def _fastest_component(u, floor):  # pragma: no cover
    """(N,) ``max(floor, max_k |u[i, k]|)``, NaN where a component is NaN (as numpy's)."""
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        best = floor
        for k in range(u.shape[1]):
            a = abs(u[i, k])
            if a > best or a != a:
                best = a
        out[i] = best
    return out


@kernel
def _rows_differ(u, u0):  # pragma: no cover
    """(N,) whether row ``i`` of ``u`` differs from ``u0``'s."""
    out = np.zeros(u.shape[0], dtype=np.bool_)
    for i in range(u.shape[0]):
        for k in range(u.shape[1]):
            if u[i, k] != u0[i, k]:
                out[i] = True
    return out


@functools.lru_cache(maxsize=64)
def _stretched(cfg: BarrierCfg) -> tuple[np.ndarray, BarrierCfg]:
    """(the stretch (3,), the sphere's constants in the stretched coordinates: z scaled by the
    stretch's k, the vertical bound scaled with it and the horizontal ones kept, so no axis is asked
    for more than its bound in the world); built once per configuration, not at every control period."""
    s = cfg.stretch(3)
    s.flags.writeable = False
    k = float(s[2])
    vz = cfg.v_max if cfg.v_max_z is None else cfg.v_max_z
    # a flattened ellipsoid (k > 1) keeps one bound, v_max: its vertical speed is then held to v_max / k
    return s, dataclasses.replace(cfg, vertical_radius=None, v_max_z=vz * k if k < 1.0 else None)


@kernel
def _stretch_kernel(pos, v, drift, k):  # pragma: no cover
    """(pos, v, drift) with z scaled by ``k``: one pass instead of three array products."""
    ps, vs, ds = pos.copy(), v.copy(), drift.copy()
    for i in range(pos.shape[0]):
        ps[i, 2] = pos[i, 2] * k
        vs[i, 2] = v[i, 2] * k
        ds[i, 2] = drift[i, 2] * k
    return ps, vs, ds


@kernel
def _unstretch_kernel(u_s, v_s, v_nom, drift, changed, k):  # pragma: no cover
    """The stretched filter's answer ``u_s`` back in the world: a changed robot's ``u_s`` with z over
    ``k``; a robot left alone keeps exactly what it had (its wish if it flew ``v_s``, else its drift)."""
    u = np.empty_like(u_s)
    for i in range(u_s.shape[0]):
        if changed[i]:
            u[i, 0], u[i, 1], u[i, 2] = u_s[i, 0], u_s[i, 1], u_s[i, 2] / k
        elif u_s[i, 0] == v_s[i, 0] and u_s[i, 1] == v_s[i, 1] and u_s[i, 2] == v_s[i, 2]:
            u[i, 0], u[i, 1], u[i, 2] = v_nom[i, 0], v_nom[i, 1], v_nom[i, 2]
        else:
            u[i, 0], u[i, 1], u[i, 2] = drift[i, 0], drift[i, 1], drift[i, 2]
    return u


def _ellipsoid_filter(pos, v_nom, cfg: BarrierCfg, fence: Fence | None, active, drift, near=None) -> Filtered:
    """:func:`barrier_filter` keeping ellipsoids: the sphere's filter in stretched coordinates."""
    s, inner = _stretched(cfg)
    k = float(s[2])
    v_nom = np.ascontiguousarray(v_nom, dtype=float)
    drift = np.zeros_like(v_nom) if drift is None else np.ascontiguousarray(drift, dtype=float)
    ps, v_s, d_s = _stretch_kernel(pos, v_nom, drift, k)
    out = barrier_filter(ps, v_s, inner, None if fence is None else fence.scaled_z(k), active, d_s, near)
    return Filtered(_unstretch_kernel(out.u, v_s, v_nom, drift, out.changed, k), out.changed, out.min_distance)


def _solve_all(c: _Constraints, u0: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Every row at once, component by component of the robots the rows couple, by quadprog or OSQP;
    a component with no solution (an unsafe state with no way out) stops: ``u = 0`` keeps every safe
    state safe and brings a robot with lag to rest."""
    u = u0.copy()
    n = len(u0)
    pair = c.j >= 0
    graph = sp.coo_matrix((np.ones(int(pair.sum())), (c.i[pair], c.j[pair])), shape=(n, n))
    label = connected_components(graph, directed=False)[1]
    for comp in np.unique(label[c.i]):
        rows = np.flatnonzero(label[c.i] == comp)
        robots = np.flatnonzero(label == comp)
        sol = _solve_qp(robots, c, rows, u0, box)
        u[robots] = 0.0 if sol is None else sol
    return u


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
    p = np.ascontiguousarray(p, dtype=float)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) < 2:
        return float("inf")
    s = np.ptp(p[:, :2], axis=0) if p.shape[1] >= 2 else np.array([np.ptp(p[:, 0]), 0.0])
    spacing = max(float(np.sqrt(s[0] * s[1] / len(p))), float(s.max()) / len(p))  # the mean spacing ...
    return float(np.sqrt(constraints.nearest(p, 1.5 * spacing)))  # ... a little more: a lattice in one pass
