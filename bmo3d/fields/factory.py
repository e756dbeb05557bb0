"""Fields from mission files: the ``[field]`` table, by ``type``, validated with clear errors.

Each builder takes the table and the mission (for the arena) and returns a
:class:`~bmo3d.fields.base.Field`. Register a new type in :data:`BUILDERS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from bmo3d.config import build, check
from bmo3d.errors import BmoInputError
from bmo3d.fields.base import Field
from bmo3d.fields.motion import make_motion

#: Named colours: RGBA for the markers and the relative response of a CdS light-dependent resistor
#: to a lamp of that colour (CdS peaks near 540 nm: green-yellow light reads highest).
COLOURS = {
    "white": ((1.0, 0.95, 0.8, 1.0), 1.0),
    "yellow": ((1.0, 0.85, 0.2, 1.0), 1.0),
    "green": ((0.2, 0.9, 0.3, 1.0), 0.95),
    "red": ((0.95, 0.15, 0.1, 1.0), 0.55),
    "pink": ((1.0, 0.4, 0.7, 1.0), 0.75),
    "blue": ((0.15, 0.3, 1.0, 1.0), 0.35),
}


@dataclass(frozen=True)
class SourceCfg:
    """One source: ``position`` ([x, y, height] for lamps, D values for Gaussians), ``intensity``
    (W for lamps, peak value for Gaussians), ``color`` (a name or RGBA), ``width`` (Gaussian sigma,
    m) and an optional ``motion`` table (``type`` = static, linear, circle, updown, drift)."""

    position: list[float]
    intensity: float = 1.0
    name: str = ""
    color: str | list[float] = "yellow"
    width: float = 1.0
    response: float | None = None
    motion: dict = field(default_factory=dict)

    def __post_init__(self):
        check(self.intensity > 0, "intensity", "a number > 0", self.intensity)
        check(self.width > 0, "width", "a number > 0", self.width)
        if isinstance(self.color, str):
            check(self.color in COLOURS, "color", f"one of {', '.join(COLOURS)} or [r, g, b, a]", self.color)
        else:
            check(len(self.color) in (3, 4), "color", "[r, g, b] or [r, g, b, a]", self.color)

    @property
    def rgba(self) -> tuple[float, ...]:
        if isinstance(self.color, str):
            return COLOURS[self.color][0]
        c = list(self.color)
        return tuple(c + [1.0] * (4 - len(c)))

    @property
    def sensor_response(self) -> float:
        if self.response is not None:
            return self.response
        return COLOURS[self.color][1] if isinstance(self.color, str) else 1.0


def _motion(src: SourceCfg, where: str):
    spec = dict(src.motion)
    kind = spec.pop("type", "static")
    start = np.asarray(src.position, dtype=float)
    d = len(start)

    def full(v, key):
        v = np.asarray(v, dtype=float)
        if v.shape[0] < d:  # e.g. [x, y] for a lamp: keep the lamp's height
            v = np.concatenate([v, start[v.shape[0]:]])
        if v.shape != (d,):
            raise BmoInputError(f"{where}.motion.{key}: expected {d} values, got {v.tolist()}")
        return v

    try:
        if kind == "static":
            return make_motion("static", start=start)
        if kind == "linear":
            return make_motion("linear", start=start, end=full(spec.pop("end"), "end"), speed=spec.pop("speed"),
                               **spec)
        if kind == "circle":
            centre = full(spec.pop("center", start[:2]), "center")
            return make_motion("circle", center=centre, radius=spec.pop("radius"), speed=spec.pop("speed"), **spec)
        if kind == "updown":
            return make_motion("updown", center=start, amplitude=spec.pop("amplitude"), speed=spec.pop("speed"),
                               **spec)
        if kind == "drift":
            return make_motion("drift", start=start, velocity=full(spec.pop("velocity"), "velocity"))
    except KeyError as exc:
        raise BmoInputError(f"{where}.motion.{exc.args[0]}: missing for motion type {kind!r}") from None
    except BmoInputError as exc:
        raise BmoInputError(f"{where}.{exc}") from None
    return make_motion(kind)  # unknown type: make_motion names the known ones


def _sources(table: dict, where: str) -> list[SourceCfg]:
    raw = table.get("sources")
    if not isinstance(raw, list) or not raw:
        raise BmoInputError(f"{where}.sources: expected a list of [[field.sources]] tables")
    return [build(SourceCfg, s, f"{where}.sources[{i}]") for i, s in enumerate(raw)]


def _lamps(table, mission, where):
    from bmo3d.fields.sources import Lamps

    _only(table, {"type", "sources"}, where)
    srcs = _sources(table, where)
    for i, s in enumerate(srcs):
        if len(s.position) != 3:
            raise BmoInputError(f"{where}.sources[{i}].position: expected [x, y, height], got {s.position}")
    motions = [_motion(s, f"{where}.sources[{i}]") for i, s in enumerate(srcs)]
    powers = [s.intensity * s.sensor_response for s in srcs]
    f = Lamps(motions, powers)
    f.source_cfgs = srcs
    return f


def _gaussian(table, mission, where):
    from bmo3d.fields.sources import GaussianSources

    _only(table, {"type", "sources"}, where)
    srcs = _sources(table, where)
    dims = {len(s.position) for s in srcs}
    if len(dims) != 1:
        raise BmoInputError(f"{where}.sources: every position needs the same length, got {sorted(dims)}")
    motions = [_motion(s, f"{where}.sources[{i}]") for i, s in enumerate(srcs)]
    f = GaussianSources(motions=motions, amplitudes=[s.intensity for s in srcs], widths=[s.width for s in srcs])
    f.source_cfgs = srcs
    return f


def _only(table: dict, keys: set, where: str) -> None:
    unknown = sorted(set(table) - keys)
    if unknown:
        raise BmoInputError(f"{where}.{unknown[0]}: unknown key; expected one of {', '.join(sorted(keys))}")


#: field type -> builder(table, mission, where) -> Field
BUILDERS: dict[str, Callable[[dict, Any, str], Field]] = {
    "lamps": _lamps,
    "gaussian": _gaussian,
}


def register_field_type(name: str, builder: Callable[[dict, Any, str], Field]) -> None:
    """Make ``[field] type = name`` available in mission files."""
    BUILDERS[name] = builder


def _load_plugins() -> None:
    # Application fields register their mission types on import.
    import importlib

    for module in ("bmo3d.fields.mission_types",):
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise


def build_field(mission) -> Field:
    """The field of a mission's ``[field]`` table."""
    _load_plugins()
    table = dict(mission.field)
    kind = table.get("type")
    if kind not in BUILDERS:
        raise BmoInputError(f"field.type: expected one of {', '.join(BUILDERS)}, got {kind!r}")
    try:
        return BUILDERS[kind](table, mission, "field")
    except BmoInputError:
        raise
    except (ValueError, TypeError) as exc:
        raise BmoInputError(f"field: {exc}") from None


def validate_field(mission) -> None:
    """Raise :class:`BmoInputError` unless the mission's field table builds and suits the arena."""
    field = build_field(mission)
    if mission.arena.shape == "sphere" and field.dim != 3:
        raise BmoInputError(f"field.type: a sphere arena needs a field on the sphere (seismic, north_pole), "
                            f"got the {field.dim}-D {mission.field.get('type')!r}")
