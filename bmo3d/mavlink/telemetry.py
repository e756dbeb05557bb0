"""Telemetry contents: one vectorised snapshot of the swarm per turn, and each message encoded from it.

:func:`snapshot` computes everything the messages need for all vehicles at once (positions in each
vehicle's local NED frame and on WGS-84, speeds, battery, landed state); :func:`encode` builds one
vehicle's message from it. The simulated sensors are healthy: a 3D GPS fix with 12 satellites
(HDOP 0.8), a 4S LiPo draining with the current of :mod:`bmo3d.mavlink.battery`.
"""

from __future__ import annotations

import math
import time

import numpy as np

from bmo3d.mavlink import battery, frames
from bmo3d.mavlink._pymavlink import mavlink as M
from bmo3d.mavlink.profiles import Mode

FIT_NAME = b"bmo_fit"
SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | M.MAV_SYS_STATUS_AHRS
    | M.MAV_SYS_STATUS_PREARM_CHECK
)
GPS_SATELLITES = 12
GPS_EPH_CM = 80  # HDOP 0.8
GPS_EPV_CM = 120
_UINT16_MAX = 65535


def snapshot(em, now: float) -> dict:
    """Everything telemetry needs, computed once for the whole swarm (vectorised)."""
    ap = em.ap
    pos_w, vel_w, yaw_w = em.backend.positions(), em.backend.velocities(), em.backend.yaws()
    ned = frames.enu_to_ned(pos_w - ap.origin_w)  # (N, 3) each vehicle's local frame
    vel_ned = frames.enu_to_ned(vel_w)  # (N, 3)
    lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(pos_w), em.cfg.origin)
    yaw = frames.yaw_enu_to_ned(yaw_w)  # (N,)
    return {
        "ms": int(em._elapsed(now) * 1000) & 0xFFFFFFFF,
        "ned": ned,
        "rel_alt": pos_w[:, 2] - ap.home_w[:, 2],  # (N,) above home
        "vel": vel_ned,
        "speed": np.hypot(vel_ned[:, 0], vel_ned[:, 1]),  # (N,) ground speed m/s
        "yaw": yaw,
        "hdg_deg": np.mod(np.degrees(yaw), 360.0),
        "lat": lat,
        "lon": lon,
        "alt": alt,
        "landed": ap.landed_state(),
        "battery": _battery(em, ap),
        "fence_on": ap.fence_active(),  # (N,) a geofence is set up: SYS_STATUS's GEOFENCE bit
        "breached": ap.breached,
        "fit": None,
        "pos_w": pos_w,
    }


def _battery(em, ap) -> dict:
    """The world's batteries when the mission models them (``[physics.battery]``), else the emulator's own."""
    physical = em.backend.battery()
    return ap.battery.state(ap.armed, ap.in_air()) if physical is None else battery.from_physics(*physical)


def _fitness(em, snap: dict) -> np.ndarray:
    if snap["fit"] is None:
        d = getattr(em.field, "dim", 2)
        snap["fit"] = np.asarray(em.field.value(snap["pos_w"][:, :d], em.backend.time), dtype=float)
    return snap["fit"]


def _e7(deg) -> int:
    return int(round(float(deg) * 1e7))


def encode(em, i: int, msg_id: int, s: dict):
    """Vehicle ``i``'s message ``msg_id`` from the snapshot ``s`` (None: nothing to send)."""
    mav, ap, prof = em.links[i].mav, em.ap, em.profile
    o = ap.home_geo[i] if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION else ap.origin_geo[i]
    if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
        mode = Mode(int(ap.mode[i]))
        armed = bool(ap.armed[i])
        state = M.MAV_STATE_ACTIVE if armed else M.MAV_STATE_STANDBY
        return mav.heartbeat_encode(
            prof.mav_type, prof.mav_autopilot, prof.base_mode(armed, mode), prof.custom_mode(mode), state
        )
    if msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        p, v = s["ned"][i], s["vel"][i]
        return mav.local_position_ned_encode(s["ms"], p[0], p[1], p[2], v[0], v[1], v[2])
    if msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
        return mav.attitude_encode(s["ms"], 0.0, 0.0, float(s["yaw"][i]), 0.0, 0.0, 0.0)
    if msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        v = s["vel"][i]
        return mav.global_position_int_encode(
            s["ms"],
            _e7(s["lat"][i]),
            _e7(s["lon"][i]),
            int(round(s["alt"][i] * 1000)),
            int(round(s["rel_alt"][i] * 1000)),
            int(v[0] * 100),
            int(v[1] * 100),
            int(v[2] * 100),
            int(round(s["hdg_deg"][i] * 100)) % 36000,
        )
    if msg_id == M.MAVLINK_MSG_ID_GPS_RAW_INT:
        return mav.gps_raw_int_encode(
            int(time.time() * 1e6),
            M.GPS_FIX_TYPE_3D_FIX,
            _e7(s["lat"][i]),
            _e7(s["lon"][i]),
            int(round(s["alt"][i] * 1000)),
            GPS_EPH_CM,
            GPS_EPV_CM,
            int(round(s["speed"][i] * 100)),
            int(round(s["hdg_deg"][i] * 100)) % 36000,
            GPS_SATELLITES,
        )
    if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
        b = s["battery"]
        fence = M.MAV_SYS_STATUS_GEOFENCE if s["fence_on"][i] else 0
        return mav.sys_status_encode(
            SENSORS | fence,
            SENSORS | fence,
            SENSORS | (0 if s["breached"][i] else fence),
            200,
            int(b["voltage_mv"][i]),
            int(b["current_ca"][i]),
            int(b["remaining"][i]),
            0,
            0,
            0,
            0,
            0,
            0,
        )
    if msg_id == M.MAVLINK_MSG_ID_BATTERY_STATUS:
        b = s["battery"]
        cells = [int(b["cell_mv"][i])] * b["cells"] + [_UINT16_MAX] * (10 - b["cells"])
        return mav.battery_status_encode(
            0,
            M.MAV_BATTERY_FUNCTION_ALL,
            M.MAV_BATTERY_TYPE_LIPO,
            32767,  # temperature unknown
            cells,
            int(b["current_ca"][i]),
            int(b["consumed_mah"][i]),
            -1,
            int(b["remaining"][i]),
        )
    if msg_id == M.MAVLINK_MSG_ID_VFR_HUD:
        flying = bool(ap.armed[i])
        return mav.vfr_hud_encode(
            float(s["speed"][i]),
            float(s["speed"][i]),
            int(s["hdg_deg"][i]) % 360,
            50 if flying and prof.flies else (20 if flying else 0),
            float(s["alt"][i]),
            float(-s["vel"][i][2]),
        )
    if msg_id == M.MAVLINK_MSG_ID_ALTITUDE:
        amsl, rel = float(s["alt"][i]), float(s["rel_alt"][i])
        return mav.altitude_encode(int(time.time() * 1e6), amsl, amsl, rel, rel, math.nan, rel)
    if msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
        return mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, int(s["landed"][i]))
    if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
        return mav.home_position_encode(
            _e7(o[0]),
            _e7(o[1]),
            int(round(o[2] * 1000)),
            *map(float, ap.local_ned(i, ap.home_w[i])),
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
        )
    if msg_id == M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
        return mav.gps_global_origin_encode(_e7(o[0]), _e7(o[1]), int(round(o[2] * 1000)), int(time.time() * 1e6))
    if msg_id == M.MAVLINK_MSG_ID_MISSION_CURRENT:
        return em.missions.current_message(i, mav)
    if msg_id == M.MAVLINK_MSG_ID_SYSTEM_TIME:
        return mav.system_time_encode(int(time.time() * 1e6), s["ms"])
    if msg_id == M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
        if em.field is None:
            return None
        return mav.named_value_float_encode(s["ms"], FIT_NAME, float(_fitness(em, s)[i]))
    if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        caps = (
            M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
            | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
            | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
            | prof.param_encoding
        )
        return mav.autopilot_version_encode(
            caps, prof.firmware_version | 0xFF, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0x0B3D0000 + i + 1
        )
    return None
