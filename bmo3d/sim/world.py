"""The World: one compiled scene of N robots of one kind, its controllers, and the narrow interface the
runner, the viewer and the MAVLink layer use. The kind's driver is chosen once, at construction."""

from __future__ import annotations

import mujoco
import numpy as np

from bmo3d.core.cells import NearPairs
from bmo3d.core.jit import kernel
from bmo3d.safety.layer import BarrierCfg, Fence, barrier_filter, min_pairwise_distance
from bmo3d.sim.kinds import KINDS, PHYSICAL, kind_spec
from bmo3d.sim.physics_cfg import PhysicsCfg
from bmo3d.sim.scene import Scene
from bmo3d.sim.separation import ContactFilter, contact_filter_for, contact_pairs, spread_targets
from bmo3d.sim.state import LazyRootState, RootState

#: The default safety radius of each physical kind (m), from its record in :mod:`bmo3d.sim.kinds`.
MIN_SEPARATION = {name: KINDS[name].min_separation for name in PHYSICAL}
#: A robot the safety layer has held still this long (s) is as close to its target as it can get.
HELD_AS_ARRIVED_S = 1.0
_EVENT_GAP_S = 0.5  # a pair touching again within this time of its last contact is the same collision


@kernel
def _hold(u, changed, rest_speed, dt, held_s):  # pragma: no cover
    """``held_s`` (N,) in place: ``dt`` longer for robots the safety layer holds still (``changed`` and
    slower than ``rest_speed``), 0 for the others."""
    for i in range(u.shape[0]):
        s2 = 0.0
        for k in range(u.shape[1]):
            s2 += u[i, k] * u[i, k]
        held_s[i] = held_s[i] + dt if changed[i] and np.sqrt(s2) < rest_speed else 0.0


class World:
    """N robots of one kind in one MuJoCo scene. Build it with :func:`build_world`."""

    def __init__(
        self,
        scene: Scene,
        yaw0: np.ndarray,
        min_separation: float | None = None,
        safety: bool = True,
        fence: Fence | None = None,
        physics: PhysicsCfg | None = None,
        seed: int = 0,
    ):
        self.kind = scene.kind
        self.kind_rec = spec = kind_spec(scene.kind)  # what this kind is: ask it, not the name
        safety_spec = spec.safety
        if safety_spec is None:
            raise ValueError(f"a World holds robots of a physical kind ({', '.join(PHYSICAL)}), not {self.kind!r}")
        self._setup_physics(scene)
        self.min_separation = safety_spec.min_separation if min_separation is None else float(min_separation)
        self.planar = spec.planar
        st = self.state()
        self.driver.reset(st, yaw0)
        self.physics = physics or PhysicsCfg()
        self.effects = None  # the aerodynamic effects (bmo3d.sim.effects), when the physics asks for any
        if self.physics.any:
            from bmo3d.sim.effects import Effects  # noqa: PLC0415

            self.effects = Effects(self.physics, spec, self.driver, self.n, self.dt, seed)
        self._enabled = np.ones(self.n, dtype=bool)
        self.targets = st.pos_w.copy()  # (N, 3) as asked
        self.targets_adjusted = st.pos_w.copy()  # (N, 3) after separation
        self.safety = bool(safety)  # the safety layer between targets and controllers
        self._every = safety_spec.every
        # keep the robots inside the fence too (world frame); a unicycle's control point off its axle
        # may stand that much beyond it while its robot is inside
        offset = abs(getattr(self.driver.p, "control_offset", 0.0))
        self.fence = None if fence is None else fence.grown(2 * offset)
        # with downwash, the kind's ellipsoid (its aspect kept for another min_separation)
        vertical = safety_spec.vertical_separation if self.physics.downwash else None
        self.barrier = BarrierCfg(
            radius=self.min_separation,
            gamma=safety_spec.gamma,
            dt=safety_spec.every * self.dt,
            v_max=self.driver.point_speed_limit(),
            vertical_radius=None if vertical is None else self.min_separation * vertical / safety_spec.min_separation,
        )
        self._guard = np.zeros(self.n, dtype=bool)  # robots flying the safety layer's command
        self._held_s = np.zeros(self.n)  # how long each robot has been held still by the safety layer
        self._refilter = True
        self._pts_prev, self._pts_t = None, 0.0  # control points at the last filter update
        self._v_safe = np.zeros((self.n, 3))
        self._safety_pairs = NearPairs()  # the safety layer's close pairs, listed again only as robots move
        self.min_distance = np.inf  # smallest centre distance between two enabled robots seen (m; with
        # downwash, in the ellipsoid's metric: min_separation is its surface)
        self._steps = 0
        self._pairs = np.zeros(0, dtype=np.int64)  # pairs in contact after the latest step
        self._seen = np.zeros(0, dtype=np.int64)  # sorted pair codes ever in contact ...
        self._seen_step = np.zeros(0, dtype=np.int64)  # ... and the step they last were
        self.collision_events = 0  # cumulative count of collisions (see _update_collisions)

    def _setup_physics(self, scene: Scene) -> None:
        """The MuJoCo side: the model and its data (forward once), the roots' index and the driver."""
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(self.model)
        self.n = scene.n
        self.dt = float(self.model.opt.timestep)
        self.robot_body_ids = scene.root_body_ids.copy()  # (N,)
        self.look = scene.look  # the scene as it looks, for what draws it or casts rays at it
        mujoco.mj_forward(self.model, self.data)
        self._idx = scene.root_index(self.data)
        self.driver = self.kind_rec.driver_class()(scene, self.dt)

    def mujoco_parts(self) -> list[tuple[mujoco.MjModel, mujoco.MjData]]:
        """Every (model, data) this world steps: one here (a sharded world has several)."""
        return [(self.model, self.data)]

    # --- state -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def enabled(self) -> np.ndarray:
        return self._enabled

    @enabled.setter
    def enabled(self, mask) -> None:
        mask = np.asarray(mask, dtype=bool)
        self._enabled = np.broadcast_to(mask, (self.n,)).copy()

    def state(self) -> RootState:
        """Root state of every robot now (from qpos, valid between steps)."""
        return self._idx.read_qpos(self.data)

    def positions(self) -> np.ndarray:
        """(N, 3) true positions of the robots' root bodies, world ENU metres."""
        return self._idx.positions(self.data)

    def velocities(self) -> np.ndarray:
        """(N, 3) world-frame velocities of the root bodies."""
        return self._idx.velocities(self.data)

    def yaws(self) -> np.ndarray:
        """(N,) yaw of each robot's body x axis about world z, radians."""
        return self._idx.yaws(self.data)

    # --- commands ------------------------------------------------------------------------------
    def set_targets(self, targets) -> None:
        """(N, 3) world waypoints; z is ignored for ground and water robots. Targets closer than
        ``min_separation`` are spread apart (see ``targets_adjusted``)."""
        t = np.array(targets, dtype=float).reshape(self.n, 3)
        st = self.state()
        if self.planar:
            t[:, 2] = st.pos_w[:, 2]
        self.targets = t
        # targets a little farther apart than the safety radius, so that robots can reach them
        k = self.barrier.stretch(3)  # spread in the safety layer's metric (an ellipsoid's, with downwash)
        self.targets_adjusted = spread_targets(t * k, st.pos_w * k, self.barrier.radius * 1.1, self.planar) / k
        self.driver.on_targets(st, self.targets_adjusted)
        self._refilter = True  # new targets, new nominal velocities: check them before the first step

    def takeoff(self, altitude: float | None = None) -> None:
        """Kinds that fly: target straight above the current position at ``altitude`` (``hover_altitude``)."""
        if not self.kind_rec.flies:
            raise AttributeError(f"{self.kind}s do not fly; takeoff() is for kinds that do")
        t = self.positions().copy()
        t[:, 2] = self.kind_rec.hover_altitude if altitude is None else altitude
        self.set_targets(t)

    def set_turret(self, angles) -> None:
        """Bflybots: (N,) stepper angles (rad, relative to the chassis) for the LDR turret."""
        self._need("bflybot")
        self.driver.turret_cmd = np.broadcast_to(np.asarray(angles, dtype=float), (self.n,)).copy()

    def ldr_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Bflybots: ((N, 3) LDR positions, (N, 3) unit viewing directions), world frame, as of the last step."""
        self._need("bflybot")
        return self.driver.ldr_pose_w(self.data)

    def _need(self, kind: str) -> None:
        if self.kind != kind:
            raise AttributeError(f"defined for {kind}s only, this world holds {self.kind}s")

    def set_source_positions(self, positions) -> None:
        """(K, 3) new positions of the source markers (mocap bodies)."""
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        self.data.mocap_pos[self.scene.source_mocap_ids] = p

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps, running the controllers before each one."""
        m, d, idx = self.model, self.data, self._idx
        step1, step2, control, every = mujoco.mj_step1, mujoco.mj_step2, self.driver.control, self._every
        effects = self.effects
        cf = self.__dict__.get("_contact_filter", False)  # broad-phase filtering, built at the first step
        if cf is False:
            self._contact_filter = cf = contact_filter_for(self.driver, m, self.scene.geom_robot, idx)
        if cf is not None:
            cf.begin(d)
        # between events (the controllers' and the safety layer's periods, the effects' updates, the
        # contact filter's refresh) a driver that can coasts through the steps in one compiled call
        coast = getattr(self.driver, "coast", None) if cf is not None else None
        filters = [] if cf is None else [cf]
        periods = () if coast is None else (every, self.driver.period) + (() if effects is None else (effects.every,))
        left = int(n)
        while left > 0:
            k = 0 if coast is None else self._coast_steps(left, filters, periods)
            if k > 0 and coast is not None and coast(m, d, k):
                self._coasted(filters, k)
                left -= k
                continue
            if cf is not None:
                cf.before_step(d, self.dt)
            step1(m, d)  # kinematics of the current state: xpos / xmat are now current
            st = idx.read_lazy(d)  # fields gathered when first used, all before mj_step2
            if self._refilter or self._steps % every == 0:
                self._refilter = False
                self._guard_step(st)
            if effects is not None:  # the effects' forces, which the controller's step adds to its wrench
                effects.apply(d, st, self._steps)
            control(d, st, self.targets_adjusted, self._enabled, self._guard, self._v_safe, self._steps)
            step2(m, d)
            self._steps += 1
            left -= 1
            if d.ncon or len(self._pairs):
                self._update_collisions()
        if cf is not None:
            cf.end(d)

    def _coast_steps(self, left: int, filters: list[ContactFilter], periods: tuple[int, ...]) -> int:
        """How many of the next ``left`` steps the drivers may coast through (:meth:`step`): none while
        the safety layer is due, robots touch or a contact filter tests a robot; else up to the next
        multiple of each of ``periods`` (the loops' events) and each filter's next refresh."""
        if self._refilter or len(self._pairs):
            return 0
        return min(left, *(cf.quiet_steps() for cf in filters), *((-self._steps) % p for p in periods))

    def _coasted(self, filters: list[ContactFilter], k: int) -> None:
        """``k`` steps made by the drivers' coasting: the filters and the step count move on."""
        for cf in filters:
            cf.skip(k)
        self._steps += k

    def _guard_step(self, st: RootState | LazyRootState) -> None:
        """The safety layer: robots whose nominal velocity is at risk fly its safe one for a period."""
        on = self._enabled
        pts, v_nom = self._guard_inputs(st)
        if not self.safety:
            if on.sum() >= 2:
                self.min_distance = min(self.min_distance, min_pairwise_distance(self._metric(pts[on])))
            return
        assert v_nom is not None
        # how each control point is moving on its own (robots not commanded still coast or turn)
        t = self.time
        drift = (
            (pts - self._pts_prev) / (t - self._pts_t)
            if self._pts_prev is not None and t > self._pts_t
            else np.zeros_like(pts)
        )
        self._pts_prev, self._pts_t = pts.copy(), t
        out = barrier_filter(
            pts, v_nom[:, : pts.shape[1]], self.barrier, self.fence, active=on, drift=drift, near=self._safety_pairs
        )
        self._guard = out.changed
        self._v_safe[:, : pts.shape[1]] = out.u
        _hold(out.u, out.changed, self.barrier.rest_speed, self.barrier.dt, self._held_s)
        if on.all():
            self.min_distance = min(self.min_distance, out.min_distance)
        elif on.sum() >= 2:
            self.min_distance = min(self.min_distance, min_pairwise_distance(self._metric(pts[on])))

    def _guard_inputs(self, st: RootState | LazyRootState) -> tuple[np.ndarray, np.ndarray | None]:
        """The safety layer's control points (N, D) and, with the layer on, the nominal velocities (N, 3)."""
        pts = self.driver.control_points(st)
        return pts, self.driver.nominal_velocity(self.data, st, self.targets_adjusted) if self.safety else None

    def _metric(self, pts: np.ndarray) -> np.ndarray:
        """Points in the safety layer's metric (z stretched when it keeps ellipsoids)."""
        return pts * self.barrier.stretch(pts.shape[1])

    # --- observations --------------------------------------------------------------------------
    def arrived(self, tol: float) -> np.ndarray:
        """(N,) within ``tol`` of the (adjusted) target and nearly at rest (Bflybots: drive finished),
        or held still by the safety layer for :data:`HELD_AS_ARRIVED_S` (it cannot get closer)."""
        return self.driver.arrived(self._idx.read_qpos_lazy(self.data), self.targets_adjusted, float(tol)) | (
            self._held_s >= HELD_AS_ARRIVED_S
        )

    def _update_collisions(self) -> None:
        """A collision event is a pair coming into contact after more than ``_EVENT_GAP_S`` apart."""
        pairs = self._contact_codes()
        self._pairs = pairs
        if len(pairs) == 0:
            return
        k = np.searchsorted(self._seen, pairs)
        if len(self._seen):
            known = (k < len(self._seen)) & (self._seen[np.minimum(k, len(self._seen) - 1)] == pairs)
        else:
            known = np.zeros(len(pairs), dtype=bool)
        gap = self._steps - self._seen_step[k[known]]
        self.collision_events += int(np.count_nonzero(~known) + np.count_nonzero(gap * self.dt > _EVENT_GAP_S))
        self._seen_step[k[known]] = self._steps
        if not known.all():
            codes = np.concatenate([self._seen, pairs[~known]])
            steps = np.concatenate([self._seen_step, np.full(np.count_nonzero(~known), self._steps)])
            order = np.argsort(codes)
            self._seen, self._seen_step = codes[order], steps[order]

    def _contact_codes(self) -> np.ndarray:
        """Sorted codes ``i * n + j`` of the robot pairs in contact now (MuJoCo's contact list)."""
        return contact_pairs(self.data, self.scene.geom_robot, self.n)

    def count_collisions(self) -> int:
        """Robot pairs in contact after the latest step. ``collision_events`` counts collisions
        cumulatively: a pair coming into contact, or touching again after more than 0.5 s apart."""
        return int(len(self._pairs))

    def thrust(self) -> np.ndarray:
        """(N,) total rotor thrust of each drone (a kind that flies), newtons."""
        if not self.kind_rec.flies:
            raise AttributeError(f"{self.kind}s have no rotors; thrust() is for kinds that fly")
        return self.driver.rotor_thrust().sum(axis=1)

    def battery_charge(self) -> np.ndarray | None:
        """(N,) each robot's remaining battery charge (a fraction), or None without ``[physics.battery]``."""
        return None if self.effects is None else self.effects.charge()
