"""Frames at the MAVLink boundary (bmo3d.mavlink.frames): ENU and NED, type masks, local NED <-> WGS-84
latitude, longitude and height."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from bmo3d.mavlink import frames

A, F = 6378137.0, 1 / 298.257223563  # WGS-84
E2 = F * (2 - F)
ORIGIN = (47.0, 8.0, 400.0)


def _meridian_radius(lat_deg):
    s = math.sin(math.radians(lat_deg))
    return A * (1 - E2) / (1 - E2 * s * s) ** 1.5


def _prime_vertical_radius(lat_deg):
    return A / math.sqrt(1 - E2 * math.sin(math.radians(lat_deg)) ** 2)


def test_one_kilometre_north_and_east_agree_with_the_ellipsoid_to_a_centimetre():
    lat0, lon0, h0 = ORIGIN
    lat, lon, h = frames.ned_to_geodetic(np.array([[1000.0, 0.0, 0.0], [0.0, 1000.0, 0.0]]), ORIGIN)
    # North: 1 km of meridian arc at the origin's height, radius of curvature at the mid latitude.
    dlat = math.degrees(1000.0 / (_meridian_radius(lat0 + 0.0045) + h0))
    assert abs(lat[0] - lat0 - dlat) * math.radians(1) * _meridian_radius(lat0) < 0.01
    assert lon[0] == pytest.approx(lon0, abs=1e-12)
    # East: the tangent plane meets the meridian plane at (N + h0) cos(lat0) from the axis (exact).
    dlon = math.degrees(math.atan2(1000.0, (_prime_vertical_radius(lat0) + h0) * math.cos(math.radians(lat0))))
    assert lon[1] - lon0 == pytest.approx(dlon, abs=1e-11)  # 1e-11 deg is 1 micrometre here
    # The plane leaves the ellipsoid by d^2 / 2R: 8 cm at 1 km.
    assert h - h0 == pytest.approx(
        [1e6 / (2 * _meridian_radius(lat0)), 1e6 / (2 * _prime_vertical_radius(lat0))], abs=2e-3
    )
    # A sphere of the equatorial radius put the northern point 1.3 m short (0.13%, what issue 14 measured).
    sphere_dlat = math.degrees(1000.0 / A)
    assert (lat[0] - lat0 - sphere_dlat) * math.radians(1) * _meridian_radius(lat0) > 1.2


@pytest.mark.parametrize("origin", [ORIGIN, (-33.9, 151.2, 0.0), (89.99999, 0.0, 0.0), (0.0, 180.0, 10.0)])
def test_agrees_with_pymap3d_far_out_and_high_up(origin):
    pymap3d = pytest.importorskip("pymap3d")
    rng = np.random.default_rng(1)
    ned = np.column_stack(
        [rng.uniform(-1e5, 1e5, (300, 2)), rng.choice([-2e6, -1e4, 0.0, 1e4], 300)]
    )  # out 100 km, up 2000 km
    lat, lon, alt = frames.ned_to_geodetic(ned, origin)
    back = np.stack(pymap3d.geodetic2ned(lat, lon, alt, *origin), axis=-1)
    assert np.abs(back - ned).max() < 1e-6
    low = ned[np.abs(ned[:, 2]) <= 1e4]  # pymap3d's inverse is itself centimetres off 2000 km up
    lat, lon, alt = pymap3d.ned2geodetic(low[:, 0], low[:, 1], low[:, 2], *origin)
    assert len(low) > 20 and np.abs(frames.geodetic_to_ned(lat, lon, alt, origin) - low).max() < 1e-6


def test_geodetic_and_ned_round_trip_exactly():
    rng = np.random.default_rng(0)
    ned = np.column_stack([rng.uniform(-5e3, 5e3, (500, 2)), rng.uniform(-300, 5, 500)])
    for origin in (ORIGIN, (-33.9, 151.2, 0.0), (89.99999, 0.0, 0.0), (0.0, 180.0, 10.0)):
        lat, lon, alt = frames.ned_to_geodetic(ned, origin)
        assert np.all(np.abs(lat) <= 90) and np.all(np.abs(lon) <= 180)
        assert np.abs(frames.geodetic_to_ned(lat, lon, alt, origin) - ned).max() < 1e-6
        # a vehicle's own origin seen from the swarm origin is its offset in the swarm's ENU frame
        offset = frames.origin_offset_enu((lat[0], lon[0], alt[0]), origin)
        assert np.abs(offset - frames.ned_to_enu(ned[0])).max() < 1e-6


def test_scalars_give_one_point():
    ned = frames.geodetic_to_ned(47.001, 8.001, 390.0, ORIGIN)
    assert ned.shape == (3,) and ned[0] > 0 and ned[1] > 0 and ned[2] == pytest.approx(10.0, abs=0.02)


def test_a_global_setpoint_at_a_reported_position_lands_on_it():
    # The emulator reports lat/lon about the swarm origin; a vehicle 2 km out that is sent back such a
    # position (SET_POSITION_TARGET_GLOBAL_INT) flies to the same world point (about its own origin it was 0.8 m off).
    from bmo3d.mavlink import Profile
    from bmo3d.mavlink._pymavlink import mavlink as M
    from bmo3d.mavlink.vehicles import SwarmAutopilot

    ap = SwarmAutopilot(Profile("px4", "quadrotor"), np.array([[0.0, 0.0, 0.0], [2000.0, 1500.0, 0.0]]), ORIGIN)
    p_w = np.array([3500.0, -800.0, 25.0])
    lat, lon, alt = frames.ned_to_geodetic(frames.enu_to_ned(p_w), ORIGIN)
    msg = SimpleNamespace(
        type_mask=frames.POSITION_ONLY,
        coordinate_frame=M.MAV_FRAME_GLOBAL_INT,
        lat_int=float(lat) * 1e7,  # unrounded: the conversion, not the int32 encoding, is under test
        lon_int=float(lon) * 1e7,
        alt=float(alt),
    )
    assert ap.setpoint_global(1, msg, 0.0)
    assert np.abs(ap.sp_w[1] - p_w).max() < 1e-6


# --- pure functions -------------------------------------------------------------------------
def test_frames_enu_ned_and_yaw():
    p = np.array([[1.0, 2.0, 3.0]])
    assert np.allclose(frames.enu_to_ned(p), [[2.0, 1.0, -3.0]])
    assert np.allclose(frames.ned_to_enu(frames.enu_to_ned(p)), p)
    assert math.isclose(float(frames.yaw_enu_to_ned(0.0)), math.pi / 2)  # facing east
    assert math.isclose(float(frames.yaw_enu_to_ned(math.pi / 2)), 0.0, abs_tol=1e-12)  # facing north
    assert math.isclose(float(frames.yaw_enu_to_ned(2.0)), math.pi / 2 - 2.0)


def test_geodetic_round_trip_and_offset():
    o = (47.0, 8.0, 400.0)
    ned = np.array([[100.0, -50.0, -10.0]])
    lat, lon, alt = frames.ned_to_geodetic(ned, o)
    assert lat[0] > 47.0 and lon[0] < 8.0 and math.isclose(alt[0], 410.0, abs_tol=2e-3)  # the tangent plane rises 1 mm
    assert np.allclose(frames.geodetic_to_ned(lat, lon, alt, o), ned, atol=1e-6)
    assert np.allclose(frames.origin_offset_enu((lat[0], lon[0], alt[0]), o), [-50.0, 100.0, 10.0], atol=1e-6)


def test_type_masks():
    assert frames.POSITION_ONLY == 3576
    assert frames.mask_uses_position(3576) and not frames.mask_uses_position(3576 | 1)
