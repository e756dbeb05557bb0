"""Quadrotor dynamics and control."""

import numpy as np
import pytest

from bmo3d.sim import build_world
from bmo3d.sim.quadrotor import GRAVITY, QuadParams


def test_hover_thrust_is_weight_and_one_metre_step_settles():
    world = build_world("quadrotor", 1, [[0.0, 0.0, 0.0]])
    mg = QuadParams().mass * GRAVITY
    assert world.positions()[0, 2] == pytest.approx(QuadParams.rest_height)  # on the ground
    world.set_targets([[0.0, 0.0, 1.0]])  # take off
    world.step(int(5.0 / world.dt))
    assert world.thrust()[0] == pytest.approx(mg, rel=0.01)
    assert world.positions()[0] == pytest.approx([0.0, 0.0, 1.0], abs=0.02)
    world.set_targets([[1.0, 0.0, 1.0]])  # 1 m step
    world.step(int(4.0 / world.dt))
    assert np.linalg.norm(world.positions()[0] - [1.0, 0.0, 1.0]) < 0.05
    assert world.arrived(0.05)[0]
    world.step(int(2.0 / world.dt))
    assert world.thrust()[0] == pytest.approx(mg, rel=0.01)


def test_motor_lag_delays_thrust():
    world = build_world("quadrotor", 1, [[0.0, 0.0, 0.0]])
    world.set_targets([[0.0, 0.0, 2.0]])
    world.step(1)
    first = world.thrust()[0]
    world.step(int(0.1 / world.dt))
    assert 0.0 < first < 0.5 * world.thrust()[0]


def test_disabled_quadrotor_falls_and_rests_on_ground():
    world = build_world("quadrotor", 2, [[0.0, 0.0, 3.0], [3.0, 0.0, 3.0]])
    world.set_targets([[0.0, 0.0, 3.0], [3.0, 0.0, 3.0]])
    world.enabled = [True, False]
    world.step(int(3.0 / world.dt))
    z = world.positions()[:, 2]
    assert z[0] == pytest.approx(3.0, abs=0.05)
    assert z[1] == pytest.approx(QuadParams.rest_height, abs=0.01)
    assert world.thrust()[1] < 1e-6


def test_yaw_is_held():
    world = build_world("quadrotor", 1, [[0.0, 0.0, 0.0]], yaws=[0.7])
    world.set_targets([[2.0, -1.0, 1.5]])
    world.step(int(6.0 / world.dt))
    assert world.yaws()[0] == pytest.approx(0.7, abs=0.01)
