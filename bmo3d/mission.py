"""Mission files: what an experiment is, as typed dataclasses loaded from TOML.

A mission names the vehicles, the arena, the field and its sources, the BMO parameters, sensing,
communication, faults, the duration, the success criteria and the seed. :func:`load_mission`
validates all of it on load: an unknown key, a wrong type or a missing field is one
:class:`BmoInputError` naming the file and the key. ``overrides`` are ``key.sub=value`` strings
(the CLI's ``--set``), applied before validation; values are read as TOML (``0.2``, ``true``,
``[1, 2]``) and otherwise taken as strings.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from bmo3d.config import build, check
from bmo3d.errors import BmoInputError
from bmo3d.planner import BMOConfig

VehicleType = Literal["bflybot", "waterbot", "quadrotor", "point"]


@dataclass(frozen=True)
class VehiclesCfg:
    """The swarm: vehicle ``type``, ``count`` and initial placement.

    ``placement``: ``quadrants`` (random, an equal share in each quadrant of the arena, as in the
    paper), ``random`` (uniform), ``grid``, or ``explicit`` (``positions``, one [x, y] or [x, y, z]
    per robot). ``altitude`` is the survey height of quadrotors (m); ``margin`` keeps random
    placements away from the arena edge (m); ``min_separation`` (m) between robots, default by type.
    """

    type: VehicleType
    count: int
    placement: Literal["quadrants", "random", "grid", "explicit"] = "quadrants"
    positions: list[list[float]] | None = None
    altitude: float = 10.0
    margin: float = 0.1
    min_separation: float | None = None

    def __post_init__(self):
        check(self.count >= 2, "count", "an integer >= 2", self.count)
        if self.placement == "explicit":
            check(self.positions is not None and len(self.positions) == self.count, "positions",
                  f"{self.count} positions for placement 'explicit'", self.positions)
            check(all(len(p) in (2, 3) for p in self.positions), "positions", "[x, y] or [x, y, z] each", self.positions)
        check(self.altitude > 0, "altitude", "a number > 0", self.altitude)
        check(self.margin >= 0, "margin", "a number >= 0", self.margin)


@dataclass(frozen=True)
class CircleCfg:
    """A circle drawn on the arena floor (the paper's inner and outer circles)."""

    center: list[float]
    radius: float
    rgba: list[float] = field(default_factory=lambda: [0.2, 0.2, 0.2, 1.0])

    def __post_init__(self):
        check(len(self.center) == 2, "center", "[x, y]", self.center)
        check(self.radius > 0, "radius", "a number > 0", self.radius)


@dataclass(frozen=True)
class ArenaCfg:
    """The workspace: a box ``size`` [x, y] (m) with the origin at its lower-left corner, as in the
    paper (or ``origin`` to move it), a floor ``surface``, and circles drawn on it. ``boundary =
    "circle"`` keeps robots inside the circle inscribed in the box (the paper's round arenas).
    ``shape = "sphere"`` is a sphere of ``radius`` (satellites)."""

    size: list[float] = field(default_factory=lambda: [1.8, 1.8])
    origin: list[float] = field(default_factory=lambda: [0.0, 0.0])
    shape: Literal["box", "sphere"] = "box"
    boundary: Literal["box", "circle"] = "box"
    radius: float = 1.0
    surface: Literal["ground", "water", "none"] = "ground"
    circles: list[CircleCfg] = field(default_factory=list)
    ceiling: float = 120.0

    def __post_init__(self):
        check(len(self.size) == 2 and all(s > 0 for s in self.size), "size", "[x, y] with both > 0", self.size)
        check(len(self.origin) == 2, "origin", "[x, y]", self.origin)
        check(self.radius > 0, "radius", "a number > 0", self.radius)


@dataclass(frozen=True)
class BMOCfg(BMOConfig):
    """The ``[bmo]`` table: the planner's :class:`bmo3d.planner.BMOConfig` (declared there, once) plus
    the robots' timing.

    ``step_size`` is in metres for robots (default the paper's 10 cm). ``move_timeout_s`` caps the
    physics time one movement may take; ``sense_time_s`` is the time of the LDR's 360-degree scan.
    Robots share UV over their radio: its range is ``comms.range``, not ``bmo.comm_radius``.
    """

    step_size: float = 0.10
    move_timeout_s: float = 8.0
    sense_time_s: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        check(self.comm_radius is None, "comm_radius", "no value: a mission's radio range is comms.range",
              self.comm_radius)
        check(self.move_timeout_s > 0, "move_timeout_s", "a number > 0", self.move_timeout_s)
        check(self.sense_time_s >= 0, "sense_time_s", "a number >= 0", self.sense_time_s)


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
    noise: float = 0.0
    scan_steps: int = 16
    directional_exponent: float = 1.0
    occlusion: bool = False
    height: float = 0.08
    position: Literal["truth", "odometry", "gps"] = "truth"
    odometry_drift: float = 0.02
    odometry_noise: float = 0.005
    gps_noise: float = 0.5

    def __post_init__(self):
        check(self.noise >= 0, "noise", "a number >= 0", self.noise)
        check(self.scan_steps >= 1, "scan_steps", "an integer >= 1", self.scan_steps)
        check(self.odometry_drift >= 0 and self.odometry_noise >= 0 and self.gps_noise >= 0,
              "position noise", "numbers >= 0", (self.odometry_drift, self.odometry_noise, self.gps_noise))


@dataclass(frozen=True)
class CommsCfg:
    """The broadcast channel (the paper's ZigBee): global unless ``range`` (m); ``loss`` is the
    probability that one message is lost on one link; ``latency`` is in iterations."""

    range: float | None = None
    loss: float = 0.0
    latency: int = 0

    def __post_init__(self):
        check(self.range is None or self.range > 0, "range", "a number > 0", self.range)
        check(0 <= self.loss < 1, "loss", "a probability in [0, 1)", self.loss)
        check(self.latency >= 0, "latency", "an integer >= 0", self.latency)


@dataclass(frozen=True)
class FaultCfg:
    """A fault at ``at_s`` seconds of simulated time: ``stop`` (robot ``robot`` dies), ``sensor``
    (its sensor reads nothing), ``comms`` (the channel loses ``loss`` of all messages until
    ``until_s``)."""

    type: Literal["stop", "sensor", "comms"]
    at_s: float = 0.0
    robot: int | None = None
    loss: float = 0.3
    until_s: float | None = None

    def __post_init__(self):
        check(self.at_s >= 0, "at_s", "a number >= 0", self.at_s)
        if self.type in ("stop", "sensor"):
            check(self.robot is not None and self.robot >= 0, "robot", f"a robot index for a {self.type} fault", self.robot)
        check(0 <= self.loss <= 1, "loss", "a probability in [0, 1]", self.loss)


@dataclass(frozen=True)
class SuccessCfg:
    """When a mission succeeded: ``sources_detected`` (``"all"`` or a count) with a robot within
    ``detection_radius`` (m) at the end; with ``all_robots_within``, every working robot must be
    within that radius of some source too."""

    detection_radius: float = 0.25
    sources_detected: int | Literal["all"] = "all"
    all_robots_within: bool = False

    def __post_init__(self):
        check(self.detection_radius > 0, "detection_radius", "a number > 0", self.detection_radius)


@dataclass(frozen=True)
class Mission:
    """A whole experiment. ``field`` is validated by :func:`bmo3d.fields.factory.build_field`;
    ``mavlink`` holds the bridge's settings (see :mod:`bmo3d.mavlink`)."""

    name: str
    vehicles: VehiclesCfg
    field: dict
    description: str = ""
    seed: int = 0
    iterations: int = 60
    max_time_s: float | None = None
    arena: ArenaCfg = field(default_factory=ArenaCfg)
    bmo: BMOCfg = field(default_factory=BMOCfg)
    sensing: SensingCfg = field(default_factory=SensingCfg)
    comms: CommsCfg = field(default_factory=CommsCfg)
    faults: list[FaultCfg] = field(default_factory=list)
    success: SuccessCfg = field(default_factory=SuccessCfg)
    mavlink: dict = field(default_factory=dict)
    source: str = ""  # the file it came from

    def __post_init__(self):
        check(self.iterations >= 1, "iterations", "an integer >= 1", self.iterations)
        check(self.seed >= 0, "seed", "an integer >= 0", self.seed)
        sphere = self.arena.shape == "sphere"
        if sphere and self.vehicles.type != "point":
            raise ValueError(f"vehicles.type: a sphere arena holds point agents (satellites); "
                             f"expected 'point', got {self.vehicles.type!r}")
        for k, f in enumerate(self.faults):
            if f.robot is not None and f.robot >= self.vehicles.count:
                raise ValueError(f"faults[{k}].robot: expected an index below vehicles.count "
                                 f"({self.vehicles.count}), got {f.robot}")


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """A copy of ``data`` with every ``key.sub=value`` applied (lists indexed as ``faults.0.at_s``)."""
    data = copy.deepcopy(data)
    for item in overrides or []:
        if "=" not in item:
            raise BmoInputError(f"--set {item}: expected key.sub=value")
        key, text = item.split("=", 1)
        parts = key.strip().split(".")
        node = data
        for depth, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise BmoInputError(f"--set {key}: {'.'.join(parts[:depth + 1])} is not an index of the list")
                node = node[int(part)]
            else:
                node = node.setdefault(part, {})
            if not isinstance(node, (dict, list)):
                raise BmoInputError(f"--set {key}: {'.'.join(parts[:depth + 1])} is not a table")
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise BmoInputError(f"--set {key}: {last} is not an index of the list")
            node[int(last)] = _parse_value(text.strip())
        else:
            node[last] = _parse_value(text.strip())
    return data


def mission_from_dict(data: dict, where: str = "mission", overrides: list[str] | None = None) -> Mission:
    """Validate a mission table (as read from TOML) into a :class:`Mission`."""
    from bmo3d.fields.factory import validate_field

    data = apply_overrides(data, overrides or [])
    data.setdefault("source", where)
    mission = build(Mission, data, "")
    validate_field(mission)
    return mission


def builtin_missions() -> dict[str, Path]:
    """The missions shipped with bmo3d: name -> path."""
    from bmo3d.shipped import shipped_dir

    return {p.stem: p for p in sorted(shipped_dir("missions").glob("*.toml"))}


def resolve_mission_path(name: str | Path) -> Path:
    """A mission file by path, or by the name of a built-in mission (``bflybot_one_lamp``)."""
    path = Path(name)
    if path.exists():
        return path
    known = builtin_missions()
    if str(name) in known:
        return known[str(name)]
    if path.stem in known and path.parent.name in ("", ".", "missions"):
        return known[path.stem]
    raise BmoInputError(f"{name}: no such mission file; built-in missions: {', '.join(sorted(known))}")


def load_mission(path: str | Path, overrides: list[str] | None = None) -> Mission:
    """Load and validate a mission file (or a built-in mission by name); errors name file and key."""
    path = resolve_mission_path(path)
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise BmoInputError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise BmoInputError(f"{path}: cannot read: {exc.strerror}") from None
    data.setdefault("name", path.stem)
    data["source"] = str(path)
    try:
        return mission_from_dict(data, str(path), overrides)
    except BmoInputError as exc:
        raise BmoInputError(f"{path}: {exc}") from None
