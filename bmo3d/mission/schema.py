"""Mission files: what an experiment is, as typed dataclasses (:class:`Mission` and its tables).

A mission names the vehicles, the arena, the field and its sources, the BMO parameters, sensing,
communication, faults, the duration, the success criteria, the MAVLink bridge's settings and the
seed, each a typed config (the ``[field]`` table one of a tagged union on ``type``).
:mod:`bmo3d.mission.load` reads and validates a file into these (:func:`~bmo3d.mission.load.load_mission`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from bmo3d.algorithm.planner import BMOCfg
from bmo3d.core.validate import Named, check, num
from bmo3d.mission.fields import FieldCfg
from bmo3d.mission.mavlink_cfg import MavlinkCfg
from bmo3d.sim.kinds import kind_spec
from bmo3d.sim.physics_cfg import PhysicsCfg, refused_effect

VehicleType = Literal["bflybot", "waterbot", "quadrotor", "crazyflie", "point"]

#: The smallest length MuJoCo can draw or collide (m): a drawn circle, an arena radius.
MIN_LENGTH = 1e-3
#: Bounds of an arena's side and of its origin (m; km on a sphere arena): from a tabletop to a
#: continent. Beyond them MuJoCo's planes and float32 geometry lose the robots' centimetres.
MIN_ARENA, MAX_ARENA = 0.05, 1e7
#: The most physics time one iteration may take (s): the sensing scan plus the move's time-out.
MAX_PHYSICS_PER_ITERATION_S = 3600.0


@dataclass(frozen=True)
class VehiclesCfg:
    """The swarm: vehicle ``type``, ``count`` and initial placement.

    ``placement``: ``quadrants`` (random, an equal share in each quadrant of the arena, as in the
    paper), ``random`` (uniform), ``grid``, or ``explicit`` (``positions``, one [x, y] or [x, y, z]
    per robot). ``altitude`` is the survey height of quadrotors (m); ``margin`` keeps random
    placements away from the arena edge (m); ``min_separation`` (m) between robots, default by type;
    ``payload`` (kg) each robot carries, at most what its kind can lift.
    """

    type: VehicleType
    count: int
    placement: Literal["quadrants", "random", "grid", "explicit"] = "quadrants"
    positions: list[list[float]] | None = None
    altitude: float = num(10.0, gt=0)
    margin: float = num(0.1, ge=0)
    min_separation: float | None = num(None, ge=0)
    payload: float = num(0.0, ge=0)

    def __post_init__(self):
        check(self.count >= 2, "count", "an integer >= 2", self.count)
        most = kind_spec(self.type).max_payload
        check(self.payload <= most, "payload", f"at most {most:g} kg for a {self.type} robot", self.payload)
        if self.placement == "explicit":
            check(
                self.positions is not None and len(self.positions) == self.count,
                "positions",
                f"{self.count} positions for placement 'explicit'",
                self.positions,
            )
            positions = self.positions or []
            check(all(len(p) in (2, 3) for p in positions), "positions", "[x, y] or [x, y, z] each", positions)
        elif self.positions is not None:
            raise ValueError(f"positions: expected only with placement 'explicit', got placement {self.placement!r}")


@dataclass(frozen=True)
class CircleCfg:
    """A circle drawn on the arena floor (the paper's inner and outer circles)."""

    center: list[float]
    radius: float = num(ge=MIN_LENGTH)
    rgba: list[float] = num(ge=0, le=1, default_factory=lambda: [0.2, 0.2, 0.2, 1.0])

    def __post_init__(self):
        check(len(self.center) == 2, "center", "[x, y]", self.center)
        check(len(self.rgba) in (3, 4), "rgba", "[r, g, b] or [r, g, b, a] in [0, 1]", self.rgba)
        if len(self.rgba) == 3:
            object.__setattr__(self, "rgba", [*self.rgba, 1.0])


@dataclass(frozen=True)
class ArenaCfg:
    """The workspace: a box ``size`` [x, y] (m) with the origin at its lower-left corner, as in the
    paper (or ``origin`` to move it), a floor ``surface``, and circles drawn on it. ``boundary =
    "circle"`` keeps robots inside the circle inscribed in the box (the paper's round arenas).
    ``shape = "sphere"`` is a sphere of ``radius`` (satellites)."""

    size: list[float] = num(ge=MIN_ARENA, le=MAX_ARENA, default_factory=lambda: [1.8, 1.8])
    origin: list[float] = num(ge=-MAX_ARENA, le=MAX_ARENA, default_factory=lambda: [0.0, 0.0])
    shape: Literal["box", "sphere"] = "box"
    boundary: Literal["box", "circle"] = "box"
    radius: float = num(1.0, ge=MIN_LENGTH, le=MAX_ARENA)
    surface: Literal["ground", "water", "none"] = "ground"
    circles: list[CircleCfg] = field(default_factory=list)
    ceiling: float = num(120.0, gt=0)

    def __post_init__(self):
        check(len(self.size) == 2, "size", "[x, y] with both > 0", self.size)
        check(len(self.origin) == 2, "origin", "[x, y]", self.origin)


@dataclass(frozen=True)
class MissionBMOCfg(BMOCfg):
    """The ``[bmo]`` table: the planner's :class:`bmo3d.algorithm.planner.BMOCfg` (declared there, once) plus
    the robots' timing.

    ``step_size`` is in metres for robots (default the paper's 10 cm). ``move_timeout_s`` caps the
    physics time one movement may take; ``sense_time_s`` is the time of the LDR's 360-degree scan.
    Robots share UV over their radio: its range is ``comms.range``, not ``bmo.comm_range``.
    """

    step_size: float = 0.10
    move_timeout_s: float = 8.0
    sense_time_s: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        check(
            self.comm_range is None,
            "comm_range",
            "no value: a mission's radio range is comms.range",
            self.comm_range,
        )
        check(self.move_timeout_s > 0, "move_timeout_s", "a number > 0", self.move_timeout_s)
        check(self.sense_time_s >= 0, "sense_time_s", "a number >= 0", self.sense_time_s)


@dataclass(frozen=True)
class PlannerCfg(Named):
    """The ``[planner]`` table: ``name`` picks the planner (:mod:`bmo3d.algorithm.registry`: ``"bmo"``,
    the default, ``"niching"``, ``"gso"``, ``"pso"``, an installed plugin's name or
    ``"package.module:Class"``); its other keys are that planner's own table (``config``). The BMO
    planners take theirs from ``[bmo]``."""

    name: str = "bmo"
    config: Any = None

    @classmethod
    def resolve(cls, name: str) -> type | None:
        from bmo3d.algorithm.registry import config_class, planner_class

        return config_class(planner_class(name))


@dataclass(frozen=True)
class SensingCfg:
    """How robots read the field and know where they are.

    ``model``: ``point`` (the field at the sensor) or ``ldr`` (the paper's light sensor: a turret
    scan of ``scan_steps`` directions, each seeing the sources through a ``cos^k`` directional
    response, the maximum kept; ``occlusion`` casts MuJoCo rays to each source). ``noise`` is a
    relative standard deviation. ``position``: ``odometry`` (the paper's PS2-mouse odometry, a
    per-robot scale error of ``odometry_drift`` and a random walk of ``odometry_noise`` m per
    metre travelled), ``gps`` (``gps_noise`` m) or ``truth``.
    """

    model: Literal["point", "ldr"] = "point"
    noise: float = num(0.0, ge=0)
    scan_steps: int = num(16, ge=1)
    directional_exponent: float = num(1.0, ge=0, le=100)
    occlusion: bool = False
    height: float = num(0.08, ge=0)
    position: Literal["truth", "odometry", "gps"] = "truth"
    odometry_drift: float = num(0.02, ge=0)
    odometry_noise: float = num(0.005, ge=0)
    gps_noise: float = num(0.5, ge=0)


@dataclass(frozen=True)
class CommsCfg:
    """The broadcast channel (the paper's ZigBee): global unless ``range`` (m); ``loss`` is the
    probability that one message is lost on one link; ``latency`` is in iterations."""

    range: float | None = num(None, gt=0)
    loss: float = num(0.0, ge=0, lt=1)
    latency: int = num(0, ge=0)


@dataclass(frozen=True)
class FaultCfg:
    """A fault at ``at_s`` seconds of simulated time: ``stop`` (robot ``robot`` dies), ``sensor``
    (its sensor reads nothing), ``comms`` (the channel loses ``loss`` of all messages until
    ``until_s``)."""

    type: Literal["stop", "sensor", "comms"]
    at_s: float = num(0.0, ge=0)
    robot: int | None = num(None, ge=0)
    loss: float = num(0.3, ge=0, le=1)
    until_s: float | None = None

    def __post_init__(self):
        if self.type in ("stop", "sensor"):
            check(self.robot is not None, "robot", f"a robot index for a {self.type} fault", self.robot)
            check(self.until_s is None, "until_s", f"no end for a {self.type} fault (it lasts)", self.until_s)
        else:
            check(self.robot is None, "robot", "no robot for a comms fault (it hits the whole channel)", self.robot)
        check(
            self.until_s is None or self.until_s > self.at_s,
            "until_s",
            f"a time after at_s ({self.at_s:g})",
            self.until_s,
        )


@dataclass(frozen=True)
class SuccessCfg:
    """When a mission succeeded: ``sources_detected`` (``"all"`` or a count) with a robot within
    ``detection_radius`` (m) at the end, and ``robots``:

    - ``"any"``: nothing more;
    - ``"all_within"``: every working robot also ends within that radius of some source;
    - ``"all_entered"``: every working robot has been within it at some point of the run (the
      paper's "entering the inner circle indicates the localization or detection of the light
      source", asked of each robot; robots with bodies kept apart need not all fit in the circle
      at once)."""

    detection_radius: float = num(0.25, gt=0)
    sources_detected: int | Literal["all"] = num("all", ge=1)
    robots: Literal["any", "all_within", "all_entered"] = "any"


@dataclass(frozen=True)
class Mission:
    """A whole experiment. ``field`` is one of the :class:`~bmo3d.mission.fields.FieldCfg` union;
    ``mavlink`` holds the bridge's settings (:class:`~bmo3d.mission.mavlink_cfg.MavlinkCfg`)."""

    name: str
    vehicles: VehiclesCfg
    field: FieldCfg
    description: str = ""
    seed: int = num(0, ge=0)
    iterations: int = num(60, ge=1)
    max_time_s: float | None = num(None, gt=0)
    arena: ArenaCfg = dataclasses.field(default_factory=ArenaCfg)  # (``field`` is a key here)
    bmo: MissionBMOCfg = dataclasses.field(default_factory=MissionBMOCfg)
    planner: PlannerCfg = dataclasses.field(default_factory=PlannerCfg)
    sensing: SensingCfg = dataclasses.field(default_factory=SensingCfg)
    comms: CommsCfg = dataclasses.field(default_factory=CommsCfg)
    faults: list[FaultCfg] = dataclasses.field(default_factory=list)
    success: SuccessCfg = dataclasses.field(default_factory=SuccessCfg)
    mavlink: MavlinkCfg = dataclasses.field(default_factory=MavlinkCfg)
    physics: PhysicsCfg = dataclasses.field(default_factory=PhysicsCfg)
    source: str = ""  # the file it came from

    def __post_init__(self):
        sphere = self.arena.shape == "sphere"
        if sphere and self.vehicles.type != "point":
            raise ValueError(
                f"vehicles.type: a sphere arena holds point agents (satellites); "
                f"expected 'point', got {self.vehicles.type!r}"
            )
        for k, f in enumerate(self.faults):
            if f.robot is not None and f.robot >= self.vehicles.count:
                raise ValueError(
                    f"faults[{k}].robot: expected an index below vehicles.count ({self.vehicles.count}), got {f.robot}"
                )
        physics = self.bmo.sense_time_s + self.bmo.move_timeout_s
        if self.vehicles.type != "point" and physics > MAX_PHYSICS_PER_ITERATION_S:
            key = "sense_time_s" if self.bmo.sense_time_s >= self.bmo.move_timeout_s else "move_timeout_s"
            raise ValueError(
                f"bmo.{key}: expected at most {MAX_PHYSICS_PER_ITERATION_S:g} s of physics per "
                f"iteration (sense_time_s + move_timeout_s), got {physics:g} s"
            )
        if not sphere and self.vehicles.placement != "explicit" and 2 * self.vehicles.margin >= min(self.arena.size):
            raise ValueError(
                f"vehicles.margin: expected less than half the arena's side "
                f"({min(self.arena.size) / 2:g}), got {self.vehicles.margin:g}"
            )
        kind = kind_spec(self.vehicles.type)
        refusal = refused_effect(self.physics, kind)
        if refusal is not None:
            raise ValueError(refusal)
        if kind.flies and self.vehicles.altitude > self.arena.ceiling:
            raise ValueError(
                f"vehicles.altitude: expected at most arena.ceiling ({self.arena.ceiling:g} m), "
                f"got {self.vehicles.altitude:g}"
            )
        if not sphere:
            lo, hi = self.arena.origin, [o + s for o, s in zip(self.arena.origin, self.arena.size, strict=True)]
            for i, p in enumerate(self.vehicles.positions or []):
                if not all(a <= x <= b for a, x, b in zip(lo, p[:2], hi, strict=True)):
                    raise ValueError(
                        f"vehicles.positions[{i}]: expected a point inside the arena {_fmt(lo)}..{_fmt(hi)}, got {p}"
                    )
                if len(p) == 3 and not 0 <= p[2] <= self.arena.ceiling:
                    raise ValueError(
                        f"vehicles.positions[{i}]: expected a height in [0, arena.ceiling "
                        f"({self.arena.ceiling:g})], got {p}"
                    )
            for k, c in enumerate(self.arena.circles):
                if not all(a - s <= x <= b + s for a, x, b, s in zip(lo, c.center, hi, self.arena.size, strict=True)):
                    raise ValueError(
                        f"arena.circles[{k}].center: expected a point near the arena "
                        f"{_fmt(lo)}..{_fmt(hi)}, got {c.center}"
                    )
                if c.radius > 2 * max(self.arena.size):
                    raise ValueError(
                        f"arena.circles[{k}].radius: expected at most twice the arena's size "
                        f"({2 * max(self.arena.size):g}), got {c.radius:g}"
                    )


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"
