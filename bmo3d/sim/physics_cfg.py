"""The ``[physics]`` table: which aerodynamic effects a world feels, each off unless a mission asks.

    [physics]
    ground_effect = true          # thrust rises near the floor (per kind: bmo3d.sim.kinds.AeroSpec)
    downwash = true               # a drone below another is pushed down (and the safety layer keeps
                                  # drones outside each other's downwash ellipsoid)
    [physics.wind]                # a table switches it on ([physics.wind] alone: calm air)
    speed = 2.0                   # mean wind, m/s, blowing toward direction_deg (0 = +x, 90 = +y)
    turbulence = 0.5              # Dryden turbulence, m/s standard deviation per component
    [physics.battery]             # the kind's own pack unless its keys say otherwise
    [physics.current]             # a surface current, for robots on water
    speed = 0.2

The models and their sources are in :mod:`bmo3d.sim.aero`, :mod:`bmo3d.sim.wind` and
:mod:`bmo3d.sim.battery`.
"""

from __future__ import annotations

from dataclasses import dataclass

from bmo3d.core.validate import num
from bmo3d.sim.kinds import kind_spec

#: The strongest wind or current a mission may ask for (m/s): a storm is 25-30 m/s.
MAX_WIND = 60.0


@dataclass(frozen=True)
class WindCfg:
    """A mean wind plus Dryden turbulence and discrete gusts, the same for every robot at a point.

    ``speed`` (m/s) blows toward ``direction_deg`` (counter-clockwise from +x, the world's east);
    ``turbulence`` is each component's standard deviation (m/s) and ``length_scale`` the Dryden scale
    length of the horizontal components (m; the vertical one's is half of it, as near the ground in
    MIL-HDBK-1797); ``modes`` is how many random Fourier modes draw it. ``gusts_per_minute`` discrete
    "1 - cosine" gusts (MIL-F-8785C) of peak ``gust_speed`` (m/s) and ramp length ``gust_length`` (m)
    sweep downwind at the mean speed (at 1 m/s when calm), at seeded times.
    """

    speed: float = num(0.0, ge=0, le=MAX_WIND)
    direction_deg: float = num(0.0, ge=-360, le=360)
    turbulence: float = num(0.0, ge=0, le=MAX_WIND)
    length_scale: float = num(50.0, gt=0, le=1e5)
    modes: int = num(32, ge=1, le=4096)
    gusts_per_minute: float = num(0.0, ge=0, le=600)
    gust_speed: float = num(0.0, ge=0, le=MAX_WIND)
    gust_length: float = num(10.0, gt=0, le=1e5)


@dataclass(frozen=True)
class CurrentCfg:
    """A uniform surface current (m/s) toward ``direction_deg``: robots on water drift in it."""

    speed: float = num(0.0, ge=0, le=MAX_WIND)
    direction_deg: float = num(0.0, ge=-360, le=360)


@dataclass(frozen=True)
class BatteryCfg:
    """The flight pack: a LiPo of ``cells`` in series (None: the kind's own), ``capacity_mah``,
    ``charge`` at the start (0-1] and ``resistance_ohm`` (internal, whole pack)."""

    cells: int | None = num(None, ge=1, le=24)
    capacity_mah: float | None = num(None, gt=0, le=1e6)
    charge: float = num(1.0, gt=0, le=1)
    resistance_ohm: float | None = num(None, ge=0, le=100)


@dataclass(frozen=True)
class PhysicsCfg:
    """The effects a world feels: each off by default, so an existing mission flies as before."""

    ground_effect: bool = False
    downwash: bool = False
    wind: WindCfg | None = None
    battery: BatteryCfg | None = None
    current: CurrentCfg | None = None

    @property
    def any(self) -> bool:
        """Whether any effect is on."""
        return bool(self.ground_effect or self.downwash or self.wind or self.battery or self.current)


def refused_effect(cfg: PhysicsCfg, kind) -> str | None:
    """Why robots of ``kind`` (a :class:`~bmo3d.sim.kinds.Kind`) cannot fly ``cfg`` (one line naming the
    first effect it turns on that they do not feel), or None."""
    for name in ("ground_effect", "downwash", "wind", "battery", "current"):
        if getattr(cfg, name) and name not in kind.effects:
            feels = ", ".join(kind.effects) or "none of them"
            return f"physics.{name}: expected only the effects {kind.name} robots feel ({feels})"
    return None


#: Every effect off: what a world without a ``[physics]`` table feels.
NO_EFFECTS = PhysicsCfg()
#: Every effect on, with a light breeze: what the "all effects" tests and figures fly.
ALL_EFFECTS = PhysicsCfg(
    ground_effect=True,
    downwash=True,
    wind=WindCfg(speed=1.0, turbulence=0.3, length_scale=20.0, gusts_per_minute=2.0, gust_speed=1.0),
    battery=BatteryCfg(),
    current=CurrentCfg(speed=0.1),
)
_ALL_EFFECTS_KEYS = {
    "ground_effect": ["physics.ground_effect=true"],
    "downwash": ["physics.downwash=true"],
    "wind": [f"physics.wind.{k}={getattr(ALL_EFFECTS.wind, k)!r}" for k in ("speed", "turbulence", "length_scale")]
    + [f"physics.wind.{k}={getattr(ALL_EFFECTS.wind, k)!r}" for k in ("gusts_per_minute", "gust_speed")],
    "battery": ["physics.battery.charge=1.0"],
    "current": [f"physics.current.speed={ALL_EFFECTS.current.speed if ALL_EFFECTS.current else 0.0!r}"],
}


def all_effects_overrides(kind_name: str) -> list[str]:
    """``--set`` strings that turn on :data:`ALL_EFFECTS`' effects robots of ``kind_name`` feel."""
    feels = kind_spec(kind_name).effects
    return [o for name, keys in _ALL_EFFECTS_KEYS.items() if name in feels for o in keys]
