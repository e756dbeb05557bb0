"""Autopilot personalities: what PX4 and ArduPilot do differently, and what each vehicle kind is.

The emulator and the bridge think in a few generic modes (:class:`Mode`); a :class:`Profile` turns
them into the HEARTBEAT ``custom_mode`` and the MAV_CMD_DO_SET_MODE parameters of one autopilot and
vehicle kind, and back, and holds every other difference between the autopilots as a field or a
small method, set once from the autopilot's row of :data:`TRAITS`. Nothing outside this module
tests which autopilot it is.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

from bmo3d.core.errors import BmoInputError
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.mission_rules import ArduPilotMissionRules, MissionRules, Px4MissionRules
from bmo3d.mavlink.streams import ARDUPILOT_GROUPS
from bmo3d.sim.kinds import KINDS, MAVLINK_KINDS, Kind


class Mode(enum.IntEnum):
    """Generic flight modes. OFFBOARD is PX4 OFFBOARD or ArduPilot GUIDED (setpoints obeyed)."""

    MANUAL = 0
    HOLD = 1
    OFFBOARD = 2
    TAKEOFF = 3
    LAND = 4
    RTL = 5
    AUTO = 6  # flying the uploaded mission (PX4 AUTO.MISSION, ArduPilot AUTO)


#: MAV_TYPE per vehicle kind that has one (from the kind records of :mod:`bmo3d.sim.kinds`).
MAV_TYPES = {name: int(getattr(mavlink, str(KINDS[name].mav_type))) for name in MAVLINK_KINDS}

# PX4 main modes and AUTO sub modes (px4_custom_mode.h). custom_mode = main << 16 | sub << 24.
PX4_MAIN_MANUAL, PX4_MAIN_POSCTL, PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 1, 3, 4, 6
PX4_AUTO_TAKEOFF, PX4_AUTO_LOITER, PX4_AUTO_MISSION, PX4_AUTO_RTL, PX4_AUTO_LAND = 2, 3, 4, 5, 6

_PX4 = {
    Mode.MANUAL: (PX4_MAIN_MANUAL, 0),
    Mode.HOLD: (PX4_MAIN_AUTO, PX4_AUTO_LOITER),
    Mode.OFFBOARD: (PX4_MAIN_OFFBOARD, 0),
    Mode.TAKEOFF: (PX4_MAIN_AUTO, PX4_AUTO_TAKEOFF),
    Mode.LAND: (PX4_MAIN_AUTO, PX4_AUTO_LAND),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_AUTO_RTL),
    Mode.AUTO: (PX4_MAIN_AUTO, PX4_AUTO_MISSION),
}
# ArduCopter and ArduRover (boats run Rover) mode numbers. Copter takes off inside GUIDED.
_COPTER = {Mode.MANUAL: 0, Mode.HOLD: 5, Mode.OFFBOARD: 4, Mode.TAKEOFF: 4, Mode.LAND: 9, Mode.RTL: 6, Mode.AUTO: 3}
_ROVER = {Mode.MANUAL: 0, Mode.HOLD: 4, Mode.OFFBOARD: 15, Mode.RTL: 11, Mode.AUTO: 10}
_COPTER_EXTRA = {17: Mode.HOLD, 2: Mode.MANUAL}  # BRAKE, ALT_HOLD
_ROVER_EXTRA = {5: Mode.HOLD}  # LOITER

#: Fence action -> what the vehicle does (None: report only; "disarm": PX4 flight termination).
_PX4_FENCE_ACTIONS = {0: None, 1: None, 2: Mode.HOLD, 3: Mode.RTL, 4: "disarm", 5: Mode.LAND}
_COPTER_FENCE_ACTIONS = {0: None, 1: Mode.RTL, 2: Mode.LAND, 3: Mode.RTL, 4: Mode.HOLD, 5: Mode.RTL}
_ROVER_FENCE_ACTIONS = {0: None, 1: Mode.RTL, 2: Mode.HOLD, 3: Mode.RTL, 4: Mode.RTL, 5: Mode.HOLD}

#: PX4 COM_OBL_RC_ACT (offboard lost) -> what it does. Position, Altitude and Manual hold position in a
#: simulator without sticks; 6 (terminate) and 7 (disarm) cut the motors.
_PX4_OFFBOARD_LOSS = {
    **{k: Mode.HOLD for k in (0, 1, 2, 5)},
    3: Mode.RTL,
    4: Mode.LAND,
    6: "disarm",
    7: "disarm",
}

FenceAction = Mode | Literal["disarm"] | None
Limits = tuple[float, float, float]


def px4_custom_mode(main: int, sub: int = 0) -> int:
    return (int(main) << 16) | (int(sub) << 24)


def px4_split(custom_mode: int) -> tuple[int, int]:
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


class _Px4Modes:
    """PX4: a main mode and an AUTO sub mode, in custom_mode bits 16-23 and 24-31 (DO_SET_MODE p2, p3)."""

    @staticmethod
    def supports(mode: Mode, flies: bool) -> bool:
        return flies or mode not in (Mode.TAKEOFF, Mode.LAND)

    @staticmethod
    def custom_mode(mode: Mode, flies: bool) -> int:
        return px4_custom_mode(*_PX4[Mode(mode)])

    @staticmethod
    def set_mode_params(mode: Mode, flies: bool) -> tuple[float, float]:
        main, sub = _PX4[Mode(mode)]
        return float(main), float(sub)

    @classmethod
    def decode(cls, custom_mode: int, sub_mode: int | None, flies: bool) -> Mode | None:
        main, sub = px4_split(custom_mode) if sub_mode is None else (int(custom_mode), int(sub_mode))
        for mode, (m, s) in _PX4.items():
            if m == main and (s == sub or (m != PX4_MAIN_AUTO and sub_mode is not None)):
                return mode if cls.supports(mode, flies) else None
        if main == PX4_MAIN_POSCTL:
            return Mode.HOLD
        return None

    @classmethod
    def decode_set_mode(cls, p, flies: bool) -> Mode | None:
        return cls.decode(p.integer(2, 0, 255), p.integer(3, 0, 255), flies)


class _ArduPilotModes:
    """ArduPilot: one mode number per vehicle type (ArduCopter; ArduRover for boats and rovers)."""

    @staticmethod
    def _table(flies: bool) -> dict:
        return _COPTER if flies else _ROVER

    @classmethod
    def supports(cls, mode: Mode, flies: bool) -> bool:
        return mode in cls._table(flies)

    @classmethod
    def custom_mode(cls, mode: Mode, flies: bool) -> int:
        return cls._table(flies)[Mode(mode)]

    @classmethod
    def set_mode_params(cls, mode: Mode, flies: bool) -> tuple[float, float]:
        return float(cls._table(flies)[Mode(mode)]), 0.0

    @classmethod
    def decode(cls, custom_mode: int, sub_mode: int | None, flies: bool) -> Mode | None:
        for mode, number in cls._table(flies).items():
            if number == int(custom_mode) and mode != Mode.TAKEOFF:
                return mode
        return (_COPTER_EXTRA if flies else _ROVER_EXTRA).get(int(custom_mode))

    @classmethod
    def decode_set_mode(cls, p, flies: bool) -> Mode | None:
        return cls.decode(p.integer(2, 0, 2**32 - 1), None, flies)


def _px4_fence_limits(q: Mapping[str, float]) -> Limits:
    hor, ver = q["GF_MAX_HOR_DIST"], q["GF_MAX_VER_DIST"]  # 0: no limit
    return (hor if hor > 0 else math.inf), (ver if ver > 0 else math.inf), -math.inf


def _ardupilot_fence_limits(q: Mapping[str, float]) -> Limits:
    if q["FENCE_ENABLE"] < 0.5:
        return math.inf, math.inf, -math.inf
    bits = int(q["FENCE_TYPE"])  # 1 max altitude, 2 circle, 8 min altitude
    return (
        q["FENCE_RADIUS"] if bits & 2 else math.inf,
        q["FENCE_ALT_MAX"] if bits & 1 else math.inf,
        q["FENCE_ALT_MIN"] if bits & 8 else -math.inf,
    )


def _px4_fence_action(q: Mapping[str, float], flies: bool) -> FenceAction:
    return _PX4_FENCE_ACTIONS.get(int(q["GF_ACTION"]))


def _ardupilot_fence_action(q: Mapping[str, float], flies: bool) -> FenceAction:
    return (_COPTER_FENCE_ACTIONS if flies else _ROVER_FENCE_ACTIONS).get(int(q["FENCE_ACTION"]))


def _always(q: Mapping[str, float]) -> bool:
    return True


def _ardupilot_polygon_fence_on(q: Mapping[str, float]) -> bool:
    return q["FENCE_ENABLE"] >= 0.5 and bool(int(q["FENCE_TYPE"]) & 4)  # FENCE_TYPE bit 4: polygon


def _px4_offboard_loss(q: Mapping[str, float]) -> FenceAction:
    return _PX4_OFFBOARD_LOSS.get(int(q["COM_OBL_RC_ACT"]), Mode.HOLD)


def _no_offboard_loss(q: Mapping[str, float]) -> FenceAction:
    return None


def _px4_takeoff_height(p7: float, home_amsl: float, q: Mapping[str, float]) -> float:
    height = p7 - home_amsl  # param 7 is AMSL; NaN means MIS_TAKEOFF_ALT above home
    return q["MIS_TAKEOFF_ALT"] if math.isnan(height) else height


def _ardupilot_takeoff_height(p7: float, home_amsl: float, q: Mapping[str, float]) -> float:
    return p7 if p7 > 0 else 2.5  # param 7 is the height above home; unset or not positive: 2.5 m


_M = mavlink
#: Each autopilot's row: the values of :class:`Profile`'s autopilot fields.
TRAITS: dict[str, dict] = {
    "px4": dict(
        mav_autopilot=_M.MAV_AUTOPILOT_PX4,
        offboard_name="OFFBOARD",
        boot_mode=Mode.HOLD,
        offboard_needs_stream=True,
        takeoff_in_guided=False,
        accepts_offset_ned=False,
        offboard_loss_param="COM_OF_LOSS_T",
        rtl_alt_param="RTL_RETURN_ALT",
        rtl_alt_unit=1.0,
        # PX4's "normal" MAVLink mode (a GCS link; mavlink_main.cpp configure_streams_to_default), and bmo_fit
        stream_rates={
            _M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
            _M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
            _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
            _M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
            _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
            _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
            _M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
            _M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 0.1,
            _M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 5.0,
            _M.MAVLINK_MSG_ID_GPS_RAW_INT: 1.0,
            _M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
            _M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
            _M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
            _M.MAVLINK_MSG_ID_ALTITUDE: 1.0,
        },
        data_stream_groups=None,  # PX4 ignores REQUEST_DATA_STREAM
        param_encoding=_M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE,
        mission_limits={0: 2000, 1: 64, 2: 8},  # dataman: waypoints, fence points, safe points
        mission_home_at_0=False,
        mission_rules=Px4MissionRules,
        fence_inclusion_any=True,  # inside any inclusion polygon or circle (Geofence::isInsidePolygonOrCircle)
        refused=_M.MAV_RESULT_TEMPORARILY_REJECTED,
        arm_refusal_text="Arming denied: not in an armable mode",
        reposition_mode=Mode.HOLD,
        guided_items=False,
        uploaded_fence_on=_always,
        can_arm_in=frozenset({Mode.MANUAL, Mode.HOLD, Mode.OFFBOARD, Mode.TAKEOFF, Mode.AUTO}),
        firmware_version=(1 << 24) | (15 << 16),  # 1.15
        modes=_Px4Modes,
        fence_limits=_px4_fence_limits,
        fence_action=_px4_fence_action,
        takeoff_height=_px4_takeoff_height,
        offboard_loss_action=_px4_offboard_loss,
    ),
    "ardupilot": dict(
        mav_autopilot=_M.MAV_AUTOPILOT_ARDUPILOTMEGA,
        offboard_name="GUIDED",
        boot_mode=Mode.MANUAL,
        offboard_needs_stream=False,
        takeoff_in_guided=True,
        accepts_offset_ned=True,
        offboard_loss_param=None,
        rtl_alt_param="RTL_ALT",
        rtl_alt_unit=0.01,  # cm
        stream_rates={_M.MAVLINK_MSG_ID_HEARTBEAT: 1.0},  # the rest only as requested (SR0_* default 0)
        data_stream_groups=ARDUPILOT_GROUPS,
        param_encoding=_M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST,
        mission_limits={0: 700, 1: 70, 2: 10},  # SITL storage; FENCE_TOTAL; RALLY_TOTAL
        mission_home_at_0=True,
        mission_rules=ArduPilotMissionRules,
        fence_inclusion_any=False,  # inside every inclusion fence (AC_PolyFence_loader)
        refused=_M.MAV_RESULT_FAILED,
        arm_refusal_text="Arm: Mode not armable",
        reposition_mode=Mode.OFFBOARD,
        guided_items=True,
        uploaded_fence_on=_ardupilot_polygon_fence_on,
        can_arm_in=frozenset({Mode.MANUAL, Mode.HOLD, Mode.OFFBOARD}),  # AUTO, RTL, LAND: "Mode not armable"
        firmware_version=(4 << 24) | (5 << 16),  # 4.5
        modes=_ArduPilotModes,
        fence_limits=_ardupilot_fence_limits,
        fence_action=_ardupilot_fence_action,
        takeoff_height=_ardupilot_takeoff_height,
        offboard_loss_action=_no_offboard_loss,
    ),
}
AUTOPILOTS = tuple(TRAITS)


@dataclass(frozen=True)
class Profile:
    """One autopilot flying one kind of vehicle.

    The fields after ``autopilot`` and ``kind`` are what the autopilot does differently where an
    off-board planner can tell; they are set from its row of :data:`TRAITS`:

    - ``mav_autopilot``: MAV_AUTOPILOT_* of its HEARTBEAT; ``offboard_name``: what it calls
      :attr:`Mode.OFFBOARD` (OFFBOARD, GUIDED); ``boot_mode``: the mode it starts in.
    - ``offboard_needs_stream`` (PX4): setpoints are heard in any mode, OFFBOARD is accepted while
      the last one is younger than ``COM_OF_LOSS_T`` (PX4's OffboardChecks: one setpoint is enough),
      and the last one is the goal on entering OFFBOARD (or arming in it).
    - ``takeoff_in_guided`` (ArduCopter): NAV_TAKEOFF only when armed in GUIDED on the ground;
      GUIDED setpoints move it only once it flies and end its climb; at the top it stays in GUIDED
      (PX4 holds). Without it the vehicle also climbs to an OFFBOARD setpoint above it.
    - ``accepts_offset_ned``: SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_OFFSET_NED too.
    - ``offboard_loss_param``: the parameter (s) after which OFFBOARD without setpoints falls back
      to ``offboard_loss_action(params)`` (PX4 COM_OBL_RC_ACT; None: no such rule);
      ``rtl_alt_param`` and ``rtl_alt_unit`` (m per unit): RTL's height.
    - ``stream_rates``: message id -> Hz sent unasked (others only on SET_MESSAGE_INTERVAL);
      ``firmware_version``: AUTOPILOT_VERSION's flight_sw_version without its release-type byte.
    - ``data_stream_groups`` (ArduPilot): REQUEST_DATA_STREAM id -> (SR0_ suffix, message ids), None
      where the autopilot ignores REQUEST_DATA_STREAM; ``param_encoding``: how PARAM_VALUE carries
      integers (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE or _C_CAST).
    - ``mission_limits``: the most items per mission type (0 mission, 1 fence, 2 rally), more is
      MAV_MISSION_NO_SPACE; ``mission_home_at_0`` (ArduPilot): item 0 is home, flying starts at 1;
      ``mission_rules``: what the firmware's mission protocol accepts and answers (:mod:`~bmo3d.mavlink.mission_rules`);
      ``fence_inclusion_any``: inside one inclusion fence is enough (PX4) or all are needed (ArduPilot).
    - ``refused``: the COMMAND_ACK result of a mode change or an arming the vehicle refuses now;
      ``can_arm_in``: the modes it arms in (others: ``refused`` and STATUSTEXT ``arm_refusal_text``).
    - ``reposition_mode``: the mode MAV_CMD_DO_REPOSITION flies in (PX4 HOLD, ArduPilot GUIDED);
      ``guided_items`` (ArduPilot): a MISSION_ITEM with current = 2 is a GUIDED target;
      ``uploaded_fence_on(params)``: whether an uploaded fence (mission type 1) is enforced.
    - ``fence_limits(params)``: its own geofence around home, (max horizontal m, max height m, min
      height m), inf = none; ``fence_action(params, flies)``: what a breach makes it do (a Mode,
      ``"disarm"`` or None); ``takeoff_height(p7, home_amsl, params)``: NAV_TAKEOFF's height above
      home from param 7 (NaN when unset).
    """

    autopilot: str  # "px4" | "ardupilot"
    kind: str  # a kind of bmo3d.sim.kinds with a MAV_TYPE
    vehicle: Kind = field(init=False, repr=False, compare=False)
    mav_autopilot: int = field(init=False, repr=False, compare=False)
    offboard_name: str = field(init=False, repr=False, compare=False)
    boot_mode: Mode = field(init=False, repr=False, compare=False)
    offboard_needs_stream: bool = field(init=False, repr=False, compare=False)
    takeoff_in_guided: bool = field(init=False, repr=False, compare=False)
    accepts_offset_ned: bool = field(init=False, repr=False, compare=False)
    offboard_loss_param: str | None = field(init=False, repr=False, compare=False)
    rtl_alt_param: str = field(init=False, repr=False, compare=False)
    rtl_alt_unit: float = field(init=False, repr=False, compare=False)
    stream_rates: Mapping[int, float] = field(init=False, repr=False, compare=False)
    firmware_version: int = field(init=False, repr=False, compare=False)
    modes: type[_Px4Modes] | type[_ArduPilotModes] = field(init=False, repr=False, compare=False)
    fence_limits: Callable[[Mapping[str, float]], Limits] = field(init=False, repr=False, compare=False)
    fence_action: Callable[[Mapping[str, float], bool], FenceAction] = field(init=False, repr=False, compare=False)
    takeoff_height: Callable[[float, float, Mapping[str, float]], float] = field(init=False, repr=False, compare=False)
    offboard_loss_action: Callable[[Mapping[str, float]], FenceAction] = field(init=False, repr=False, compare=False)
    data_stream_groups: Mapping[int, tuple[str, tuple[int, ...]]] | None = field(init=False, repr=False, compare=False)
    param_encoding: int = field(init=False, repr=False, compare=False)
    mission_limits: Mapping[int, int] = field(init=False, repr=False, compare=False)
    mission_home_at_0: bool = field(init=False, repr=False, compare=False)
    mission_rules: MissionRules = field(init=False, repr=False, compare=False)
    fence_inclusion_any: bool = field(init=False, repr=False, compare=False)
    refused: int = field(init=False, repr=False, compare=False)
    can_arm_in: frozenset = field(init=False, repr=False, compare=False)
    arm_refusal_text: str = field(init=False, repr=False, compare=False)
    reposition_mode: Mode = field(init=False, repr=False, compare=False)
    guided_items: bool = field(init=False, repr=False, compare=False)
    uploaded_fence_on: Callable[[Mapping[str, float]], bool] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.autopilot not in TRAITS:
            raise BmoInputError(f"--autopilot {self.autopilot!r}: expected one of {', '.join(AUTOPILOTS)}")
        if self.kind not in MAV_TYPES:
            raise BmoInputError(f"vehicle kind {self.kind!r}: expected one of {', '.join(MAV_TYPES)}")
        object.__setattr__(self, "vehicle", KINDS[self.kind])
        for name, value in TRAITS[self.autopilot].items():
            object.__setattr__(self, name, value)

    @property
    def flies(self) -> bool:
        return self.vehicle.flies

    @property
    def mav_type(self) -> int:
        return MAV_TYPES[self.kind]

    def rtl_alt(self, params: Mapping[str, float]) -> float:
        """The height above home RTL climbs to first (m)."""
        return float(params[self.rtl_alt_param]) * self.rtl_alt_unit

    def supports(self, mode: Mode) -> bool:
        return self.modes.supports(mode, self.flies)

    def custom_mode(self, mode: Mode) -> int:
        """HEARTBEAT custom_mode of ``mode``."""
        return self.modes.custom_mode(mode, self.flies)

    def set_mode_params(self, mode: Mode) -> tuple[float, float, float]:
        """MAV_CMD_DO_SET_MODE (176) params 1-3 that ask for ``mode``."""
        return (float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), *self.modes.set_mode_params(mode, self.flies))

    def decode(self, custom_mode: int, sub_mode: int | None = None) -> Mode | None:
        """The generic mode of a HEARTBEAT ``custom_mode`` or of DO_SET_MODE (``custom_mode``=p2, ``sub_mode``=p3)."""
        return self.modes.decode(custom_mode, sub_mode, self.flies)

    def decode_set_mode(self, p) -> Mode | None:
        """The mode a MAV_CMD_DO_SET_MODE asks for, its params read through ``p.integer(k, lo, hi)``."""
        return self.modes.decode_set_mode(p, self.flies)

    def base_mode(self, armed: bool, mode: Mode) -> int:
        f = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode != Mode.MANUAL:
            f |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if mode in (Mode.HOLD, Mode.TAKEOFF, Mode.LAND, Mode.RTL, Mode.AUTO):
            f |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        else:
            f |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if armed:
            f |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return f
