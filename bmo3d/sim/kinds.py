"""The vehicle kinds: one :class:`Kind` record per kind, the one place that decides what a kind is.

Callers ask the record (``kind_spec(name).flies``, ``.planar``, ``.safety``, ``.driver_class()``)
instead of testing the kind's name. This module imports neither MuJoCo nor pymavlink (a kind's driver
module is imported when :meth:`Kind.driver_class` is called), but the package ``bmo3d.sim`` does.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Literal

import numpy as np


@dataclass(frozen=True)
class SafetySpec:
    """How the safety layer (:mod:`bmo3d.safety.layer`) guards one kind of robot.

    ``min_separation``: the default safety radius, the smallest centre distance kept (m): about two
    vehicle spans for an X500 (0.75 m) and a waterbot (0.6 m); for Bflybots, twice the 0.106 m disc
    about the footprint's centre that holds the whole robot (wheels included), plus 8 mm for the
    wheels' lag behind the filter's command at 125 Hz (the closest two came in the thirty lamp-mission
    runs was 0.216 m; with 0.23 m, 0.225 m. On MuJoCo floor contacts the wheels lagged more: 0.23 m
    with 18 mm for the lag let them come to 0.19 m, 0.22 m left one contact in thirty runs).
    ``gamma``: how fast a pair may close in on it (1/s), low enough that the vehicle brakes in time.
    ``every``: physics steps per filter update (the control period over which a command is held).
    """

    min_separation: float
    gamma: float
    every: int


@dataclass(frozen=True)
class Kind:
    """What one vehicle kind is, for the simulator, the mission loop and the MAVLink layer.

    ``driver``: ``"module:Class"`` of its MuJoCo driver (None: no physics, the point kind);
    ``dt``: physics timestep (s; the point kind's time per step); ``integrator``: MuJoCo's
    ``mjtIntegrator`` member without its ``mjINT_`` prefix; ``safety``: its safety layer (None: the
    point kind, which never collides); ``planar``: it keeps its own height, target z is ignored;
    ``flies``: it takes off and holds an altitude; ``hover_altitude``: where ``World.takeoff()``
    sends it (m); ``medium``: the surface it lives on when the arena says ``auto``;
    ``mav_type``: its ``MAV_TYPE_*`` name on MAVLink (None: not a MAVLink vehicle);
    ``mavlink_speed``: the speed per axis the bridge asks of it at most (m/s, well inside what
    each autopilot flies).
    """

    name: str
    driver: str | None
    dt: float
    integrator: str | None
    safety: SafetySpec | None
    planar: bool
    flies: bool
    hover_altitude: float | None
    medium: Literal["ground", "water"] | None
    mav_type: str | None
    mavlink_speed: float | None

    @property
    def physics(self) -> bool:
        """Whether it lives in a MuJoCo world (every kind but ``point``)."""
        return self.driver is not None

    @property
    def min_separation(self) -> float:
        """The default safety radius (m); 0 for a kind without a safety layer."""
        return 0.0 if self.safety is None else self.safety.min_separation

    @property
    def model_file(self) -> str:
        """The robot's MJCF file name in ``models/`` (its root body is named after the kind)."""
        return f"{self.name}.xml"

    def driver_class(self):
        """The driver class (imported now); ValueError for a kind without physics."""
        if self.driver is None:
            raise ValueError(f"robot kind {self.name!r} has no MuJoCo driver; physical kinds: {', '.join(PHYSICAL)}")
        module, cls = self.driver.split(":")
        return getattr(importlib.import_module(module), cls)

    def frame_z(self, z) -> np.ndarray:
        """(N,) attachment-frame heights for requested root heights ``z`` (the driver's rule)."""
        return self.driver_class().frame_z(np.asarray(z, dtype=float))


#: Physics timestep: 4 ms (250 Hz) for all. For quadrotors that is the rate of a typical PX4 attitude
#: loop and resolves the 12.5 ms motor lag (integrated exactly, not by Euler); waterbots are slow; the
#: Bflybot's wheel traction is computed implicitly by its driver (stable at any step; its tests run it
#: at 4 and 8 ms) and its one MuJoCo servo, the turret's, has its damping as joint damping, which Euler
#: integrates implicitly. Euler is the cheapest integrator (implicitfast cost a Bflybot step ~15%).
KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind(
            "quadrotor",
            driver="bmo3d.sim.quadrotor:QuadrotorDriver",
            dt=0.004,
            integrator="EULER",
            safety=SafetySpec(1.5, gamma=2.0, every=10),  # 25 Hz at dt = 4 ms
            planar=False,
            flies=True,
            hover_altitude=2.0,
            medium="ground",
            mav_type="MAV_TYPE_QUADROTOR",
            mavlink_speed=1.5,
        ),
        Kind(
            "waterbot",
            driver="bmo3d.sim.waterbot:WaterbotDriver",
            dt=0.004,
            integrator="EULER",
            safety=SafetySpec(1.0, gamma=1.0, every=10),
            planar=True,
            flies=False,
            hover_altitude=None,
            medium="water",
            mav_type="MAV_TYPE_SURFACE_BOAT",
            mavlink_speed=0.35,
        ),
        Kind(
            "bflybot",
            driver="bmo3d.sim.bflybot:BflybotDriver",
            dt=0.004,
            integrator="EULER",
            safety=SafetySpec(0.22, gamma=1.0, every=2),  # 125 Hz: the wheel servos lag
            planar=True,
            flies=False,
            hover_altitude=None,
            medium="ground",
            mav_type="MAV_TYPE_GROUND_ROVER",
            mavlink_speed=0.1,
        ),
        # points go exactly where they are sent (on a plane or a sphere): no physics, no collisions
        Kind(
            "point",
            driver=None,
            dt=1.0,
            integrator=None,
            safety=None,
            planar=False,
            flies=False,
            hover_altitude=None,
            medium=None,
            mav_type=None,
            mavlink_speed=None,
        ),
    )
}
#: The kinds with a MuJoCo model, in registry order.
PHYSICAL = tuple(name for name, k in KINDS.items() if k.physics)
#: The kinds that are MAVLink vehicles, in registry order.
MAVLINK_KINDS = tuple(name for name, k in KINDS.items() if k.mav_type is not None)


def kind_spec(name: str) -> Kind:
    """The record of kind ``name``; ValueError naming the known kinds otherwise."""
    try:
        return KINDS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown robot kind {name!r}; known: {', '.join(KINDS)}") from None
