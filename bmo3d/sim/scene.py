"""Scene assembly: one robot MJCF loaded as a spec, N copies attached into frames with name prefixes,
compiled once, ids resolved once. A robot's root is a free joint ``root`` or, for a robot on the floor's
plane, the joints ``root_x``, ``root_y`` (slides) and ``root_yaw`` (a hinge about z)."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from bmo3d.sim._rot import quat_from_yaw
from bmo3d.sim.arena import ArenaSpec, add_arena, add_sources
from bmo3d.sim.kinds import PHYSICAL, Kind, kind_spec
from bmo3d.sim.look import Look, strip_shows_only
from bmo3d.sim.sizing import arena_bytes
from bmo3d.sim.state import PlanarRootIndex, RootIndex

#: Physics timestep per kind, seconds (see :data:`bmo3d.sim.kinds.KINDS`).
DEFAULT_DT = {name: kind_spec(name).dt for name in PHYSICAL}


def models_dir() -> Path:
    """The folder that holds the robot MJCF files (the repository's ``models/`` or ``bmo3d.models``)."""
    repo = Path(__file__).resolve().parents[2] / "models"
    if (repo / "quadrotor.xml").exists():
        return repo
    import importlib.resources

    return Path(str(importlib.resources.files("bmo3d.models")))


def model_path(kind: str) -> Path:
    """The MJCF file of a physical kind; ValueError naming the physical kinds otherwise."""
    return models_dir() / _physical(kind).model_file


def _physical(kind: str) -> Kind:
    spec = kind_spec(kind)
    if not spec.physics:
        raise ValueError(f"robot kind {kind!r} has no MuJoCo model; physical kinds: {', '.join(PHYSICAL)}")
    return spec


_GROUP = 32  # robots per intermediate spec: attaching into one big spec costs O(N^2), groups keep it fast


def robot_prefix(i: int, n: int = 0) -> str:
    """Name prefix of robot ``i`` of ``n``: its root body is ``robot_prefix(i, n) + kind``, e.g.
    ``"g0/r3/bflybot"``; in a scene of more than ``_GROUP^2`` robots the groups are merged (see
    :class:`_AttachTree`) and the names say where, outermost first (``"m0_1/g40/r1283/bflybot"``)."""
    prefix = f"g{i // _GROUP}/r{i}/"
    for level in range(_merge_levels(n)):
        prefix = f"m{level}_{i // _GROUP ** (level + 2)}/" + prefix
    return prefix


@dataclass
class Scene:
    """A compiled scene and the ids resolved once after compiling."""

    model: mujoco.MjModel
    kind: str
    n: int
    root_body_ids: np.ndarray  # (N,) int
    # (N,) first qpos / dof index of each root: a free joint (7 values: pos, quat wxyz; 6: v_w, omega_b)
    # or, with ``planar_root``, the joints root_x, root_y, root_yaw (3 values: world x, y, yaw; 3: their rates)
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    geom_robot: np.ndarray  # (ngeom,) robot index owning each geom, -1 for the world
    source_mocap_ids: np.ndarray  # (K,) mocap ids of the source markers
    look: Look  # the scene as it looks: with the geoms that only show (sim/look.py)
    planar_root: bool = False  # the robot MJCF's root is planar (slides x, y and a hinge yaw), not free

    def root_index(self, data: mujoco.MjData) -> RootIndex:
        """The index of the roots' qpos / qvel (:mod:`bmo3d.sim.state`); a planar root's constant height
        is read from ``data``'s kinematics (after ``mj_forward``)."""
        if not self.planar_root:
            return RootIndex(self.root_body_ids, self.qpos_adr, self.dof_adr)
        return PlanarRootIndex(self.root_body_ids, self.qpos_adr, self.dof_adr, data.xpos[self.root_body_ids, 2])

    def name_ids(self, objtype: mujoco.mjtObj, local_name: str) -> np.ndarray:
        """(N,) ids of the element ``local_name`` (as named in the robot MJCF) in every robot."""
        return np.array(
            [mujoco.mj_name2id(self.model, objtype, robot_prefix(i, self.n) + local_name) for i in range(self.n)],
            dtype=int,
        )


def build_scene(
    kind: str,
    n: int,
    frame_pos_w: np.ndarray,
    yaw: np.ndarray,
    arena: ArenaSpec,
    sources=(),
    dt: float | None = None,
    payload: float = 0.0,
    look: bool = False,
) -> Scene:
    """Assemble and compile a scene of ``n`` robots of one kind.

    ``frame_pos_w`` (N, 3) places each robot's attachment frame (the robot's own MJCF ``pos`` is added on
    top: for ground robots a frame at z = 0 stands the robot on the floor); ``yaw`` (N,) turns it;
    ``payload`` (kg) adds to each root body's mass (a point mass at its centre of mass). The robots'
    geoms that only show are left out of the model (:mod:`bmo3d.sim.look`) unless ``look`` is set; the
    scene's ``look`` compiles them when something first draws the scene.
    """
    frame_pos_w = np.asarray(frame_pos_w, dtype=float).reshape(n, 3)
    yaw = np.asarray(yaw, dtype=float).reshape(n)
    sources = list(sources)
    quats = quat_from_yaw(yaw)
    kind_rec = _physical(kind)
    spec = mujoco.MjSpec()
    spec.modelname = f"bmo3d_{kind}_{n}"
    spec.copy_during_attach = True
    spec.option.timestep = kind_rec.dt if dt is None else float(dt)
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{kind_rec.integrator}")
    add_arena(spec, arena, kind)
    source_names = add_sources(spec, sources)
    robot = mujoco.MjSpec.from_file(str(model_path(kind)))
    if payload:
        robot.body(kind).mass += float(payload)
    spec.option.disableflags |= robot.option.disableflags  # the robot MJCF's <flag ...="disable"/>
    stripped = 0 if look else strip_shows_only(robot)
    planar = robot.joint("root") is None and robot.joint("root_x") is not None
    tree = _AttachTree(spec, n)
    for g0 in range(0, n, _GROUP):
        group = mujoco.MjSpec()
        group.copy_during_attach = True
        for i in range(g0, min(n, g0 + _GROUP)):
            frame = group.worldbody.add_frame(pos=frame_pos_w[i].tolist(), quat=quats[i].tolist())
            frame.attach_body(robot.body(kind), f"r{i}/", "")
            if planar:
                _planar_root_at(group, f"r{i}/", frame_pos_w[i], float(yaw[i]))
        tree.push(group, f"g{g0 // _GROUP}/")
    tree.close()
    spec.dedup_assets()  # one copy of each robot mesh, not one per robot
    spec.memory = arena_bytes(n, len(spec.bodies))
    model = spec.compile()
    root = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot_prefix(i, n) + kind) for i in range(n)], dtype=int
    )
    root_joint = "root_x" if planar else "root"
    jnt = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, robot_prefix(i, n) + root_joint) for i in range(n)],
        dtype=int,
    )
    if n and (root.min() < 0 or jnt.min() < 0):
        raise RuntimeError(
            f"{kind}.xml must define a body {kind!r} with a free joint 'root' "
            "or the joints 'root_x', 'root_y', 'root_yaw'"
        )
    body_robot = np.full(model.nbody, -1, dtype=int)
    body_robot[root] = np.arange(n)
    for b in range(model.nbody):  # bodies are few per robot: one pass at build time
        r = model.body_rootid[b]
        if body_robot[b] < 0 and b != 0 and body_robot[r] >= 0:
            body_robot[b] = body_robot[r]
    mocap = np.array(
        [model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, s)] for s in source_names], dtype=int
    )
    return Scene(
        model=model,
        kind=kind,
        n=n,
        root_body_ids=root,
        qpos_adr=model.jnt_qposadr[jnt].astype(int) if n else np.zeros(0, int),
        dof_adr=model.jnt_dofadr[jnt].astype(int) if n else np.zeros(0, int),
        geom_robot=body_robot[model.geom_bodyid],
        source_mocap_ids=mocap,
        look=Look(model, functools.partial(_look_model, kind, n, frame_pos_w, yaw, arena, sources, dt, payload))
        if stripped
        else Look(model),
        planar_root=planar,
    )


def _look_model(kind, n, frame_pos_w, yaw, arena, sources, dt, payload) -> mujoco.MjModel:
    return build_scene(kind, n, frame_pos_w, yaw, arena, sources, dt=dt, payload=payload, look=True).model


def _merge_levels(n: int) -> int:
    """How many levels of merged specs a scene of ``n`` robots has (0 up to ``_GROUP^2`` robots)."""
    parts, levels = -(-n // _GROUP), 0
    while parts > _GROUP:
        parts, levels = -(-parts // _GROUP), levels + 1
    return levels


class _AttachTree:
    """The groups of robots attached into ``spec`` through a tree of merged specs, :data:`_GROUP` at a
    time: an attach costs about the size of the spec it goes into, so the tree costs O(N log N) where
    attaching every group into the scene cost O(N^2 / 32). A part goes into the open spec of its level
    at once and is dropped; a full spec goes up a level: beside the scene at most one open spec a level
    is held. The robots keep their order; a merged spec's prefix is in :func:`robot_prefix`."""

    def __init__(self, spec: mujoco.MjSpec, n: int):
        self.spec, self.levels = spec, _merge_levels(n)
        self.open: list[mujoco.MjSpec | None] = [None] * self.levels
        self.held = [0] * self.levels  # parts in each open spec
        self.merged = [0] * self.levels  # specs closed at each level so far

    def push(self, part: mujoco.MjSpec, prefix: str, level: int = 0) -> None:
        if level == self.levels:
            self.spec.attach(part, prefix=prefix, frame=self.spec.worldbody.add_frame())
            return
        into = self.open[level]
        if into is None:
            into = self.open[level] = mujoco.MjSpec()
            into.copy_during_attach = True
        into.attach(part, prefix=prefix, frame=into.worldbody.add_frame())
        self.held[level] += 1
        if self.held[level] == _GROUP:
            self._close(level)

    def _close(self, level: int) -> None:
        into, self.open[level], self.held[level] = self.open[level], None, 0
        k, self.merged[level] = self.merged[level], self.merged[level] + 1
        assert into is not None
        self.push(into, f"m{level}_{k}/", level + 1)

    def close(self) -> None:
        """Attach what is left open at every level."""
        for level in range(self.levels):
            if self.open[level] is not None:
                self._close(level)


def _planar_root_at(group: mujoco.MjSpec, prefix: str, pos_w: np.ndarray, yaw: float) -> None:
    """Make qpos of the planar root just attached into a frame at ``pos_w`` turned by ``yaw`` the world
    x, y and yaw: the slides' axes turned back to world x and y, each joint's ref its start value."""
    c, s = np.cos(yaw), np.sin(yaw)
    for name, axis, ref in (("root_x", np.array([c, -s, 0.0]), pos_w[0]), ("root_y", np.array([s, c, 0.0]), pos_w[1])):
        joint = group.joint(prefix + name)
        joint.axis, joint.ref = axis, float(ref)
    group.joint(prefix + "root_yaw").ref = yaw
