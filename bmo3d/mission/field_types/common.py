"""What the mission-file field types share: the ``[field]`` union :class:`FieldCfg`, one source's table
(:class:`SourceCfg`, its colour and motion), the arena checks, and small helpers of the builders."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import Tagged, check, num
from bmo3d.fields.motion import Circle, Drift, Linear, Static, UpDown

#: Named colours: RGBA for the markers and the relative response of a CdS light-dependent resistor
#: to a lamp of that colour (CdS peaks near 540 nm: green-yellow light reads highest).
COLORS = {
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
    motion: MotionCfg = field(default_factory=lambda: StaticMotionCfg())

    def __post_init__(self):
        check(len(self.position) >= 1, "position", "a list of coordinates", self.position)
        if isinstance(self.color, str):
            check(self.color in COLORS, "color", f"one of {', '.join(COLORS)} or [r, g, b, a]", self.color)
        else:
            check(len(self.color) in (3, 4), "color", "[r, g, b] or [r, g, b, a] in [0, 1]", self.color)

    @property
    def rgba(self) -> tuple[float, ...]:
        if isinstance(self.color, str):
            return COLORS[self.color][0]
        c = list(self.color)
        return tuple(c + [1.0] * (4 - len(c)))

    @property
    def sensor_response(self) -> float:
        if self.response is not None:
            return self.response
        return COLORS[self.color][1] if isinstance(self.color, str) else 1.0


# --- motions: one typed table per ``motion.type`` (unknown keys, wrong types, ranges: one line) ----
class MotionCfg(Tagged):
    """A source's ``motion`` table, by ``type`` (default ``static``)."""

    default = "static"


@MotionCfg.variant
@dataclass(frozen=True)
class StaticMotionCfg(MotionCfg):
    """``type = "static"`` (the default): the source stays at its ``position``."""

    type: Literal["static"] = "static"


@MotionCfg.variant
@dataclass(frozen=True)
class LinearMotionCfg(MotionCfg):
    """``type = "linear"``: to ``end`` and back at ``speed`` (per second); ``bounce = false`` stops there."""

    type: Literal["linear"]
    end: list[float]
    speed: float = num(ge=0)
    bounce: bool = True


@MotionCfg.variant
@dataclass(frozen=True)
class CircleMotionCfg(MotionCfg):
    """``type = "circle"``: around ``center`` (default the position) with ``radius`` at ``speed``,
    starting at angle ``phase`` (radians)."""

    type: Literal["circle"]
    radius: float = num(gt=0)
    speed: float = num(ge=0)
    center: list[float] | None = None
    phase: float = 0.0


@MotionCfg.variant
@dataclass(frozen=True)
class UpDownMotionCfg(MotionCfg):
    """``type = "updown"``: back and forth along ``axis`` (0 = x, 1 = y, 2 = z) by ``amplitude``."""

    type: Literal["updown"]
    amplitude: float = num(ge=0)
    speed: float = num(ge=0)
    axis: int = num(1, ge=0, le=2)


@MotionCfg.variant
@dataclass(frozen=True)
class DriftMotionCfg(MotionCfg):
    """``type = "drift"``: forever at constant ``velocity``."""

    type: Literal["drift"]
    velocity: list[float]


def _motion(src: SourceCfg, where: str):
    cfg = src.motion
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
        if isinstance(cfg, LinearMotionCfg):
            return Linear(start, full(cfg.end, "end"), cfg.speed, cfg.bounce)
        if isinstance(cfg, CircleMotionCfg):
            if d < 2:
                raise BmoInputError("motion.center: a circle needs a position of at least 2 values")
            center = full(start[:2] if cfg.center is None else cfg.center, "center")
            return Circle(center, cfg.radius, cfg.speed, cfg.phase)
        if isinstance(cfg, UpDownMotionCfg):
            if cfg.axis >= d:
                raise BmoInputError(f"motion.axis: expected 0..{d - 1} for a position of {d} values, got {cfg.axis}")
            return UpDown(start, cfg.amplitude, cfg.speed, cfg.axis)
        if isinstance(cfg, DriftMotionCfg):
            return Drift(start, full(cfg.velocity, "velocity"))
        return Static(start)
    except BmoInputError as exc:
        msg = str(exc)
        raise BmoInputError(msg if msg.startswith(where) else f"{where}.{msg}") from None


def motion_extent(src: SourceCfg, where: str) -> list[tuple[str, np.ndarray]]:
    """The points a source's motion reaches at its extremes, each with the key that places it."""
    cfg = src.motion
    p = np.asarray(src.position, dtype=float)
    out = [(f"{where}.position", p)]
    if isinstance(cfg, LinearMotionCfg):
        end = np.asarray(cfg.end, float)
        out.append((f"{where}.motion.end", np.concatenate([end, p[len(end) :]])[: len(p)]))
    elif isinstance(cfg, CircleMotionCfg) and len(p) >= 2:
        c = np.asarray(p[:2] if cfg.center is None else cfg.center[:2], float)
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            q = p.copy()
            q[:2] = c + cfg.radius * np.array([dx, dy])
            out.append((f"{where}.motion.radius", q))
    elif isinstance(cfg, UpDownMotionCfg) and cfg.axis < len(p):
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


class FieldCfg(Tagged):
    """A mission's ``[field]`` table, by ``type``: every variant is listed, with its builder, in
    :data:`bmo3d.mission.fields.FIELD_TYPES`."""


def _need_box(mission, where: str, kind: str) -> None:
    if mission.arena.shape != "box":
        raise BmoInputError(f"arena.shape: expected 'box' for field type {kind!r}, got {mission.arena.shape!r}")


def _frame(mission) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(mission.arena.origin, float)
    return lo, lo + np.asarray(mission.arena.size, float)


def _r(x, nd: int = 3):
    """A JSON-ready float (``None`` for NaN / inf)."""
    x = float(x)
    return round(x, nd) if np.isfinite(x) else None
