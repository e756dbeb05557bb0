"""Autopilot personalities: how PX4 and ArduPilot spell their modes, and what each vehicle kind is.

The emulator and the bridge think in a few generic modes (:class:`Mode`); a :class:`Profile` turns
them into the HEARTBEAT ``custom_mode`` and the MAV_CMD_DO_SET_MODE parameters of one autopilot and
vehicle kind, and back. Everything autopilot-specific is chosen here, once.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from bmo3d.errors import BmoInputError
from bmo3d.mavlink._pymavlink import mavlink


class Mode(enum.IntEnum):
    """Generic flight modes. OFFBOARD is PX4 OFFBOARD or ArduPilot GUIDED (setpoints obeyed)."""

    MANUAL = 0
    HOLD = 1
    OFFBOARD = 2
    TAKEOFF = 3
    LAND = 4
    RTL = 5


#: MAV_TYPE per world kind.
MAV_TYPES = {
    "quadrotor": mavlink.MAV_TYPE_QUADROTOR,
    "waterbot": mavlink.MAV_TYPE_SURFACE_BOAT,
    "bflybot": mavlink.MAV_TYPE_GROUND_ROVER,
}

AUTOPILOTS = ("px4", "ardupilot")

# PX4 main modes and AUTO sub modes (px4_custom_mode.h). custom_mode = main << 16 | sub << 24.
PX4_MAIN_MANUAL, PX4_MAIN_POSCTL, PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 1, 3, 4, 6
PX4_AUTO_TAKEOFF, PX4_AUTO_LOITER, PX4_AUTO_RTL, PX4_AUTO_LAND = 2, 3, 5, 6

_PX4 = {
    Mode.MANUAL: (PX4_MAIN_MANUAL, 0),
    Mode.HOLD: (PX4_MAIN_AUTO, PX4_AUTO_LOITER),
    Mode.OFFBOARD: (PX4_MAIN_OFFBOARD, 0),
    Mode.TAKEOFF: (PX4_MAIN_AUTO, PX4_AUTO_TAKEOFF),
    Mode.LAND: (PX4_MAIN_AUTO, PX4_AUTO_LAND),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_AUTO_RTL),
}
# ArduCopter and ArduRover (boats run Rover) mode numbers. Copter takes off inside GUIDED.
_COPTER = {Mode.MANUAL: 0, Mode.HOLD: 5, Mode.OFFBOARD: 4, Mode.TAKEOFF: 4, Mode.LAND: 9, Mode.RTL: 6}
_ROVER = {Mode.MANUAL: 0, Mode.HOLD: 4, Mode.OFFBOARD: 15, Mode.RTL: 11}
_COPTER_EXTRA = {17: Mode.HOLD, 2: Mode.MANUAL}  # BRAKE, ALT_HOLD
_ROVER_EXTRA = {5: Mode.HOLD}  # LOITER


def px4_custom_mode(main: int, sub: int = 0) -> int:
    return (int(main) << 16) | (int(sub) << 24)


def px4_split(custom_mode: int) -> tuple[int, int]:
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


@dataclass(frozen=True)
class Profile:
    """One autopilot flying one kind of vehicle."""

    autopilot: str  # "px4" | "ardupilot"
    kind: str  # "quadrotor" | "waterbot" | "bflybot"

    def __post_init__(self):
        if self.autopilot not in AUTOPILOTS:
            raise BmoInputError(f"--autopilot {self.autopilot!r}: expected one of {', '.join(AUTOPILOTS)}")
        if self.kind not in MAV_TYPES:
            raise BmoInputError(f"vehicle kind {self.kind!r}: expected one of {', '.join(MAV_TYPES)}")

    @property
    def flies(self) -> bool:
        return self.kind == "quadrotor"

    @property
    def mav_type(self) -> int:
        return MAV_TYPES[self.kind]

    @property
    def mav_autopilot(self) -> int:
        return mavlink.MAV_AUTOPILOT_PX4 if self.autopilot == "px4" else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def _table(self) -> dict:
        return _COPTER if self.flies else _ROVER

    def supports(self, mode: Mode) -> bool:
        if self.autopilot == "px4":
            return self.flies or mode not in (Mode.TAKEOFF, Mode.LAND)
        return mode in self._table

    def custom_mode(self, mode: Mode) -> int:
        """HEARTBEAT custom_mode of ``mode``."""
        if self.autopilot == "px4":
            return px4_custom_mode(*_PX4[Mode(mode)])
        return self._table[Mode(mode)]

    def set_mode_params(self, mode: Mode) -> tuple[float, float, float]:
        """MAV_CMD_DO_SET_MODE (176) params 1-3 that ask for ``mode``."""
        flag = float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if self.autopilot == "px4":
            main, sub = _PX4[Mode(mode)]
            return flag, float(main), float(sub)
        return flag, float(self._table[Mode(mode)]), 0.0

    def decode(self, custom_mode: int, sub_mode: int | None = None) -> Mode | None:
        """The generic mode of a HEARTBEAT ``custom_mode`` or of DO_SET_MODE (``custom_mode``=p2, ``sub_mode``=p3)."""
        if self.autopilot == "px4":
            main, sub = px4_split(custom_mode) if sub_mode is None else (int(custom_mode), int(sub_mode))
            for mode, (m, s) in _PX4.items():
                if m == main and (s == sub or (m != PX4_MAIN_AUTO and sub_mode is not None)):
                    return mode if self.supports(mode) else None
            if main == PX4_MAIN_POSCTL:
                return Mode.HOLD
            return None
        table = self._table
        extra = _COPTER_EXTRA if self.flies else _ROVER_EXTRA
        for mode, number in table.items():
            if number == int(custom_mode) and mode != Mode.TAKEOFF:
                return mode
        return extra.get(int(custom_mode))

    def base_mode(self, armed: bool, mode: Mode) -> int:
        f = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if mode != Mode.MANUAL:
            f |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        if mode in (Mode.HOLD, Mode.TAKEOFF, Mode.LAND, Mode.RTL):
            f |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        else:
            f |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if armed:
            f |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return f
