"""Frames at the MAVLink boundary: world ENU <-> MAVLink NED, geodetic origins, type masks.

The world (MuJoCo, the planner) is ENU: x east, y north, z up. MAVLink local frames are NED. The
conversion happens here and only here: ``(x, y, z)_ENU -> (y, x, -z)_NED`` and
``yaw_NED = pi/2 - yaw_ENU``.

Geodetic conversions are on the WGS-84 ellipsoid (pymap3d): local NED is the tangent plane at the
origin, so the flat simulated world is that plane and a point 1 km off the origin lands within
millimetres of where a geodesic puts it (a sphere of the equatorial radius was off by 1.5 m per km).
Altitudes are taken as heights over the ellipsoid; MAVLink's AMSL altitudes differ from those by the
geoid's undulation, which is constant to centimetres across a launch field.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from bmo3d.conventions import wrap_angle

#: The ellipsoid of every geodetic conversion at the MAVLink boundary.
WGS84 = pymap3d.Ellipsoid.from_name("wgs84")

# SET_POSITION_TARGET_* type_mask bits (POSITION_TARGET_TYPEMASK).
IGNORE_X, IGNORE_Y, IGNORE_Z = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AX, IGNORE_AY, IGNORE_AZ = 64, 128, 256
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048
_IGNORE_POSITION = IGNORE_X | IGNORE_Y | IGNORE_Z
_IGNORE_VELOCITY = IGNORE_VX | IGNORE_VY | IGNORE_VZ
_IGNORE_ACCEL = IGNORE_AX | IGNORE_AY | IGNORE_AZ

#: Position only, yaw and yaw rate ignored: 3576, what PX4's offboard examples send.
POSITION_ONLY = _IGNORE_VELOCITY | _IGNORE_ACCEL | IGNORE_YAW | IGNORE_YAW_RATE


def mask_uses_position(type_mask: int) -> bool:
    """Whether a setpoint with this type_mask carries a full position (x, y and z not ignored)."""
    return not (int(type_mask) & _IGNORE_POSITION)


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


def ned_to_geodetic(p_ned: np.ndarray, origin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED ``(..., 3)`` about ``origin = (lat_deg, lon_deg, alt_m)`` -> (lat, lon, alt) on WGS-84.

    Longitudes come back in ``(-180, 180]``; the inverse is :func:`geodetic_to_ned` (round trip to nanometres).
    """
    lat0, lon0, alt0 = (float(v) for v in origin)
    p = np.asarray(p_ned, dtype=float)
    lat, lon, alt = pymap3d.ned2geodetic(p[..., 0], p[..., 1], p[..., 2], lat0, lon0, alt0, ell=WGS84)
    return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), np.asarray(alt, dtype=float)


def geodetic_to_ned(lat, lon, alt, origin) -> np.ndarray:
    """(lat_deg, lon_deg, alt_m) on WGS-84 -> local NED ``(..., 3)`` about ``origin`` (its tangent plane)."""
    lat0, lon0, alt0 = (float(v) for v in origin)
    lat, lon, alt = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lat, lon, alt)))
    north, east, down = pymap3d.geodetic2ned(lat, lon, alt, lat0, lon0, alt0, ell=WGS84)
    return np.stack(np.broadcast_arrays(north, east, down), axis=-1)


def origin_offset_enu(origin, swarm_origin) -> np.ndarray:
    """Where a vehicle's local origin sits in the swarm's ENU frame: ``(3,)`` metres."""
    return ned_to_enu(geodetic_to_ned(origin[0], origin[1], origin[2], swarm_origin))
