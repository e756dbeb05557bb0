"""COMMAND_LONG / COMMAND_INT to a vehicle of a :class:`~bmo3d.mavlink.vehicles.SwarmAutopilot`, answered as
PX4 or ArduPilot would: arming, modes, takeoff, land, RTL, mission start, reposition, ArduPilot's GUIDED item.

Every parameter is read through :class:`~bmo3d.mavlink.command_params.CommandParams`; one the command needs
that is NaN, inf, out of range or not an integer is DENIED, as both autopilots answer.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from bmo3d.mavlink import auto_flight, frames
from bmo3d.mavlink._pymavlink import mavlink
from bmo3d.mavlink.command_params import BadParam, CommandParams
from bmo3d.mavlink.profiles import Mode

if TYPE_CHECKING:
    from bmo3d.mavlink.vehicles import SwarmAutopilot

R = mavlink  # MAV_RESULT_* and MAV_CMD_* live on the dialect module
_ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
_DENIED = mavlink.MAV_RESULT_DENIED
_UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
_FAILED = mavlink.MAV_RESULT_FAILED
_FORCE = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2 magic that forces a disarm in the air


def command(ap: SwarmAutopilot, i: int, cmd: int, p, now: float) -> int:
    """Handle one COMMAND_LONG/COMMAND_INT (params p1..p7) for vehicle i; returns MAV_RESULT.

    A parameter the command needs that is NaN, inf, out of range or not an integer is DENIED,
    as PX4 and ArduPilot answer; parameters a command does not use are never read.
    """
    try:
        return _command(ap, i, cmd, p if isinstance(p, CommandParams) else CommandParams(p), now)
    except BadParam as exc:
        ap.events.append((i, f"command {cmd} denied: {exc}"))
        return _DENIED


def _command(ap: SwarmAutopilot, i: int, cmd: int, p: CommandParams, now: float) -> int:
    prof = ap.profile
    mode = Mode(int(ap.mode[i]))
    if cmd == R.MAV_CMD_COMPONENT_ARM_DISARM:
        arm = p.integer(1, 0, 1)
        if arm:
            if ap.armed[i]:
                return _ACCEPTED
            if mode not in prof.can_arm_in:
                ap.texts.append((i, mavlink.MAV_SEVERITY_CRITICAL, prof.arm_refusal_text))
                return prof.refused
            ap.armed[i] = True
            ap.goal_w[i] = ap.goal_w[i] if mode in (Mode.OFFBOARD, Mode.TAKEOFF) else ap.pos_w[i]
            if mode == Mode.OFFBOARD and not (prof.offboard_needs_stream and np.isfinite(ap.sp_w[i]).all()):
                ap.goal_w[i] = ap.pos_w[i]
            ap.events.append((i, "armed"))
            return _ACCEPTED
        if ap._in_air(i) and p.number(2, default=0.0) != _FORCE:
            return _DENIED
        ap.armed[i] = False
        ap.events.append((i, "disarmed"))
        return _ACCEPTED
    if cmd == R.MAV_CMD_NAV_TAKEOFF:
        if not prof.flies:
            return _UNSUPPORTED
        if prof.takeoff_in_guided and (not ap.armed[i] or mode != Mode.OFFBOARD or ap._in_air(i)):
            return _FAILED  # ArduPilot: armed, in GUIDED, on the ground
        p7 = p.number(7, -1e4, 1e5, default=math.nan)
        height = max(1.0, prof.takeoff_height(p7, float(ap.home_geo[i, 2]), ap.params[i]))
        if not ap.inside_fence(ap.home_w[i] + (0.0, 0.0, height), i):
            return _DENIED  # both autopilots refuse a takeoff above their fence
        ap._takeoff(i, height)
        return _ACCEPTED
    if cmd == R.MAV_CMD_NAV_LAND:
        if not prof.supports(Mode.LAND):
            return _UNSUPPORTED
        ap._set_mode(i, Mode.LAND)
        return _ACCEPTED
    if cmd == R.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        ap._set_mode(i, Mode.RTL)
        return _ACCEPTED
    if cmd == R.MAV_CMD_DO_SET_MODE:
        if not p.integer(1, 0, 255) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return _DENIED
        want = prof.decode_set_mode(p)
        if want is None:
            return _DENIED
        if want == Mode.OFFBOARD and prof.offboard_needs_stream and not ap.offboard_ready(i, now):
            return _REJECTED  # PX4: no setpoint yet, or the last one older than COM_OF_LOSS_T
        if want == Mode.TAKEOFF:
            return _command(ap, i, R.MAV_CMD_NAV_TAKEOFF, CommandParams((0,) * 6 + (math.nan,)), now)
        if want == Mode.AUTO and not mission_flyable(ap, i):
            return prof.refused
        if want == mode and want != Mode.HOLD:
            return _ACCEPTED
        ap._set_mode(i, want)
        return _ACCEPTED
    if cmd == R.MAV_CMD_MISSION_START:
        if not mission_flyable(ap, i):
            return prof.refused
        first = p.integer(1, 0, 2**16, default=0) if math.isfinite(p.p[0]) else 0
        items = ap.missions.mission(i)
        ap.missions.current[i] = first if ap.missions.first(i) <= first < len(items) else ap.missions.first(i)
        new_mission(ap, i)
        ap._set_mode(i, Mode.AUTO)
        return _ACCEPTED
    if cmd == R.MAV_CMD_DO_REPOSITION:
        return reposition(ap, i, p)
    if cmd == R.MAV_CMD_NAV_LOITER_UNLIM:
        ap._set_mode(i, Mode.HOLD)
        return _ACCEPTED
    return _UNSUPPORTED


def new_mission(ap: SwarmAutopilot, i: int) -> None:
    """A mission starts afresh: no jumps done, the vehicle's own speed."""
    ap.jumps = {key: n for key, n in ap.jumps.items() if key[0] != i}
    ap.auto_speed[i] = math.nan


def mission_flyable(ap: SwarmAutopilot, i: int) -> bool:
    """A mission is stored and passes the firmware's feasibility check (else STATUSTEXT says why)."""
    landed = not ap._in_air(i)
    why = "No mission available" if not ap.missions.has_mission(i) else ap.missions.infeasible(i, landed)
    if why:
        ap.texts.append((i, mavlink.MAV_SEVERITY_CRITICAL, why))
    return not why


def reposition(ap: SwarmAutopilot, i: int, p: CommandParams) -> int:
    """MAV_CMD_DO_REPOSITION: PX4 holds (AUTO.LOITER) there, ArduPilot flies there in GUIDED."""
    prof = ap.profile
    if p.frame is None:
        lat, lon = p.number(5, -90, 90), p.number(6, -180, 180)
    else:
        lat, lon = p.number(5, -9e8, 9e8) / 1e7, p.number(6, -1.8e9, 1.8e9) / 1e7
    alt = p.number(7, -1e4, 1e5, default=math.nan)
    relative = p.frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    amsl = float(ap.home_geo[i, 2])
    ned = frames.geodetic_to_ned(lat, lon, amsl, ap.swarm_origin)
    target = frames.ned_to_enu(ned)
    here = ap.pos_w[i]
    if math.isnan(alt):
        target[2] = here[2]
    else:
        target[2] = ap.home_w[i, 2] + (alt if relative else alt - amsl)
    if not prof.flies:
        target[2] = ap.ground_z[i]
    if not ap.inside_fence(target, i):
        return prof.refused
    want = prof.reposition_mode
    change = int(p.number(2, default=0.0)) & mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    if Mode(int(ap.mode[i])) != want and not change and prof.takeoff_in_guided:
        return _DENIED  # ArduPilot: not in GUIDED and not asked to change mode
    if prof.takeoff_in_guided and prof.flies and not ap._in_air(i):
        return _FAILED  # ArduCopter: take off first
    ap._set_mode(i, want)
    ap.goal_w[i] = target
    return _ACCEPTED


def guided_item(ap: SwarmAutopilot, i: int, item) -> int:
    """ArduPilot's GUIDED target as a MISSION_ITEM(_INT) with current = 2 (MAVProxy's ``guided``)."""
    prof = ap.profile
    if not prof.guided_items or ap.mode[i] != Mode.OFFBOARD:
        return mavlink.MAV_MISSION_ERROR
    if prof.flies and not ap._in_air(i):
        return mavlink.MAV_MISSION_ERROR
    target = auto_flight.item_point(ap, i, item)
    if not prof.flies:
        target[2] = ap.ground_z[i]
    if not np.isfinite(target).all() or not ap.inside_fence(target, i):
        return mavlink.MAV_MISSION_ERROR
    ap.goal_w[i] = target
    return mavlink.MAV_MISSION_ACCEPTED
