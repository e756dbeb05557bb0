"""Swarms larger than one MuJoCo model compiles well: the robots split into shards, one model each.

MuJoCo's compiler costs O(bodies x dofs) (``mj_setConst`` computes every body's and dof's inverse
weight with dense rows over all dofs: 0.7 s at 1 000 free bodies with a child each, 2.8 s at 2 000),
so a world of more than :data:`~bmo3d.sim.sizing.SHARD_ABOVE` robots is built as several compiled
scenes of at most :data:`~bmo3d.sim.sizing.SHARD_ROBOTS`, each a compact patch of the plane (few
neighbours sit in different shards). They are stepped one after
another, under one safety layer over the whole swarm (its screen and QP see every robot), with each
shard's own driver and contact filter. While no robots touch, a robot moves bit for bit as in one
model (its dynamics are its own tree's; a test checks it).

What a shard does not have: robots in different shards do not collide physically (MuJoCo never sees
them together). Their contacts are found geometrically at every safety-layer update: pairs of robots
in different shards whose collision geoms' bounding spheres overlap are tested exactly in a model of
two robots (MuJoCo's own collision test, the same geoms) and count as contacts
(``collision_events``) but push nothing. The source markers live in the first shard; mocap-less
queries (positions, the LDR poses, thrust) join the shards' answers in the mission's robot order.
A sharded world has no single ``model`` / ``data`` (MuJoCo rays for occlusion, the viewer and the
MAVLink bridge need one); :meth:`World.mujoco_parts` lists the shards'.
"""

from __future__ import annotations

import os
from dataclasses import fields
from typing import Any, cast

import mujoco
import numpy as np

from bmo3d.core.cells import near_pairs
from bmo3d.core.jit import kernel
from bmo3d.sim import world as _world
from bmo3d.sim.arena import ArenaSpec, SourceMarker
from bmo3d.sim.physics_cfg import PhysicsCfg
from bmo3d.sim.scene import Scene, build_scene
from bmo3d.sim.separation import ContactFilter, contact_filter_for, contact_pairs
from bmo3d.sim.sizing import SHARD_ABOVE
from bmo3d.sim.state import RootState

_STATE_FIELDS = tuple(f.name for f in fields(RootState))
#: Threads that step the shards (each shard's ``mj_step1``, then its controllers and ``mj_step2``; MuJoCo
#: and the kernels release the GIL) at once: the same bits on any count (``ShardedWorld.threads`` sets
#: one world's). Two where the process may use two cores: on a quiet 2-core machine two threads took
#: 0.80 / 0.85 of one's wall time a step at 3 000 / 10 000 Bflybots and 0.73 / 0.68 for waterbots
#: (``python scripts/scale_step_cpu.py KIND N --compare threads``, docs/scale.md).
SHARD_THREADS = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
_NEAR_HORIZON = 20  # physics steps between two listings of the cross-shard pairs that may touch


def shard_members(pos_xy: np.ndarray, size: int) -> list[np.ndarray]:
    """Robot indices of each shard (sorted): ``ceil(N / size)`` shards of nearly equal counts, each a
    compact patch of the plane (columns along x, each cut along y)."""
    n = len(pos_xy)
    k = -(-n // size)
    cols = max(1, int(round(np.sqrt(k))))
    per_col = [k // cols + (1 if c < k % cols else 0) for c in range(cols)]
    by_x = np.argsort(pos_xy[:, 0], kind="stable")
    bounds = np.round(np.cumsum([0, *per_col]) * n / k).astype(int)
    out = []
    for c in range(cols):
        col = by_x[bounds[c] : bounds[c + 1]]
        col = col[np.argsort(pos_xy[col, 1], kind="stable")]
        out += [np.sort(part) for part in np.array_split(col, per_col[c])]
    return out


class ShardData:
    """Stands for the shards' MjData where the World passes its ``data`` on (a driver's ``data``
    argument becomes each shard's own); ``time`` is the first shard's (they step together)."""

    def __init__(self, parts: list):
        self.parts = parts

    @property
    def time(self) -> float:
        return float(self.parts[0].time)


class _Join:
    """Splits arguments per shard and joins the shards' answers in the mission's robot order."""

    def __init__(self, members: list[np.ndarray], n: int):
        self.members, self.n = members, n

    def part(self, a, k: int) -> Any:
        if isinstance(a, (ShardData, JoinedState)):
            return a.parts[k]
        if isinstance(a, RootState):
            return RootState(*(getattr(a, f)[self.members[k]] for f in _STATE_FIELDS))
        if isinstance(a, np.ndarray) and a.ndim and a.shape[0] == self.n:
            return a[self.members[k]]
        return a

    def join(self, outs: list) -> Any:
        o0 = outs[0]
        if isinstance(o0, tuple):
            return tuple(self.join([o[i] for o in outs]) for i in range(len(o0)))
        if isinstance(o0, np.ndarray) and o0.ndim and o0.shape[0] == len(self.members[0]):
            out = np.empty((self.n, *o0.shape[1:]), dtype=np.result_type(*outs))
            for m, o in zip(self.members, outs, strict=True):
                out[m] = o
            return out
        return o0  # the same for every shard (a speed limit, the parameters), or None


class JoinedState:
    """The fields of :class:`~bmo3d.sim.state.RootState` of the whole swarm, joined from the shards'
    (lazy) states the first time each is read."""

    def __init__(self, parts: list, join: _Join):
        self.parts, self._join, self._cache = parts, join, {}

    def __getattr__(self, name: str):
        if name not in _STATE_FIELDS:
            raise AttributeError(name)
        cache = self.__dict__["_cache"]
        if name not in cache:
            cache[name] = self._join.join([getattr(p, name) for p in self.parts])
        return cache[name]


class ShardedIndex:
    """The roots' index over the shards: what :class:`~bmo3d.sim.state.RootIndex` reads, joined."""

    def __init__(self, parts: list, join: _Join):
        self.parts, self._join = parts, join

    def _each(self, name: str, data: ShardData):
        return self._join.join([getattr(i, name)(d) for i, d in zip(self.parts, data.parts, strict=True)])

    def positions(self, data: ShardData) -> np.ndarray:
        return self._each("positions", data)

    def velocities(self, data: ShardData) -> np.ndarray:
        return self._each("velocities", data)

    def yaws(self, data: ShardData) -> np.ndarray:
        return self._each("yaws", data)

    def omega_b(self, data: ShardData) -> np.ndarray:
        return self._each("omega_b", data)

    def read_qpos(self, data: ShardData) -> RootState:
        parts = [i.read_qpos(d) for i, d in zip(self.parts, data.parts, strict=True)]
        return RootState(*(self._join.join([getattr(p, f) for p in parts]) for f in _STATE_FIELDS))

    def read_qpos_lazy(self, data: ShardData) -> JoinedState:
        return JoinedState([i.read_qpos_lazy(d) for i, d in zip(self.parts, data.parts, strict=True)], self._join)

    def read(self, data: ShardData) -> RootState:
        parts = [i.read(d) for i, d in zip(self.parts, data.parts, strict=True)]
        return RootState(*(self._join.join([getattr(p, f) for p in parts]) for f in _STATE_FIELDS))

    def read_lazy(self, data: ShardData) -> JoinedState:
        return JoinedState([i.read_lazy(d) for i, d in zip(self.parts, data.parts, strict=True)], self._join)


class ShardedDriver:
    """The shards' drivers as one: a call runs on every shard with its share of the arguments (arrays
    over the swarm, states, ``data``) and joins the answers; setting an array over the swarm sets each
    driver's share. :attr:`drivers` are the shards' own (the world's step calls their ``control``)."""

    drivers: list

    def __init__(self, drivers: list, join: _Join):
        self.__dict__.update(drivers=drivers, _join=join)

    def __getattr__(self, name: str):
        drivers, join = self.__dict__["drivers"], self.__dict__["_join"]
        a0 = getattr(drivers[0], name)
        if not callable(a0):
            return join.join([getattr(d, name) for d in drivers])

        def each(*args):
            return join.join([getattr(d, name)(*(join.part(a, k) for a in args)) for k, d in enumerate(drivers)])

        return each

    def __setattr__(self, name: str, value) -> None:
        join = self.__dict__["_join"]
        for k, d in enumerate(self.__dict__["drivers"]):
            setattr(d, name, np.array(join.part(np.asarray(value), k)) if isinstance(value, np.ndarray) else value)


class ShardedWorld(_world.World):
    """A :class:`~bmo3d.sim.world.World` whose robots live in several MuJoCo models (see the module)."""

    def __init__(
        self,
        scenes: list[Scene],
        members: list[np.ndarray],
        yaw0: np.ndarray,
        min_separation: float | None = None,
        safety: bool = True,
        fence=None,
        physics: PhysicsCfg | None = None,
        seed: int = 0,
        threads: int | None = None,
    ):
        if physics is not None and physics.any:
            raise ValueError(
                f"the [physics] effects are for swarms of at most {SHARD_ABOVE} robots (one MuJoCo model); "
                f"this one has {sum(s.n for s in scenes)}"
            )
        self.scenes, self.members = scenes, members
        super().__init__(scenes[0], yaw0, min_separation=min_separation, safety=safety, fence=fence, seed=seed)
        self.shard_of = np.empty(self.n, dtype=np.int64)  # each robot's shard and its index there
        self.local = np.empty(self.n, dtype=np.int64)
        for k, m in enumerate(members):
            self.shard_of[m], self.local[m] = k, np.arange(len(m))
        self._cross = np.zeros(0, dtype=np.int64)  # cross-shard pairs in contact at the last check
        self._near = np.zeros((0, 2), dtype=np.int64)  # cross-shard pairs that may touch before ...
        self._near_until = -1  # ... this step
        self._probe = _Probe(self.kind)
        # (n_k, G) each shard's robots' collision geoms (the same G a robot), their bounding radii (G,)
        self._geoms = [_robot_geoms(sc) for sc in scenes]
        self._rbound = scenes[0].model.geom_rbound[self._geoms[0][0]] if scenes[0].n else np.zeros(0)
        self._filters: list[ContactFilter | None] | None = None
        self._order = np.concatenate(members)  # the robots in shard order, and where each shard's begin
        self._cuts = np.cumsum([0, *(len(m) for m in members)])
        self._by_shard: list = [None] * 4  # targets, enabled, guard, v_safe in shard order
        self._shared_targets = None
        self.threads = SHARD_THREADS if threads is None else max(1, int(threads))
        self._pool = None

    @property
    def model(self):  # noqa: D102
        raise AttributeError(
            f"a world of {self.n} robots in {len(self.scenes)} MuJoCo shards has no single model "
            "(bmo3d.sim.shards; World.mujoco_parts lists the shards')"
        )

    @property
    def look(self):  # noqa: D102
        return self.model  # no single model to look at either

    def _setup_physics(self, scene: Scene) -> None:
        self.scene = scene  # the first shard's: its source markers
        self.n = sum(s.n for s in self.scenes)
        self.dt = float(scene.model.opt.timestep)
        self.datas = [mujoco.MjData(s.model) for s in self.scenes]
        for s, d in zip(self.scenes, self.datas, strict=True):
            mujoco.mj_forward(s.model, d)
        self.data = ShardData(self.datas)
        join = _Join(self.members, self.n)
        self._idx = ShardedIndex([s.root_index(d) for s, d in zip(self.scenes, self.datas, strict=True)], join)
        cls = self.kind_rec.driver_class()
        self.driver = ShardedDriver([cls(s, self.dt) for s in self.scenes], join)

    def mujoco_parts(self) -> list[tuple[mujoco.MjModel, mujoco.MjData]]:
        return [(s.model, d) for s, d in zip(self.scenes, self.datas, strict=True)]

    def set_source_positions(self, positions) -> None:
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        self.datas[0].mocap_pos[self.scene.source_mocap_ids] = p

    def _contact_filters(self) -> list[ContactFilter | None]:
        if self._filters is None:
            self._filters = [
                contact_filter_for(drv, s.model, s.geom_robot, idx)
                for drv, s, idx in zip(self.driver.drivers, self.scenes, self._idx.parts, strict=True)
            ]
        return self._filters

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of every shard, the controllers before each one."""
        mj = _world.mujoco  # the module as the World sees it (the bench times its two halves)
        step1, step2, every = mj.mj_step1, mj.mj_step2, self._every
        models = [s.model for s in self.scenes]
        parts = list(zip(models, self.datas, self._idx.parts, self._contact_filters(), strict=True))
        drivers = self.driver.drivers
        for _, d, _, cf in parts:
            if cf is not None:
                cf.begin(d)
        self._share(command=False)  # targets or the enabled robots may have changed since the last batch
        dt, halves = self.dt, self._halves(list(enumerate(parts)))  # (shard index, its part), by thread
        states: list = []  # this step's lazy states (rebound each step: the closures read the latest)

        def first(half):
            for _, (m, d, _, cf) in half:
                if cf is not None:
                    cf.before_step(d, dt)
                step1(m, d)

        def second(half):  # each shard's controllers, then its step (both free of the GIL)
            for k, (m, d, _, _) in half:
                drivers[k].control(d, states[k], *self._shares[k], self._steps)
                step2(m, d)

        # between events every shard's drones coast on their thread (one hand-over, not two a step)
        filters = [cf for *_, cf in parts if cf is not None]
        coast = all(hasattr(drv, "coast") for drv in drivers) and len(filters) == len(parts)
        periods = (every, drivers[0].period) if coast else ()

        def glide(half, k):
            for i, (m, d, _, _) in half:
                drivers[i].coast(m, d, k)

        left = int(n)
        while left > 0:
            k = self._coast_steps(left, filters, periods) if coast else 0
            if k > 0 and all(drv.coasts(d) for drv, (_, d, _, _) in zip(drivers, parts, strict=True)):
                self._both(lambda half, k=k: glide(half, k), halves)
                self._coasted(filters, k)
                left -= k
                continue
            left -= 1
            self._both(first, halves)
            states = [idx.read_lazy(d) for _, d, idx, _ in parts]
            check = self._refilter or self._steps % every == 0
            if check:
                self._refilter = False
                self._guard_step(cast(RootState, JoinedState(states, self._idx._join)))
                self._share()
            self._both(second, halves)
            self._steps += 1
            if check:
                self._cross = self._cross_contacts()
            if check or len(self._pairs) or any(d.ncon for d in self.datas):
                self._update_collisions()
        for _, d, _, cf in parts:
            if cf is not None:
                cf.end(d)

    def _halves(self, parts: list) -> list[list]:
        """The shards in :data:`SHARD_THREADS` groups of about equal robots (one: all in this thread)."""
        if self.threads < 2 or len(parts) < 2:
            return [parts]
        if self._pool is None:
            from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

            self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="bmo3d-shard")
        cut = np.linspace(0, len(parts), self.threads + 1).round().astype(int)
        return [parts[a:b] for a, b in zip(cut[:-1], cut[1:], strict=True)]

    def _both(self, fn, halves: list[list]) -> None:
        """``fn(group)`` for every group, the first here and the others on the pool's threads (MuJoCo's
        step functions release the GIL: the shards step in parallel)."""
        if len(halves) == 1:
            fn(halves[0])
            return
        assert self._pool is not None
        futures = [self._pool.submit(fn, h) for h in halves[1:]]
        fn(halves[0])
        for f in futures:
            f.result()

    def _guard_inputs(self, st) -> tuple[np.ndarray, np.ndarray | None]:
        """The safety layer's inputs, each shard's from its own driver, placed in the swarm's order
        (``st`` is the step's :class:`JoinedState`: each shard's lazy state). On this thread: the
        drivers' calls are mostly Python, so a second thread only waits for the GIL (measured: 2.05
        against 1.30 ms at 10 000 Bflybots)."""
        if not isinstance(st, JoinedState):
            return super()._guard_inputs(st)
        pts = v_nom = None
        for k, (drv, m, state) in enumerate(zip(self.driver.drivers, self.members, st.parts, strict=True)):
            p = drv.control_points(state)
            if pts is None:
                pts = np.empty((self.n, p.shape[1]))
                v_nom = np.empty((self.n, 3)) if self.safety else None
            _place(pts, m, p)
            if v_nom is not None:
                _place(v_nom, m, drv.nominal_velocity(self.datas[k], state, self._shares[k][0]))
        assert pts is not None
        return pts, v_nom

    def _share(self, command: bool = True) -> None:
        """Each shard's share of the targets, the enabled robots and (``command``, after the safety
        layer's update) its command: views into copies in shard order, the targets gathered again
        only when they are new ones (the enabled robots always: they may be written in place)."""
        order, cuts = self._order, self._cuts
        if self._shared_targets is not self.targets_adjusted:
            self._shared_targets = self.targets_adjusted
            self._by_shard[0] = np.take(self.targets_adjusted, order, axis=0)
        self._by_shard[1] = self._enabled[order]
        if command or self._by_shard[2] is None:
            self._by_shard[2], self._by_shard[3] = self._guard[order], np.take(self._v_safe, order, axis=0)
        self._shares = [tuple(a[lo:hi] for a in self._by_shard) for lo, hi in zip(cuts[:-1], cuts[1:], strict=True)]

    def _contact_codes(self) -> np.ndarray:
        codes = [self._cross]
        for s, d, m in zip(self.scenes, self.datas, self.members, strict=True):
            c = contact_pairs(d, s.geom_robot, s.n)
            if len(c):
                i, j = m[c // s.n], m[c % s.n]
                codes.append(np.minimum(i, j) * self.n + np.maximum(i, j))
        return np.unique(np.concatenate(codes))

    def _cross_contacts(self) -> np.ndarray:
        """Codes of the pairs of robots in different shards whose geoms touch now (tested exactly).

        The pairs that may touch are listed for :data:`_NEAR_HORIZON` steps at once: bounding spheres
        grown by ``|v|max T + a_max T^2`` (the contact filter's motion bound; each step without one)."""
        if self._steps >= self._near_until:
            bound = getattr(self.driver.drivers[0], "accel_bound", None)
            t = _NEAR_HORIZON * self.dt if bound is not None else 0.0
            speed = float(np.linalg.norm(self.velocities(), axis=1).max()) if self.n else 0.0
            grow = speed * t + (bound() * t * t if bound is not None else 0.0)
            pairs = near_pairs(self.positions(), 2.0 * (self._probe.reach + grow) * (1.0 + 1e-9) + 1e-9)
            self._near = pairs[self.shard_of[pairs[:, 0]] != self.shard_of[pairs[:, 1]]] if len(pairs) else pairs
            self._near_until = self._steps + (_NEAR_HORIZON if bound is not None else 1)
            self._list_geoms()
        if len(self._near) == 0:
            return np.zeros(0, dtype=np.int64)
        gp = self._near_gp  # the listed robots' collision geoms' centres, as of mj_step1
        for d, (sel, geoms) in zip(self.datas, self._near_gather, strict=True):
            if len(sel):
                _gather_geoms(d.geom_xpos, geoms, sel, gp)
        spheres = _spheres_overlap(gp, *self._near_ij, self._rbound)
        hit = [p for p in self._near[spheres] if self._probe.touch(self, int(p[0]), int(p[1]))]
        if not hit:
            return np.zeros(0, dtype=np.int64)
        h = np.sort(np.asarray(hit, dtype=np.int64), axis=1)
        return np.unique(h[:, 0] * self.n + h[:, 1])

    def _list_geoms(self) -> None:
        """For the listed pairs: their robots' collision geoms in each shard, and each pair's two rows."""
        ids = np.unique(self._near)
        owner = self.shard_of[ids]
        self._near_gp = np.empty((len(ids), len(self._rbound), 3))
        self._near_gather = []
        for k, g in enumerate(self._geoms):
            sel = np.flatnonzero(owner == k)
            self._near_gather.append((sel, g[self.local[ids[sel]]]))
        self._near_ij = (np.searchsorted(ids, self._near[:, 0]), np.searchsorted(ids, self._near[:, 1]))


@kernel
def _place(out, rows, part):  # pragma: no cover
    """``out[rows] = part`` for (R, D) ``part`` (a kernel: a few times faster than numpy's row assignment)."""
    for q in range(len(rows)):
        for k in range(part.shape[1]):
            out[rows[q], k] = part[q, k]


@kernel
def _gather_geoms(geom_xpos, geoms, sel, out):  # pragma: no cover
    """``out[sel[q], g] = geom_xpos[geoms[q, g]]``: one shard's listed robots' geom centres."""
    for q in range(len(sel)):
        for g in range(geoms.shape[1]):
            for k in range(3):
                out[sel[q], g, k] = geom_xpos[geoms[q, g], k]


@kernel
def _spheres_overlap(gp, i, j, rbound):  # pragma: no cover
    """(P,) whether any geom of robot ``i[p]`` and any of ``j[p]`` have overlapping bounding spheres."""
    out = np.zeros(len(i), dtype=np.bool_)
    n_g = gp.shape[1]
    for p in range(len(i)):
        a, b = i[p], j[p]
        for ga in range(n_g):
            for gb in range(n_g):
                dx, dy, dz = gp[a, ga, 0] - gp[b, gb, 0], gp[a, ga, 1] - gp[b, gb, 1], gp[a, ga, 2] - gp[b, gb, 2]
                if np.sqrt(dx * dx + dy * dy + dz * dz) <= (rbound[ga] + rbound[gb]) * (1.0 + 1e-9) + 1e-9:
                    out[p] = True
    return out


def _robot_geoms(scene: Scene) -> np.ndarray:
    """(N, G) the collision geoms of each robot of ``scene``, in the robot MJCF's order."""
    m = scene.model
    coll = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
    g = np.flatnonzero(coll & (scene.geom_robot >= 0))
    g = g[np.argsort(scene.geom_robot[g], kind="stable")]
    return g.reshape(scene.n, -1)


class _Probe:
    """A model of two robots of the kind, where a pair from two shards is posed and MuJoCo's own
    collision test tells whether their geoms touch."""

    def __init__(self, kind: str):
        self.scene = build_scene(kind, 2, np.zeros((2, 3)), np.zeros(2), ArenaSpec(surface="water"))
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.nq = self.model.nq // 2  # each robot's joints are contiguous in qpos
        geoms = np.flatnonzero((self.model.geom_contype != 0) | (self.model.geom_conaffinity != 0))
        geoms = geoms[self.scene.geom_robot[geoms] == 0]
        mujoco.mj_kinematics(self.model, self.data)
        root = self.data.xpos[self.scene.root_body_ids[0]]
        far = np.linalg.norm(self.data.geom_xpos[geoms] - root, axis=1) + self.model.geom_rbound[geoms]
        self.reach = float(far.max()) if len(geoms) else 0.0  # root origin to the farthest collision point

    def touch(self, world: ShardedWorld, i: int, j: int) -> bool:
        q = self.data.qpos
        for slot, r in enumerate((i, j)):
            k = int(world.shard_of[r])
            adr = int(world.scenes[k].qpos_adr[world.local[r]])
            q[slot * self.nq : (slot + 1) * self.nq] = world.datas[k].qpos[adr : adr + self.nq]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        return len(contact_pairs(self.data, self.scene.geom_robot, 2)) > 0


def build_sharded(
    kind: str,
    frame_pos_w: np.ndarray,
    yaw0: np.ndarray,
    arena: ArenaSpec,
    markers: list[SourceMarker],
    dt: float | None,
    payload: float,
    size: int,
    **kw,
) -> ShardedWorld:
    """A :class:`ShardedWorld` of the robots at ``frame_pos_w`` (their attachment frames), ``size`` a shard
    at most; the source markers in the first shard."""
    members = shard_members(frame_pos_w[:, :2], size)
    scenes = [
        build_scene(kind, len(m), frame_pos_w[m], yaw0[m], arena, markers if k == 0 else (), dt=dt, payload=payload)
        for k, m in enumerate(members)
    ]
    return ShardedWorld(scenes, members, yaw0, **kw)
