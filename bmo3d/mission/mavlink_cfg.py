"""The ``[mavlink]`` table of a mission: origin, geofence, safety policies, rates, as typed dataclasses.

:class:`MavlinkCfg` is the type of ``Mission.mavlink``, built and checked when the mission is
loaded (:func:`bmo3d.core.validate.build`), so a typo in the table is refused before anything runs. Every
key has a default drawn from the rest of the mission (arena, vehicles, BMO step), so a mission
without a ``[mavlink]`` table still flies safely in simulation. Errors name the key, e.g.
``mavlink.geofence.ceiling: expected a number > floor``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from bmo3d.core.validate import num
from bmo3d.mission.autopilot_params import check_fence_params

#: The PX4 SITL default location (Zurich): the geodetic position of the swarm frame's (0, 0, 0).
DEFAULT_ORIGIN = [47.397742, 8.545594, 488.0]


@dataclass(frozen=True)
class GeofenceCfg:
    """Where setpoints may go, in the swarm's ENU frame (m). ``box``: ``min``..``max`` [x, y];
    ``cylinder``: ``center`` [x, y] and ``radius``. ``floor``/``ceiling``: height above the origin
    (flying vehicles). ``margin`` shrinks the fence inwards. Unset fields come from the arena."""

    shape: Literal["box", "cylinder"] = "box"
    min: list[float] | None = None
    max: list[float] | None = None
    center: list[float] | None = None
    radius: float | None = num(None, gt=0)
    floor: float = 1.0
    ceiling: float | None = None
    margin: float = num(0.0, ge=0)

    def __post_init__(self):
        for key in ("min", "max", "center"):
            v = getattr(self, key)
            if v is not None and len(v) != 2:
                raise ValueError(f"{key}: expected [x, y], got {v!r}")
        if self.ceiling is not None and self.ceiling <= self.floor:
            raise ValueError(f"ceiling: expected a number > floor ({self.floor}), got {self.ceiling!r}")


@dataclass(frozen=True)
class MavlinkCfg:
    """Bridge and emulator settings.

    ``origin``: [lat, lon, alt AMSL] of the swarm frame's origin (vehicles' positions are aligned
    through their own GPS_GLOBAL_ORIGIN). ``altitude``: flying height (m, default the mission's
    ``vehicles.altitude``). ``min_separation``: the smallest centre distance kept between two
    vehicles (m, default the mission's ``vehicles.min_separation``, else the simulator's per kind);
    the safety layer keeps ``separation_margin`` (a fraction) more, for tracking errors.
    ``carrot_s``: how far ahead along its safe velocity each setpoint is (s); ``max_speed``: the
    speed per axis the bridge asks at most (m/s, default per kind); ``offboard_timeout_s``: how long
    a refused OFFBOARD/GUIDED is retried. ``lost_after_s``: heartbeat silence that marks a vehicle
    lost. ``on_return``: what a lost vehicle that comes back is told (``hold`` or ``rtl``); it does
    not rejoin. ``on_exit``: what every vehicle is told on Ctrl-C, a planner error or the end
    (``hold``, ``land`` or ``rtl``). ``vehicle_fence``: the simulated vehicles' own geofence
    (``bmo3d sim``), as autopilot parameters: PX4 ``GF_ACTION``/``GF_MAX_HOR_DIST``/``GF_MAX_VER_DIST``,
    ArduPilot ``FENCE_ENABLE``/``FENCE_TYPE``/``FENCE_ACTION``/``FENCE_RADIUS``/``FENCE_ALT_MAX``/
    ``FENCE_ALT_MIN``; off unless set, as on a fresh autopilot.
    """

    origin: list[float] = field(default_factory=lambda: list(DEFAULT_ORIGIN))
    autopilot: Literal["px4", "ardupilot"] = "px4"
    geofence: GeofenceCfg = field(default_factory=GeofenceCfg)
    altitude: float | None = num(None, gt=0)
    min_separation: float | None = num(None, ge=0)
    separation_margin: float = num(0.25, ge=0, le=2)
    carrot_s: float = num(1.0, ge=0.2, le=10)
    max_speed: float | None = num(None, gt=0)
    offboard_timeout_s: float = num(10.0, gt=0)
    setpoint_rate_hz: float = num(20.0, ge=10, le=100)
    lost_after_s: float = num(3.0, gt=0)
    on_return: Literal["hold", "rtl"] = "hold"
    on_exit: Literal["hold", "land", "rtl"] = "hold"
    arrive_tol: float | None = num(None, gt=0)
    connect_timeout_s: float = num(30.0, gt=0)
    takeoff_timeout_s: float = num(30.0, gt=0)
    gcs_system_id: int = num(255, ge=1, le=255)
    offboard_loss_s: float = num(1.0, gt=0)
    vehicle_fence: dict[str, float] = field(default_factory=dict)

    def __post_init__(self):
        if len(self.origin) != 3 or not (-90 <= self.origin[0] <= 90 and -180 <= self.origin[1] <= 180):
            raise ValueError(f"origin: expected [lat, lon, alt] in degrees and metres, got {self.origin!r}")
        if self.vehicle_fence:
            check_fence_params(self.vehicle_fence)
