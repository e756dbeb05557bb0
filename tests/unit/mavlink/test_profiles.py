"""Autopilot profiles (bmo3d.mavlink.profiles): PX4's and ArduPilot's mode numbers and vehicle types."""

from bmo3d.mavlink import (
    Mode,
    Profile,
)
from bmo3d.mavlink._pymavlink import mavlink as M


def test_px4_and_ardupilot_mode_encoding():
    px = Profile("px4", "quadrotor")
    assert px.custom_mode(Mode.OFFBOARD) == 6 << 16
    assert px.decode(6 << 16) == Mode.OFFBOARD and px.decode(px.custom_mode(Mode.HOLD)) == Mode.HOLD
    assert px.set_mode_params(Mode.OFFBOARD) == (1.0, 6.0, 0.0)
    assert Profile("ardupilot", "quadrotor").custom_mode(Mode.OFFBOARD) == 4
    assert Profile("ardupilot", "bflybot").custom_mode(Mode.OFFBOARD) == 15
    assert Profile("ardupilot", "waterbot").mav_type == M.MAV_TYPE_SURFACE_BOAT
    assert Profile("px4", "bflybot").mav_type == M.MAV_TYPE_GROUND_ROVER
