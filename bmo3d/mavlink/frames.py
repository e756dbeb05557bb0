"""Frames at the MAVLink boundary: world ENU <-> MAVLink NED, geodetic origins, type masks.

The world (MuJoCo, the planner) is ENU: x east, y north, z up. MAVLink local frames are NED. The
conversion happens here and only here: ``(x, y, z)_ENU -> (y, x, -z)_NED`` and
``yaw_NED = pi/2 - yaw_ENU``.

Geodetic conversions are on the WGS-84 ellipsoid: local NED is the tangent plane at the origin
(through earth-centred, earth-fixed coordinates, as pymap3d's ``ned2geodetic``, which the tests hold
them to), so the flat simulated world is that plane and a point 1 km off the origin lands within
millimetres of where a geodesic puts it (a sphere of the equatorial radius was off by 1.3 m per km).
Altitudes are heights over the ellipsoid; MAVLink's AMSL altitudes differ from those by the geoid's
undulation, constant to centimetres across a launch field. The plane rises over the ellipsoid by
``d^2 / 2R``: 8 cm at 1 km.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from bmo3d.core.conventions import wrap_angle

#: WGS-84: semi-major axis (m) and flattening, the ellipsoid of every geodetic conversion here.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
_B = WGS84_A * (1.0 - WGS84_F)  # semi-minor axis
_E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
_EP2B = _E2 / (1.0 - _E2) * _B  # second eccentricity squared times the semi-minor axis
_E2A = _E2 * WGS84_A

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


def _ecef(lat, lon, alt) -> np.ndarray:
    """Geodetic (degrees, m over the ellipsoid) -> earth-centred, earth-fixed ``(..., 3)`` metres."""
    la, lo = np.radians(lat), np.radians(lon)
    sl, cl = np.sin(la), np.cos(la)
    n = WGS84_A / np.sqrt(1.0 - _E2 * sl * sl)  # prime-vertical radius of curvature
    x, y, z = (n + alt) * cl * np.cos(lo), (n + alt) * cl * np.sin(lo), (n * (1.0 - _E2) + alt) * sl
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


@functools.lru_cache(maxsize=64)
def _origin_frame(lat0: float, lon0: float, alt0: float) -> tuple[np.ndarray, np.ndarray]:
    """The origin's earth-fixed position ``(3,)`` and its north, east, down unit vectors (rows, ``(3, 3)``)."""
    la, lo = math.radians(lat0), math.radians(lon0)
    sl, cl, so, co = math.sin(la), math.cos(la), math.sin(lo), math.cos(lo)
    axes = np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])
    return _ecef(lat0, lon0, alt0), axes


def _bowring(beta, r, z):
    """Geodetic latitude (rad) from a reduced latitude ``beta`` and the distances from the axis and the
    equator plane (Bowring 1976)."""
    sb, cb = np.sin(beta), np.cos(beta)
    return np.arctan2(z + _EP2B * (sb * sb * sb), r - _E2A * (cb * cb * cb))


def ned_to_geodetic(p_ned: np.ndarray, origin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED ``(..., 3)`` about ``origin = (lat_deg, lon_deg, alt_m)`` -> (lat, lon, alt) on WGS-84.

    Longitudes come back in ``(-180, 180]``; :func:`geodetic_to_ned` is the inverse (to nanometres).
    """
    lat0, lon0, alt0 = (float(v) for v in origin)
    o, axes = _origin_frame(lat0, lon0, alt0)
    q = o + np.asarray(p_ned, dtype=float) @ axes
    x, y, z = q[..., 0], q[..., 1], q[..., 2]
    r = np.hypot(x, y)
    # Bowring's iteration on the reduced latitude; two rounds are exact to nanometres within 2000 km
    # of the surface (one leaves up to 2 cm up there).
    lat = _bowring(np.arctan2(z, (1.0 - WGS84_F) * r), r, z)
    lat = _bowring(np.arctan2((1.0 - WGS84_F) * np.sin(lat), np.cos(lat)), r, z)
    sl, cl = np.sin(lat), np.cos(lat)
    alt = r * cl + z * sl - WGS84_A * np.sqrt(1.0 - _E2 * sl * sl)
    return np.degrees(lat), np.degrees(np.arctan2(y, x)), alt


def geodetic_to_ned(lat, lon, alt, origin) -> np.ndarray:
    """(lat_deg, lon_deg, alt_m) on WGS-84 -> local NED ``(..., 3)`` about ``origin`` (its tangent plane)."""
    lat0, lon0, alt0 = (float(v) for v in origin)
    q = _ecef(np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), np.asarray(alt, dtype=float))
    o, axes = _origin_frame(lat0, lon0, alt0)
    return (q - o) @ axes.T


def origin_offset_enu(origin, swarm_origin) -> np.ndarray:
    """Where a vehicle's local origin sits in the swarm's ENU frame: ``(3,)`` metres."""
    return ned_to_enu(geodetic_to_ned(origin[0], origin[1], origin[2], swarm_origin))
