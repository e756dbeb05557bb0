"""Bflybot turn-then-drive."""

import mujoco
import numpy as np
import pytest

from bmo3d.core.conventions import wrap_angle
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


def test_planar_root_is_the_world_pose_and_the_robot_stays_level():
    pos = np.array([[0.3, -0.2, 0.0], [-0.5, 0.4, 0.0]])
    yaws = np.array([0.7, -2.0])
    world = build_world("bflybot", 2, pos, yaws=yaws)
    assert world.positions() == pytest.approx(np.column_stack([pos[:, :2], [0.033, 0.033]]))
    assert world.yaws() == pytest.approx(yaws)
    world.set_targets(pos + [0.1, 0.1, 0.0])
    _settle(world, 5.0)
    mujoco.mj_forward(world.model, world.data)
    body = world.robot_body_ids
    assert world.positions() == pytest.approx(world.data.xpos[body], abs=1e-12)  # qpos is the world pose
    rot = world.data.xmat[body].reshape(-1, 3, 3)
    assert np.arctan2(rot[:, 1, 0], rot[:, 0, 0]) == pytest.approx(wrap_angle(world.yaws()), abs=1e-12)
    assert rot[:, :, 2] == pytest.approx(np.array([[0.0, 0.0, 1.0]] * 2))  # level: nothing tips it
    assert world.arrived(0.01).all()


def _ground(world):
    """(the driver, one wheel's grip (N), the robot's mass (kg))."""
    d = world.driver
    return d, d.ground.grip, world.model.body_subtreemass[world.robot_body_ids[0]]


def test_traction_stays_in_the_friction_cone():
    # a drive from rest asks more of the wheels than their grip: the robot accelerates at the cone's limit
    world = build_world("bflybot", 1, [[0.0, 0.0, 0.0]])
    driver, grip, mass = _ground(world)
    world.set_targets([[1.0, 0.0, 0.0]])
    speed = []
    for _ in range(int(0.3 / world.dt)):
        world.step()
        speed.append(world.velocities()[0, 0])
    accel = np.diff(np.concatenate([[0.0], speed])) / world.dt
    limit = 2.0 * grip / mass
    assert accel.max() <= limit * (1 + 1e-9)
    assert accel.max() > 0.99 * limit  # the cone binds at the start
    assert speed[-1] == pytest.approx(driver.p.v_max, rel=0.01)


@pytest.mark.parametrize("dt", [0.004, 0.008])
def test_a_sideways_slide_stops_without_ringing(dt):
    # a robot at rest knocked sideways at 0.5 m/s: friction stops the slide, and the stiff sideways law
    # (implicit) never reverses it, also at twice the kind's step
    world = build_world("bflybot", 1, [[0.0, 0.0, 0.0]], dt=dt)
    _, grip, _ = _ground(world)
    dof = world.scene.dof_adr[0]
    world.data.qvel[dof + 1] = 0.5
    slip, force = [], []
    for _ in range(int(0.3 / dt)):
        world.step()
        yaw, v = world.yaws()[0], world.velocities()[0]
        slip.append(-np.sin(yaw) * v[0] + np.cos(yaw) * v[1])  # sideways, body frame
        force.append(np.linalg.norm(world.data.qfrc_applied[dof : dof + 2]))
    slip = np.array(slip)
    assert slip.min() >= 0.0 and slip[-1] < 1e-6
    assert max(force) <= 2.0 * grip * (1 + 1e-9) and force[0] > 0.95 * 2.0 * grip  # sliding: friction
    assert np.linalg.norm(world.velocities()[0]) < 1e-6
