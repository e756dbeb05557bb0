"""Scene assembly: one robot MJCF loaded as a spec, N copies attached into frames with name prefixes,
compiled once, ids resolved once."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from bmo3d.sim._rot import quat_from_yaw
from bmo3d.sim.arena import ArenaSpec, add_arena, add_sources
from bmo3d.sim.kinds import PHYSICAL, Kind, kind_spec

#: The physical kinds (the records in :mod:`bmo3d.sim.kinds` say what each is).
KINDS = PHYSICAL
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


def robot_prefix(i: int) -> str:
    """Name prefix of robot ``i``: its root body is ``robot_prefix(i) + kind``, e.g. ``"g0/r3/bflybot"``."""
    return f"g{i // _GROUP}/r{i}/"


@dataclass
class Scene:
    """A compiled scene and the ids resolved once after compiling."""

    model: mujoco.MjModel
    kind: str
    n: int
    root_body_ids: np.ndarray  # (N,) int
    qpos_adr: np.ndarray  # (N,) first qpos index of each root free joint (7 values: pos, quat wxyz)
    dof_adr: np.ndarray  # (N,) first dof index of each root free joint (6 values: v_w, omega_b)
    geom_robot: np.ndarray  # (ngeom,) robot index owning each geom, -1 for the world
    source_mocap_ids: np.ndarray  # (K,) mocap ids of the source markers

    def name_ids(self, objtype: mujoco.mjtObj, local_name: str) -> np.ndarray:
        """(N,) ids of the element ``local_name`` (as named in the robot MJCF) in every robot."""
        return np.array(
            [mujoco.mj_name2id(self.model, objtype, robot_prefix(i) + local_name) for i in range(self.n)], dtype=int
        )


def arena_bytes(n: int) -> int:
    """MuJoCo's arena for ``n`` robots: its broad phase asks ~32 n^2 bytes of stack, contacts and
    constraints ~50 kB per Bflybot (three wheel contacts each). MuJoCo's own default grows faster
    (1.2 MB per robot at 200 Bflybots) and fails to allocate for a few thousand robots."""
    return 16 * 2**20 + 48 * n * n + 96 * 1024 * n


def build_scene(
    kind: str, n: int, frame_pos_w: np.ndarray, yaw: np.ndarray, arena: ArenaSpec, sources=(), dt: float | None = None
) -> Scene:
    """Assemble and compile a scene of ``n`` robots of one kind.

    ``frame_pos_w`` (N, 3) places each robot's attachment frame (the robot's own MJCF ``pos`` is added on
    top: for ground robots a frame at z = 0 stands the robot on the floor); ``yaw`` (N,) turns it.
    """
    frame_pos_w = np.asarray(frame_pos_w, dtype=float).reshape(n, 3)
    quats = quat_from_yaw(np.asarray(yaw, dtype=float).reshape(n))
    kind_rec = _physical(kind)
    spec = mujoco.MjSpec()
    spec.modelname = f"bmo3d_{kind}_{n}"
    spec.copy_during_attach = True
    spec.option.timestep = kind_rec.dt if dt is None else float(dt)
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{kind_rec.integrator}")
    add_arena(spec, arena, kind)
    source_names = add_sources(spec, list(sources))
    robot = mujoco.MjSpec.from_file(str(model_path(kind)))
    spec.option.disableflags |= robot.option.disableflags  # the robot MJCF's <flag ...="disable"/>
    for g0 in range(0, n, _GROUP):
        group = mujoco.MjSpec()
        group.copy_during_attach = True
        for i in range(g0, min(n, g0 + _GROUP)):
            frame = group.worldbody.add_frame(pos=frame_pos_w[i].tolist(), quat=quats[i].tolist())
            frame.attach_body(robot.body(kind), f"r{i}/", "")
        group_frame = spec.worldbody.add_frame()
        spec.attach(group, prefix=f"g{g0 // _GROUP}/", frame=group_frame)
    spec.dedup_assets()  # one copy of each robot mesh, not one per robot
    spec.memory = arena_bytes(n)
    model = spec.compile()
    root = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot_prefix(i) + kind) for i in range(n)], dtype=int
    )
    jnt = np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, robot_prefix(i) + "root") for i in range(n)], dtype=int
    )
    if n and (root.min() < 0 or jnt.min() < 0):
        raise RuntimeError(f"{kind}.xml must define a body {kind!r} with a free joint 'root'")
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
    )
