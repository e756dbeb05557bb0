"""Frames at the MAVLink boundary: world ENU <-> MAVLink NED, geodetic origins, type masks.

The world (MuJoCo, the planner) is ENU: x east, y north, z up. MAVLink local frames are NED. The
conversion happens here and only here: ``(x, y, z)_ENU -> (y, x, -z)_NED`` and
``yaw_NED = pi/2 - yaw_ENU``. Geodetic conversions use a local tangent plane (equirectangular) about
an origin: metres-accurate over the few kilometres a swarm spans.
"""

from __future__ import annotations

import numpy as np

from bmo3d.conventions import wrap_angle

#: WGS-84 equatorial radius (m), used by the tangent-plane conversions.
EARTH_RADIUS = 6378137.0

# SET_POSITION_TARGET_* type_mask bits (POSITION_TARGET_TYPEMASK).
IGNORE_X, IGNORE_Y, IGNORE_Z = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
FORCE_SET = 512
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048
_IGNORE_POSITION = IGNORE_X | IGNORE_Y | IGNORE_Z
_IGNORE_VELOCITY = IGNORE_VX | IGNORE_VY | IGNORE_VZ
_IGNORE_ACCEL = IGNORE_AX | IGNORE_AY | IGNORE_AZ

#: Position only, yaw and yaw rate ignored: 3576, what PX4's offboard examples send.
POSITION_ONLY = _IGNORE_VELOCITY | _IGNORE_ACCEL | IGNORE_YAW | IGNORE_YAW_RATE
#: Position and yaw: 2552.
POSITION_YAW = POSITION_ONLY & ~IGNORE_YAW


def position_mask(with_yaw: bool = False) -> int:
    """The type_mask of a position setpoint (with or without yaw)."""
    return POSITION_YAW if with_yaw else POSITION_ONLY


def mask_uses_position(type_mask: int) -> bool:
    """Whether a setpoint with this type_mask carries a full position (x, y and z not ignored)."""
    return not (int(type_mask) & _IGNORE_POSITION)


def mask_uses_yaw(type_mask: int) -> bool:
    return not (int(type_mask) & IGNORE_YAW)


def enu_to_ned(p_enu: np.ndarray) -> np.ndarray:
    """``(..., 3)`` ENU -> NED: ``(x, y, z) -> (y, x, -z)``. Works for positions and velocities."""
    p = np.asarray(p_enu, dtype=float)
    return np.stack([p[..., 1], p[..., 0], -p[..., 2]], axis=-1)


def ned_to_enu(p_ned: np.ndarray) -> np.ndarray:
    """``(..., 3)`` NED -> ENU: ``(n, e, d) -> (e, n, -d)`` (the same swap, its own inverse)."""
    return enu_to_ned(p_ned)


def yaw_enu_to_ned(yaw_enu):
    """ENU yaw (from +x east, counter-clockwise) -> NED yaw (from north, clockwise), wrapped."""
    return wrap_angle(np.pi / 2.0 - np.asarray(yaw_enu, dtype=float))


def yaw_ned_to_enu(yaw_ned):
    return wrap_angle(np.pi / 2.0 - np.asarray(yaw_ned, dtype=float))


def ned_to_geodetic(p_ned: np.ndarray, origin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED ``(..., 3)`` about ``origin = (lat_deg, lon_deg, alt_m AMSL)`` -> (lat, lon, alt)."""
    lat0, lon0, alt0 = (float(v) for v in origin)
    p = np.asarray(p_ned, dtype=float)
    lat = lat0 + np.degrees(p[..., 0] / EARTH_RADIUS)
    lon = lon0 + np.degrees(p[..., 1] / (EARTH_RADIUS * np.cos(np.radians(lat0))))
    return lat, lon, alt0 - p[..., 2]


def geodetic_to_ned(lat, lon, alt, origin) -> np.ndarray:
    """(lat_deg, lon_deg, alt_m AMSL) -> local NED ``(..., 3)`` about ``origin``."""
    lat0, lon0, alt0 = (float(v) for v in origin)
    north = np.radians(np.asarray(lat, dtype=float) - lat0) * EARTH_RADIUS
    east = np.radians(np.asarray(lon, dtype=float) - lon0) * EARTH_RADIUS * np.cos(np.radians(lat0))
    return np.stack(np.broadcast_arrays(north, east, alt0 - np.asarray(alt, dtype=float)), axis=-1)


def origin_offset_enu(origin, swarm_origin) -> np.ndarray:
    """Where a vehicle's local origin sits in the swarm's ENU frame: ``(3,)`` metres."""
    return ned_to_enu(geodetic_to_ned(origin[0], origin[1], origin[2], swarm_origin))
