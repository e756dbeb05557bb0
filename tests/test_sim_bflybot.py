"""Bflybot turn-then-drive."""

import numpy as np
import pytest

from bmo3d.conventions import wrap_angle
from bmo3d.sim import build_world


def _settle(world, seconds):
    world.step(int(seconds / world.dt))


def test_turns_to_bearing_and_drives_ten_centimetres():
    world = build_world("bflybot", 1, [[0.0, 0.0, 0.0]])
    _settle(world, 0.2)
    start = world.positions()[0, :2].copy()
    bearing = np.radians(120.0)
    target = start + 0.1 * np.array([np.cos(bearing), np.sin(bearing)])
    world.set_targets([[target[0], target[1], 0.0]])
    # the turn comes first
    for _ in range(int(4.0 / world.dt)):
        world.step()
        if world.driver.mode[0] != 1:
            break
    assert abs(np.degrees(wrap_angle(world.driver.imu_yaw(world.data)[0] - bearing))) < 3.0
    assert abs(np.degrees(wrap_angle(world.yaws()[0] - bearing))) < 3.0
    assert np.linalg.norm(world.positions()[0, :2] - start) < 0.005  # turned in place
    _settle(world, 3.0)
    assert world.arrived(0.01)[0]
    moved = world.positions()[0, :2] - start
    assert np.linalg.norm(moved) == pytest.approx(0.1, abs=0.01)
    assert np.linalg.norm(world.positions()[0, :2] - target) < 0.01


def test_disabled_bflybot_stays():
    world = build_world("bflybot", 2, [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    world.enabled = [True, False]
    world.set_targets([[0.1, 0.0, 0.0], [1.1, 0.0, 0.0]])
    _settle(world, 2.0)
    assert world.positions()[0, 0] > 0.09
    assert abs(world.positions()[1, 0] - 1.0) < 0.002


def test_turret_turns_the_ldr():
    world = build_world("bflybot", 1, [[0.0, 0.0, 0.0]])
    world.set_turret([np.pi / 2])
    world.step(int(1.5 / world.dt))
    assert world.driver.turret_angles(world.data)[0] == pytest.approx(np.pi / 2, abs=0.02)
    pos, view = world.ldr_poses()
    assert view[0] == pytest.approx([0.0, 1.0, 0.0], abs=0.03)
    assert pos[0, 1] == pytest.approx(0.02, abs=0.003)
