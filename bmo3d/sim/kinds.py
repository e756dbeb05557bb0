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
    ``vertical_separation``: the vertical radius of the ellipsoid kept about each drone when the
    mission models downwash (``[physics] downwash``; with another ``min_separation`` it scales with
    it); ``keep_out``: the fraction of the radii no robot ever comes inside (the rest is the margin for
    its lag behind the filter's command; what the property tests hold it to).
    """

    min_separation: float
    gamma: float
    every: int
    vertical_separation: float | None = None  # m; None: a sphere
    keep_out: float = 1.0


@dataclass(frozen=True)
class BatterySpec:
    """A kind's flight pack (a LiPo, :mod:`bmo3d.sim.battery`): ``cells`` in series, ``capacity_mah``,
    ``resistance_ohm`` (internal, whole pack), ``efficiency`` (ideal induced power of the rotors over
    the electrical power they draw: figure of merit, motors and drivers) and ``avionics_w`` (W)."""

    cells: int
    capacity_mah: float
    resistance_ohm: float
    efficiency: float
    avionics_w: float


@dataclass(frozen=True)
class AeroSpec:
    """A rotorcraft kind's aerodynamic constants (:mod:`bmo3d.sim.aero`).

    ``rotor_radius`` (m); ``rotor_z``: the rotor plane above the body origin (m); ``ground_coeff``: the
    ground effect's coefficient k in T / T_free = 1 + k (R / 4 z)^2; ``downwash``: (C1 N, C2, C3 m) of
    gym-pybullet-drones' downwash law; ``battery``: its pack.
    """

    rotor_radius: float
    rotor_z: float
    ground_coeff: float
    downwash: tuple[float, float, float]
    battery: BatterySpec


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
    each autopilot flies); ``max_payload``: what it can carry (kg; 0: nothing); ``aero``: its
    rotors' aerodynamics (None: no rotors: no ground effect, downwash or battery sag); ``effects``:
    the ``[physics]`` effects it feels (:mod:`bmo3d.sim.effects`).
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
    max_payload: float = 0.0
    aero: AeroSpec | None = None
    effects: tuple[str, ...] = ()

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


_R_CF, _R_X500 = 0.0231348, 0.127  # prop radius: cf2x.urdf's prop_radius; the X500's 10-inch props
_W_CF, _W_X500 = 0.027 * 9.81, 2.0 * 9.81  # weights (N)
#: Crazyflie: ground effect and downwash as gym-pybullet-drones identified them for the cf2x
#: (``gnd_eff_coeff`` 11.36859; ``dw_coeff_1..3`` 2267.18, 0.16, -0.11, from experiments at the Dynamic
#: Systems Lab by SiQi Zhou). Battery: the stock 1S 250 mAh LiPo (Bitcraze); efficiency set so that a
#: hover lasts the ~7 min Bitcraze quotes; resistance assumed (a small LiPo's ~0.1 ohm).
CRAZYFLIE_AERO = AeroSpec(
    rotor_radius=_R_CF,
    rotor_z=0.008,
    ground_coeff=11.36859,
    downwash=(2267.18, 0.16, -0.11),
    battery=BatterySpec(cells=1, capacity_mah=250.0, resistance_ohm=0.1, efficiency=0.14, avionics_w=0.3),
)
#: X500: no identified tables are published; ground effect to first order in Cheeseman and Bennett
#: (1955, T / T_free = 1 / (1 - (R / 4z)^2) ~ 1 + (R / 4z)^2), downwash by the Crazyflie's law scaled by
#: geometric similarity (the same push per weight at the same offsets in rotor radii: C1 by weight,
#: C3 by radius). Battery: a 4S 5 000 mAh pack; efficiency set for an assumed ~18 min hover.
X500_AERO = AeroSpec(
    rotor_radius=_R_X500,
    rotor_z=0.06,
    ground_coeff=1.0,
    downwash=(2267.18 * _W_X500 / _W_CF, 0.16, -0.11 * _R_X500 / _R_CF),
    battery=BatterySpec(cells=4, capacity_mah=5000.0, resistance_ohm=0.02, efficiency=0.5, avionics_w=5.0),
)

_ROTORCRAFT = ("ground_effect", "downwash", "wind", "battery")

#: Physics timestep: 4 ms (250 Hz) for all but the Crazyflie (2 ms: its firmware's 500 Hz attitude
#: loop). For quadrotors that is the rate of a typical PX4 attitude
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
            # 25 Hz at 4 ms; with every effect on, the closest two came in quadrotor_sources was 0.998 of
            # the radii (2.9945 m of 3): keep_out 0.95, as the mission tests' tracking slack allows 0.9
            safety=SafetySpec(1.5, gamma=2.0, every=10, vertical_separation=3.0, keep_out=0.95),
            planar=False,
            flies=True,
            hover_altitude=2.0,
            medium="ground",
            mav_type="MAV_TYPE_QUADROTOR",
            mavlink_speed=1.5,
            max_payload=1.5,  # Holybro's figure for the X500 V2
            aero=X500_AERO,
            effects=_ROTORCRAFT,
        ),
        # Crazyswarm's keep-out ellipsoid, 0.24 m across and 0.6 m up (Hoenig et al., T-RO 2018: radii
        # 0.12 and 0.3 per drone), plus a quarter for the lag of the firmware's velocity response (the
        # closest two came in the lamp mission was 0.25 m); Crazyflies speak CRTP, not MAVLink
        Kind(
            "crazyflie",
            driver="bmo3d.sim.crazyflie:CrazyflieDriver",
            dt=0.002,
            integrator="EULER",
            safety=SafetySpec(0.3, gamma=1.0, every=20, vertical_separation=0.75, keep_out=0.8),  # 25 Hz at dt = 2 ms
            planar=False,
            flies=True,
            hover_altitude=1.0,
            medium="ground",
            mav_type=None,
            mavlink_speed=None,
            max_payload=0.015,  # Bitcraze: 15 g
            aero=CRAZYFLIE_AERO,
            effects=_ROTORCRAFT,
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
            effects=("wind", "current"),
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
