"""A small MissionRun-shaped object built from real pieces, for viewer tests and benchmarks.

:class:`StandInMissionRun` has the shape of ``bmo3d.mission.run.MissionRun`` as the viewer uses it
(``world``, ``field``, ``step_iteration()``, ``reset()``, ``sources()``, ``metrics()``, ``mission``)
but it is not a copy of the runner: its robots are free MuJoCo bodies (a box, a sphere and a thin
cylinder each) moved by real ``mj_step`` toward the targets that the real BMO phases of
:mod:`bmo3d.algorithm.bmo` choose on the 3-peaks field. It lets the viewer be tested and benchmarked
without the robot models, at any swarm size.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from bmo3d.algorithm import bmo
from bmo3d.fields.benchmarks import ThreePeaks
from bmo3d.sim.look import Look


def peaks_field() -> ThreePeaks:
    return ThreePeaks()


def swarm_mjcf(n: int, size: float = 0.05, extent: float = 3.5) -> str:
    """MJCF of a ground plane and ``n`` free bodies named ``robot{i}``, each of three geoms."""
    bodies = "\n".join(
        f'<body name="robot{i}" pos="0 0 {size}"><freejoint/>'
        f'<geom type="box" size="{size} {0.7 * size} {0.4 * size}" rgba="0.85 0.75 0.2 1"/>'
        f'<geom type="sphere" pos="0 0 {0.6 * size}" size="{0.35 * size}" rgba="0.2 0.2 0.25 1"/>'
        f'<geom type="cylinder" pos="{size} 0 0" size="{0.15 * size} {0.3 * size}" rgba="0.9 0.2 0.2 1"/>'
        "</body>"
        for i in range(n)
    )
    return f"""<mujoco model="standin">
  <option timestep="0.01" gravity="0 0 0"/>
  <size memory="{max(16, n // 20)}M"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <light pos="0 0 5" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="{extent} {extent} 0.1" rgba="0.35 0.4 0.45 1"/>
    {bodies}
  </worldbody>
</mujoco>"""


class StandInWorld:
    """``world.model``, ``world.data``, ``world.kind``, ``world.n``, ``world.time``, ``positions()``;
    robots closer than ``min_separation`` count as close approaches."""

    kind = "bflybot"
    min_separation = 0.12

    def __init__(self, n: int):
        self.model = mujoco.MjModel.from_xml_string(swarm_mjcf(n))
        self.data = mujoco.MjData(self.model)
        self.look = Look(self.model)  # every geom of the stand-in is in its one model
        self.n = n
        self.robot_body_ids = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"robot{i}") for i in range(n)]
        )
        jnt = self.model.body_jntadr[self.robot_body_ids]
        self._qadr = self.model.jnt_qposadr[jnt]  # (N,)
        self._vadr = self.model.jnt_dofadr[jnt]  # (N,)

    @property
    def time(self) -> float:
        return float(self.data.time)

    def positions(self) -> np.ndarray:
        return self.data.xpos[self.robot_body_ids].copy()  # (N, 3)

    def place(self, xy: np.ndarray, yaw: np.ndarray) -> None:
        q = self.data.qpos
        for k, off in enumerate((0, 1)):
            q[self._qadr + off] = xy[:, k]
        q[self._qadr + 2] = 0.05
        q[self._qadr + 3] = np.cos(yaw / 2)
        q[self._qadr + 4] = 0.0
        q[self._qadr + 5] = 0.0
        q[self._qadr + 6] = np.sin(yaw / 2)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def drive(self, velocity_xy: np.ndarray, yaw_rate: np.ndarray) -> None:
        v = self.data.qvel
        v[self._vadr] = velocity_xy[:, 0]
        v[self._vadr + 1] = velocity_xy[:, 1]
        v[self._vadr + 5] = yaw_rate


@dataclass
class IterationRecord:
    positions: np.ndarray  # (N, 3)
    estimates: np.ndarray  # (N, 3)
    uv: np.ndarray  # (N,)
    fitness: np.ndarray  # (N,)
    lmates: np.ndarray  # (N,) int
    t: float


@dataclass(frozen=True)
class StandInBMO:
    step_size: float = 0.1
    b1: float = 0.3
    b2: float = 25.0
    uv0: float = 10.0


@dataclass(frozen=True)
class StandInVehicles:
    count: int = 20
    altitude: float = 0.0


@dataclass(frozen=True)
class StandInArena:
    origin: list[float] = field(default_factory=lambda: [-3.0, -3.0])
    size: list[float] = field(default_factory=lambda: [6.0, 6.0])


@dataclass(frozen=True)
class StandInSuccess:
    detection_radius: float = 0.3


@dataclass(frozen=True)
class StandInMission:
    """The parts of a mission the stand-in and the viewer read, frozen as the real one's are."""

    bmo: StandInBMO
    vehicles: StandInVehicles
    arena: StandInArena = field(default_factory=StandInArena)
    success: StandInSuccess = field(default_factory=StandInSuccess)


class StandInMissionRun:
    """BMO on the 3-peaks field with ``count`` free-body robots; ``substeps`` mj_steps an iteration."""

    def __init__(
        self,
        count: int = 20,
        seed: int = 0,
        step_size: float = 0.1,
        substeps: int = 10,
        max_iterations: int | None = None,
    ):
        self.mission = StandInMission(StandInBMO(step_size=step_size), StandInVehicles(count=count))
        self.field = peaks_field()
        self.offset = np.zeros(3)
        self.sphere = None
        self.substeps = substeps
        self.max_iterations = max_iterations
        self.seed = seed
        self.world = StandInWorld(count)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        if seed is not None:
            self.seed = seed
        n = int(self.mission.vehicles.count)
        if self.world.n != n:
            self.world = StandInWorld(n)
        else:
            mujoco.mj_resetData(self.world.model, self.world.data)
        rng = np.random.default_rng(self.seed)
        assert self.field.bounds is not None
        lo, hi = self.field.bounds
        self.start_xy = rng.uniform(lo, hi, size=(n, 2))  # (N, 2)
        self.world.place(self.start_xy, rng.uniform(0, 2 * np.pi, n))
        self.uv = np.full(n, self.mission.bmo.uv0)
        self.iteration = 0
        self.record: IterationRecord | None = None

    @property
    def time(self) -> float:
        return self.world.time

    @property
    def done(self) -> bool:
        return self.max_iterations is not None and self.iteration >= self.max_iterations

    def sources(self) -> np.ndarray:
        p = self.field.peaks(self.time)
        return np.column_stack([p, np.zeros(len(p))])  # (P, 3)

    def metrics(self) -> dict:
        xy = self.world.positions()[:, :2]
        d = np.linalg.norm(xy[:, None, :] - self.field.peaks(self.time)[None, :, :], axis=-1)  # (N, P)
        detected = int((d.min(axis=0) < self.mission.success.detection_radius).sum())
        return {"sources_detected": detected, "sources": int(d.shape[1])}

    def step_iteration(self) -> IterationRecord:
        w, b = self.world, self.mission.bmo
        pos = w.positions()
        xy = pos[:, :2]
        f = self.field.value(xy, self.time)
        self.uv = bmo.update_uv(self.uv, f, b.b1, b.b2)
        lmates = bmo.select_lmates(self.uv, f, xy)
        target = bmo.move(xy, lmates, b.step_size)
        dt = self.substeps * w.model.opt.timestep
        w.drive((target - xy) / dt, np.full(w.n, 1.0))
        for _ in range(self.substeps):
            mujoco.mj_step(w.model, w.data)
        self.iteration += 1
        self.record = IterationRecord(pos, pos, self.uv.copy(), f, lmates, self.time)
        return self.record
