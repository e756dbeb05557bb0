"""Targets robots can reach without crowding, and counting when robots touch.

- ``spread_targets``: targets closer than the minimum separation are pushed apart (a few relaxation
  sweeps, a k-d tree, no N x N matrix), so two robots sent to the same point end up ``r_min`` apart
  instead of fighting for it. Closeness is measured in 3-D for quadrotors (``planar=False``) and in the
  plane otherwise; targets are always pushed apart horizontally (spreading quadrotor targets vertically
  sends some into the ground). Keeping robots apart in transit is the safety layer's job
  (:mod:`bmo3d.safety.layer`).
- ``contact_pairs``: collisions, read from MuJoCo contacts whose two geoms belong to different robots.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import KDTree

from bmo3d.core.cells import NearPairs, near_pairs
from bmo3d.core.jit import kernel

_GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


def _close_pairs(x: np.ndarray, r: float) -> np.ndarray:
    if len(x) < 2:
        return np.zeros((0, 2), dtype=int)
    return KDTree(x, leafsize=16).query_pairs(r, output_type="ndarray")  # cKDTree's leaf size: its pair order


def spread_targets(
    targets_w: np.ndarray, pos_w: np.ndarray, r_min: float, planar: bool, sweeps: int = 60
) -> np.ndarray:
    """(N, 3) targets moved apart so that no two are closer than about ``r_min``.

    Coincident targets separate along the line between the robots' current positions (or, if those
    coincide too, along a direction fixed by the robots' indices): deterministic.
    """
    dim = 2 if planar else 3
    t = np.asarray(targets_w, dtype=float).copy()
    pos = np.ascontiguousarray(pos_w, dtype=float)
    for _ in range(sweeps):
        pairs = _close_pairs(t[:, :dim], r_min * (1.0 - 1e-6))
        if len(pairs) == 0:
            break
        ang = _GOLDEN * (pairs[:, 0] + 1)
        fb = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # numpy's cosine: the fallbacks' bits
        _spread_sweep(t, pos, np.ascontiguousarray(pairs, dtype=np.int64), fb, r_min**2, dim == 3)
    return t


@kernel
def _spread_sweep(t, pos, pairs, fb, r2, in_3d):  # pragma: no cover
    """One sweep of :func:`spread_targets` over its close ``pairs`` (P, 2), in place on ``t`` (N, 3): each
    pair pushed apart horizontally along the targets' difference plus the robots' (``fb`` (P, 2) where
    that vanishes), by half the horizontal distance that restores ``r_min`` (``r2`` = r_min^2); the pushes
    summed per target in the pairs' order. The operations are numpy's, in numpy's order (the same bits)."""
    n, p = t.shape[0], pairs.shape[0]
    sx, sy = np.zeros(n), np.zeros(n)
    ox, oy = np.zeros(n), np.zeros(n)
    for q in range(p):
        i, j = pairs[q, 0], pairs[q, 1]
        # push along targets' difference plus robots' difference: targets keep the robots' order, so
        # fewer paths cross on the way (crossings in a packed swarm are where contacts happen)
        d0 = ((t[i, 0] - t[j, 0]) + pos[i, 0]) - pos[j, 0]
        d1 = ((t[i, 1] - t[j, 1]) + pos[i, 1]) - pos[j, 1]
        if np.sqrt(d0 * d0 + d1 * d1) < 1e-9:
            d0, d1 = fb[q, 0], fb[q, 1]
        nd = np.sqrt(d0 * d0 + d1 * d1)
        u0, u1 = d0 / nd, d1 / nd
        dz2 = (t[i, 2] - t[j, 2]) ** 2 if in_3d else 0.0
        need = np.sqrt(max(r2 - dz2, 0.0))  # horizontal distance that restores r_min
        e0, e1 = t[i, 0] - t[j, 0], t[i, 1] - t[j, 1]
        half = 0.5 * max(need - np.sqrt(e0 * e0 + e1 * e1), 0.0)
        px, py = (half * u0) * 1.0001, (half * u1) * 1.0001
        sx[i] += px
        sy[i] += py
        ox[j] += px
        oy[j] += py
    for k in range(n):
        t[k, 0] += sx[k] - ox[k]
        t[k, 1] += sy[k] - oy[k]


def contact_pairs(data, geom_robot: np.ndarray, n: int) -> np.ndarray:
    """Sorted unique codes ``i * n + j`` (i < j) of robot pairs whose geoms touch in ``data``."""
    nc = data.ncon
    if nc == 0:
        return np.zeros(0, dtype=np.int64)
    rob = geom_robot[data.contact.geom[:nc]]  # (nc, 2)
    keep = (rob[:, 0] >= 0) & (rob[:, 1] >= 0) & (rob[:, 0] != rob[:, 1])
    if not keep.any():
        return np.zeros(0, dtype=np.int64)
    rob = np.sort(rob[keep], axis=1).astype(np.int64)
    return np.unique(rob[:, 0] * n + rob[:, 1])


@kernel
def _touching_pairs(pos, reach, live, also, pairs):  # pragma: no cover
    """Mark ``live`` the robots of every pair of ``pairs`` whose spheres of radius ``reach`` (N,) meet, of
    the pairs with a live robot when ``also`` (the live robots before this pass) is given (non-empty)."""
    for q in range(pairs.shape[0]):
        i, j = pairs[q, 0], pairs[q, 1]
        if also.shape[0] and not (also[i] or also[j]):
            continue
        d0, d1, d2 = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1], pos[i, 2] - pos[j, 2]
        if np.sqrt((d0 * d0 + d1 * d1) + d2 * d2) <= (reach[i] + reach[j]) * (1.0 + 1e-9) + 1e-9:
            live[i] = True
            live[j] = True


@kernel
def _touching(pos, reach, live, also):  # pragma: no cover
    """:func:`_touching_pairs` over every pair that can meet (those within twice the largest reach)."""
    h = 0.0
    for i in range(reach.shape[0]):
        h = max(h, reach[i])
    _touching_pairs(pos, reach, live, also, near_pairs(pos, 2.0 * h * (1.0 + 1e-9) + 1e-9))


@kernel
def reach_bound(vel, radius, t, a_max):  # pragma: no cover
    """A bound on every robot's reach in :func:`live_kernel` (its sphere grown by its motion)."""
    top = 0.0
    for i in range(vel.shape[0]):
        speed = np.sqrt((vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]) + vel[i, 2] * vel[i, 2])
        top = max(top, (radius[i] + speed * t) + a_max * t * t)
    return top * (1.0 + 1e-9)


@kernel
def live_kernel(pos, vel, radius, floor_z, t, a_max, pairs, listed):  # pragma: no cover
    """:meth:`ContactFilter.live_mask`: (N,) robots at ``pos`` (N, 3) moving at ``vel`` (N, 3), each
    ``radius`` (N,) from its body origin to its farthest collision point, that may touch the floor at
    ``floor_z`` or another robot within ``t`` s at accelerations up to ``a_max``. With ``listed`` the
    first pass meets only ``pairs`` (P, 2), which must hold every pair within twice
    :func:`reach_bound` (a Verlet list's); else it finds the pairs itself. Each robot's answer is an OR
    over its pairs, so the order of the pairs changes nothing."""
    n = pos.shape[0]
    grow = a_max * t * t
    speed = np.empty(n)
    reach = np.empty(n)
    live = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        speed[i] = np.sqrt((vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1]) + vel[i, 2] * vel[i, 2])
        reach[i] = (radius[i] + speed[i] * t) + grow
        live[i] = pos[i, 2] - floor_z <= reach[i] * (1.0 + 1e-9) + 1e-9
    if n < 2:
        return live
    if listed:
        _touching_pairs(pos, reach, live, np.zeros(0, dtype=np.bool_), pairs)
    else:
        _touching(pos, reach, live, np.zeros(0, dtype=np.bool_))
    n_live, fastest = 0, -np.inf
    for i in range(n):
        if live[i]:
            n_live += 1
            fastest = max(fastest, speed[i])
    if 0 < n_live < n:
        kick = 2.0 * fastest + a_max * t
        pushed = reach.copy()
        for i in range(n):
            if live[i]:
                pushed[i] = reach[i] + kick * t
        _touching(pos, pushed, live, live.copy())
    return live


@kernel
def _differ(a, b) -> bool:  # pragma: no cover
    """Whether two masks of one shape differ (a numpy reduction's overhead is most of a small one's cost)."""
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return True
    return False


class ContactFilter:
    """Collision filtering for MuJoCo's broad phase: only robots that can touch something are tested.

    Every ``horizon`` physics steps, a robot whose collision geoms cannot reach the floor or another
    robot within the next ``horizon`` steps (bounding spheres grown by ``|v| T + a_max T^2``, which
    bounds the motion of a semi-implicit Euler step under any acceleration up to ``a_max``) has its
    geoms' and body's ``contype`` / ``conaffinity`` set to 0; the others keep their compiled values. A
    robot so filtered could not have made a contact (zero margins), so the motion and the contacts are
    exactly those of the unfiltered scene. It only switches on when robots' collision geoms all sit on
    their root bodies and the world's only collision geoms are flat planes (the arena's floor);
    otherwise :attr:`active` is False and :meth:`update` does nothing.
    """

    def __init__(self, model, geom_robot: np.ndarray, index, a_max: float, horizon: int = 10):
        import mujoco  # noqa: PLC0415

        self.model = model
        self.index = index  # the roots' index (bmo3d.sim.state): positions and velocities of the root bodies
        body_ids = np.asarray(index.body, dtype=int)
        self.n = len(body_ids)
        self.horizon = int(horizon)
        self.a_max = float(a_max)
        geom_robot = np.asarray(geom_robot)
        coll = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        self.geoms = np.flatnonzero(coll & (geom_robot >= 0))
        self.owner = geom_robot[self.geoms]
        # the world's geoms that can touch a robot's (MuJoCo's contype / conaffinity test): a Bflybot's
        # floor is no contact (its traction is its driver's), a waterbot's water no geom at all
        ct = int(np.bitwise_or.reduce(model.geom_contype[self.geoms])) if len(self.geoms) else 0
        ca = int(np.bitwise_or.reduce(model.geom_conaffinity[self.geoms])) if len(self.geoms) else 0
        world = np.flatnonzero(
            coll & (geom_robot < 0) & (((model.geom_contype & ca) != 0) | ((model.geom_conaffinity & ct) != 0))
        )
        planes = all(
            model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
            and model.geom_bodyid[g] == 0
            and np.allclose(model.geom_quat[g], [1, 0, 0, 0])
            and model.geom_margin[g] == 0
            for g in world
        )
        on_root = bool(np.all(model.geom_bodyid[self.geoms] == body_ids[self.owner]))
        margins = bool(np.all(model.geom_margin[self.geoms] == 0))
        self.active = bool(
            self.n >= 1
            and len(self.geoms)
            and planes
            and on_root
            and margins
            and model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
        )
        self.floor_z = float(np.max(model.geom_pos[world, 2])) if len(world) else -np.inf
        reach = np.linalg.norm(model.geom_pos[self.geoms], axis=1) + model.geom_rbound[self.geoms]
        self.radius = np.zeros(self.n)
        np.maximum.at(self.radius, self.owner, reach)  # (N,) body origin to the farthest collision point
        self.bodies = body_ids
        self.ct0, self.ca0 = model.geom_contype[self.geoms].copy(), model.geom_conaffinity[self.geoms].copy()
        self.bt0, self.ba0 = model.body_contype[body_ids].copy(), model.body_conaffinity[body_ids].copy()
        self.live = np.ones(self.n, dtype=bool)  # robots tested by the broad phase now
        self._none_live = self.n == 0
        self._countdown = 0
        self._qpos = self._qvel = None
        self._near = NearPairs(skin=1.0)  # the pairs within twice the reach, listed again as robots move

    def live_mask(self, pos: np.ndarray, vel: np.ndarray, dt: float) -> np.ndarray:
        """(N,) robots that may touch the floor or another robot within ``horizon`` steps of ``dt``.

        First the robots whose grown spheres reach the floor or each other; those may collide and be
        pushed, at most to the sum of their speed and twice the fastest such robot's speed (soft,
        damped contacts do not bounce faster than the bodies met), so their spheres grow by that too
        and any robot they reach is tested as well (:func:`live_kernel`)."""
        pos = np.ascontiguousarray(pos, dtype=float)
        vel = np.ascontiguousarray(vel, dtype=float)
        t = self.horizon * dt
        h = reach_bound(vel, self.radius, t, self.a_max)
        pairs = self._near(pos, 2.0 * h * (1.0 + 1e-9) + 1e-9)  # a Verlet list: robots move little between refreshes
        return live_kernel(pos, vel, self.radius, self.floor_z, t, self.a_max, pairs, True)

    def apply(self, live: np.ndarray) -> None:
        if live.shape == self.live.shape and not _differ(live, self.live):  # the model filters so already
            return
        m, on = self.model, live[self.owner]
        m.geom_contype[self.geoms] = np.where(on, self.ct0, 0)
        m.geom_conaffinity[self.geoms] = np.where(on, self.ca0, 0)
        m.body_contype[self.bodies] = np.where(live, self.bt0, 0)
        m.body_conaffinity[self.bodies] = np.where(live, self.ba0, 0)
        self.live = live
        self._none_live = not live.any()

    def begin(self, data) -> None:
        """Call at the start of a batch of steps: a state changed from outside since :meth:`end`
        (robots moved or given velocities by hand) refreshes the filter at the next step."""
        if (
            self._qpos is None
            or self._qvel is None
            or not (np.array_equal(self._qpos, data.qpos) and np.array_equal(self._qvel, data.qvel))
        ):
            self._countdown = 0

    def end(self, data) -> None:
        if self.active:
            self._qpos, self._qvel = data.qpos.copy(), data.qvel.copy()

    def quiet_steps(self) -> int:
        """How many coming steps make no contact and need no refresh: none while any robot is tested."""
        return max(self._countdown, 0) if self.active and self._none_live else 0

    def skip(self, k: int) -> None:
        """``k`` steps made without :meth:`before_step` (at most :meth:`quiet_steps`)."""
        self._countdown -= k

    def before_step(self, data, dt: float) -> None:
        """Call before each ``mj_step1``: refreshes the filter every ``horizon`` steps."""
        if not self.active:
            return
        if self._countdown <= 0:
            self.apply(self.live_mask(self.index.positions(data), self.index.velocities(data), dt))
            self._countdown = self.horizon
        self._countdown -= 1


def contact_filter_for(driver, model, geom_robot: np.ndarray, index) -> ContactFilter | None:
    """The broad-phase filter of a scene whose robots ``driver`` drives, or None where there is none:
    the driver gives no motion bound, says ``contact_filter = False`` (it does not pay), or the filter
    has nothing to leave out (:attr:`ContactFilter.active`)."""
    bound = getattr(driver, "accel_bound", None) if getattr(driver, "contact_filter", True) else None
    cf = None if bound is None else ContactFilter(model, geom_robot, index, bound())
    return cf if cf is not None and cf.active else None
