"""Fields from mission files: the ``[field]`` table, by ``type``, validated with clear errors.

Each builder takes the table and the mission (for the arena) and returns a
:class:`~bmo3d.fields.base.Field`. Register a new type in :data:`BUILDERS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from bmo3d.config import build, check, num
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
    intensity: float = num(1.0, gt=0)
    name: str = ""
    color: str | list[float] = num("yellow", ge=0, le=1)
    width: float = num(1.0, gt=0)
    response: float | None = num(None, ge=0)
    motion: dict = field(default_factory=dict)

    def __post_init__(self):
        check(len(self.position) >= 1, "position", "a list of coordinates", self.position)
        if isinstance(self.color, str):
            check(self.color in COLOURS, "color", f"one of {', '.join(COLOURS)} or [r, g, b, a]", self.color)
        else:
            check(len(self.color) in (3, 4), "color", "[r, g, b] or [r, g, b, a] in [0, 1]", self.color)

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


# --- motions: one typed table per ``motion.type`` (unknown keys, wrong types, ranges: one line) ----
@dataclass(frozen=True)
class StaticMotionCfg:
    """``type = "static"`` (the default): the source stays at its ``position``."""

    type: Literal["static"] = "static"


@dataclass(frozen=True)
class LinearMotionCfg:
    """``type = "linear"``: to ``end`` and back at ``speed`` (per second); ``bounce = false`` stops there."""

    type: Literal["linear"]
    end: list[float]
    speed: float = num(ge=0)
    bounce: bool = True


@dataclass(frozen=True)
class CircleMotionCfg:
    """``type = "circle"``: around ``center`` (default the position) with ``radius`` at ``speed``,
    starting at angle ``phase`` (radians)."""

    type: Literal["circle"]
    radius: float = num(gt=0)
    speed: float = num(ge=0)
    center: list[float] | None = None
    phase: float = 0.0


@dataclass(frozen=True)
class UpDownMotionCfg:
    """``type = "updown"``: back and forth along ``axis`` (0 = x, 1 = y, 2 = z) by ``amplitude``."""

    type: Literal["updown"]
    amplitude: float = num(ge=0)
    speed: float = num(ge=0)
    axis: int = num(1, ge=0, le=2)


@dataclass(frozen=True)
class DriftMotionCfg:
    """``type = "drift"``: forever at constant ``velocity``."""

    type: Literal["drift"]
    velocity: list[float]


MOTION_CFGS = {
    "static": StaticMotionCfg,
    "linear": LinearMotionCfg,
    "circle": CircleMotionCfg,
    "updown": UpDownMotionCfg,
    "drift": DriftMotionCfg,
}


def motion_cfg(spec: dict, where: str):
    """The typed motion table of a source (``where`` is the source's key)."""
    kind = spec.get("type", "static")
    if kind not in MOTION_CFGS:
        raise BmoInputError(f"{where}.motion.type: expected one of {', '.join(MOTION_CFGS)}, got {kind!r}")
    return build(MOTION_CFGS[kind], {"type": kind, **spec}, f"{where}.motion")


def _motion(src: SourceCfg, where: str):
    cfg = motion_cfg(src.motion, where)
    start = np.asarray(src.position, dtype=float)
    d = len(start)

    def full(v, key):
        v = np.asarray(v, dtype=float)
        if v.ndim != 1 or not 1 <= v.shape[0] <= d:
            raise BmoInputError(f"{where}.motion.{key}: expected {d} values, got {np.asarray(v).tolist()}")
        if v.shape[0] < d:  # e.g. [x, y] for a lamp: keep the lamp's height
            v = np.concatenate([v, start[v.shape[0] :]])
        return v

    try:
        if cfg.type == "static":
            return make_motion("static", start=start)
        if cfg.type == "linear":
            return make_motion("linear", start=start, end=full(cfg.end, "end"), speed=cfg.speed, bounce=cfg.bounce)
        if cfg.type == "circle":
            centre = full(start[:2] if cfg.center is None else cfg.center, "center")
            if d < 2:
                raise BmoInputError("motion.center: a circle needs a position of at least 2 values")
            return make_motion("circle", center=centre, radius=cfg.radius, speed=cfg.speed, phase=cfg.phase)
        if cfg.type == "updown":
            if cfg.axis >= d:
                raise BmoInputError(f"motion.axis: expected 0..{d - 1} for a position of {d} values, got {cfg.axis}")
            return make_motion("updown", center=start, amplitude=cfg.amplitude, speed=cfg.speed, axis=cfg.axis)
        return make_motion("drift", start=start, velocity=full(cfg.velocity, "velocity"))
    except BmoInputError as exc:
        msg = str(exc)
        raise BmoInputError(msg if msg.startswith(where) else f"{where}.{msg}") from None


def motion_extent(src: SourceCfg, where: str) -> list[tuple[str, np.ndarray]]:
    """The points a source's motion reaches at its extremes, each with the key that places it."""
    cfg = motion_cfg(src.motion, where)
    p = np.asarray(src.position, dtype=float)
    out = [(f"{where}.position", p)]
    if cfg.type == "linear":
        end = np.asarray(cfg.end, float)
        out.append((f"{where}.motion.end", np.concatenate([end, p[len(end) :]])[: len(p)]))
    elif cfg.type == "circle" and len(p) >= 2:
        c = np.asarray(p[:2] if cfg.center is None else cfg.center[:2], float)
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            q = p.copy()
            q[:2] = c + cfg.radius * np.array([dx, dy])
            out.append((f"{where}.motion.radius", q))
    elif cfg.type == "updown" and cfg.axis < len(p):
        for sign in (1, -1):
            q = p.copy()
            q[cfg.axis] += sign * cfg.amplitude
            out.append((f"{where}.motion.amplitude", q))
    return out


def check_inside_arena(points, mission, what: str = "a point") -> None:
    """Refuse (key, point) pairs whose (x, y) lie outside a box arena (sources, patches, ignitions)."""
    if mission.arena.shape != "box":
        return
    lo = np.asarray(mission.arena.origin, float)
    hi = lo + np.asarray(mission.arena.size, float)
    for key, p in points:
        p = np.asarray(p, float)
        if len(p) >= 2 and not ((lo <= p[:2]) & (p[:2] <= hi)).all():
            raise BmoInputError(
                f"{key}: expected {what} inside the arena [{lo[0]:g}, {lo[1]:g}].."
                f"[{hi[0]:g}, {hi[1]:g}], got {np.round(p, 6).tolist()}"
            )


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
        reach = motion_extent(s, f"{where}.sources[{i}]")
        check_inside_arena(reach, mission, "a lamp")
        for key, p in reach:
            if not 0 <= p[2] <= mission.arena.ceiling:
                raise BmoInputError(
                    f"{key}: expected a lamp height in [0, arena.ceiling ({mission.arena.ceiling:g})], "
                    f"got {np.round(p, 6).tolist()}"
                )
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
    for i, s in enumerate(srcs):
        check_inside_arena(motion_extent(s, f"{where}.sources[{i}]"), mission, "a source")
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
    if not isinstance(kind, str) or kind not in BUILDERS:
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
        raise BmoInputError(
            f"field.type: a sphere arena needs a field on the sphere (seismic, north_pole), "
            f"got the {field.dim}-D {mission.field.get('type')!r}"
        )
    need = mission.success.sources_detected
    if need != "all":
        have = source_count(field)
        if have is not None and need > have:
            raise BmoInputError(
                f"success.sources_detected: expected at most the field's {have} sources (or 'all'), got {need}"
            )


def source_count(field) -> int | None:
    """How many sources a field has to find (its markers), or ``None`` when it does not know."""
    centres = field.centres(0.0) if hasattr(field, "centres") else field.peaks(0.0)
    return None if centres is None else len(np.atleast_2d(centres)) if np.size(centres) else 0
