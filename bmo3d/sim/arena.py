"""Arena description (floor or water, the paper's circles, lamp markers) and its MjSpec assembly.

Everything here is visual only (contype = conaffinity = 0) except the floor plane, which robots stand on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from bmo3d.sim.kinds import kind_spec

Surface = Literal["auto", "ground", "water"]
_SEGMENTS = 64  # straight capsules per drawn circle
#: The smallest circle drawn (m): its 64 segments stay well above MuJoCo's minimum geom length.
MIN_CIRCLE_RADIUS = 1e-3


@dataclass(frozen=True)
class Circle:
    """A circle drawn on the floor or water: centre (x, y) and radius in metres."""

    center: tuple[float, float]
    radius: float
    rgba: tuple[float, float, float, float] = (0.1, 0.1, 0.1, 1.0)


@dataclass(frozen=True)
class ArenaSpec:
    """The arena: a square of side ``size`` metres centred on the origin, and circles drawn on it.

    ``surface`` picks the floor: ``"ground"`` (a collision plane), ``"water"`` (a visual water plane at
    z = 0 and no floor) or ``"auto"`` (water for waterbots, ground otherwise).
    """

    size: float = 4.0
    circles: tuple[Circle, ...] = ()
    surface: Surface = "auto"
    line_width: float = 0.008

    def __post_init__(self) -> None:
        fixed = tuple(c if isinstance(c, Circle) else Circle(tuple(c[0]), float(c[1])) for c in self.circles)
        object.__setattr__(self, "circles", fixed)
        if not self.size > 0:
            raise ValueError(f"ArenaSpec.size must be > 0, got {self.size}")
        if self.surface not in ("auto", "ground", "water"):
            raise ValueError(f"ArenaSpec.surface must be auto, ground or water, got {self.surface!r}")
        if not np.isfinite(self.size):
            raise ValueError(f"ArenaSpec.size must be finite, got {self.size}")
        for k, c in enumerate(fixed):  # what MuJoCo can compile: segments longer than its epsilon, RGBA
            if not (np.isfinite(c.radius) and c.radius >= MIN_CIRCLE_RADIUS):
                raise ValueError(f"ArenaSpec.circles[{k}].radius must be >= {MIN_CIRCLE_RADIUS} m, got {c.radius}")
            if len(c.rgba) != 4 or not all(0.0 <= v <= 1.0 for v in c.rgba):
                raise ValueError(f"ArenaSpec.circles[{k}].rgba must be 4 numbers in [0, 1], got {c.rgba}")

    @classmethod
    def paper(
        cls,
        inner_centers=((0.0, 0.0),),
        outer_radius: float = 1.15,
        inner_radius: float = 0.25,
        center=(0.0, 0.0),
        size: float | None = None,
        surface: Surface = "auto",
    ) -> ArenaSpec:
        """The paper's workspace: an outer circle (115 cm radius) and 25 cm inner circles at the sources."""
        outer = Circle(tuple(center), outer_radius, (0.05, 0.05, 0.05, 1.0))
        inner = tuple(Circle(tuple(c), inner_radius, (0.8, 0.1, 0.1, 1.0)) for c in inner_centers)
        return cls(size=size or 2.6 * outer_radius, circles=(outer, *inner), surface=surface)

    def surface_for(self, kind: str) -> str:
        """The surface robots of ``kind`` get: the given one, or with ``auto`` the kind's own medium."""
        if self.surface != "auto":
            return self.surface
        return kind_spec(kind).medium or "ground"


@dataclass(frozen=True)
class SourceMarker:
    """A lamp or signal source drawn as a coloured sphere on a mocap body (movable each step)."""

    pos: tuple[float, float, float]
    rgba: tuple[float, float, float, float] = (1.0, 0.85, 0.2, 1.0)
    radius: float = 0.05


def add_arena(spec: mujoco.MjSpec, arena: ArenaSpec, kind: str) -> None:
    """Add the floor or water plane, the drawn circles and a light to ``spec.worldbody``."""
    wb = spec.worldbody
    half = 0.5 * arena.size
    surface = arena.surface_for(kind)
    if surface == "ground":
        wb.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[half, half, 0.05],
            rgba=[0.92, 0.92, 0.9, 1.0],
            friction=[1.0, 0.005, 0.0001],
        )
        z_line = 0.0005
    else:
        wb.add_geom(
            name="water",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[half, half, 0.05],
            rgba=[0.2, 0.45, 0.7, 0.55],
            contype=0,
            conaffinity=0,
        )
        z_line = 0.001
    wb.add_light(name="sun", pos=[0.0, 0.0, 10.0], dir=[0.0, 0.0, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    angles = np.linspace(0.0, 2.0 * np.pi, _SEGMENTS + 1)
    for k, circle in enumerate(arena.circles):
        cx, cy = circle.center
        xs = cx + circle.radius * np.cos(angles)
        ys = cy + circle.radius * np.sin(angles)
        for s in range(_SEGMENTS):
            wb.add_geom(
                name=f"circle{k}_{s}",
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[xs[s], ys[s], z_line, xs[s + 1], ys[s + 1], z_line],
                size=[arena.line_width, 0.0, 0.0],
                rgba=list(circle.rgba),
                contype=0,
                conaffinity=0,
                group=2,
            )


def add_sources(spec: mujoco.MjSpec, sources) -> list[str]:
    """Add one mocap body with a visual sphere per source; return their body names in order."""
    names = []
    for k, src in enumerate(sources):
        body = spec.worldbody.add_body(name=f"source{k}", pos=list(map(float, src.pos)), mocap=True)
        body.add_geom(
            name=f"source{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[src.radius, 0.0, 0.0],
            rgba=list(src.rgba),
            contype=0,
            conaffinity=0,
            group=2,
        )
        names.append(body.name)
    return names
