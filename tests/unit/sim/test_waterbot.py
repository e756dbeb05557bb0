"""Waterbot hydrostatics and waypoint control."""

import numpy as np
import pytest

from bmo3d.sim import build_world
from bmo3d.sim.waterbot import WaterbotParams, segment_area, waterline_z


def test_segment_area_limits():
    r = 0.03
    assert segment_area(r, np.array([0.0, r, 2 * r, 3 * r])) == pytest.approx(
        [0.0, np.pi * r * r / 2, np.pi * r * r, np.pi * r * r]
    )


def test_floats_at_analytic_waterline_after_a_drop():
    world = build_world("waterbot", 1, [[0.0, 0.0, 0.0]])
    z0 = waterline_z(WaterbotParams(), float(world.model.body_subtreemass[world.robot_body_ids[0]]))
    q = world.data.qpos
    q[2] = z0 + 0.05  # dropped from 5 cm, tilted
    q[3:7] = [np.cos(0.1), np.sin(0.1), 0.0, 0.0]
    world.step(int(6.0 / world.dt))
    assert abs(world.positions()[0, 2] - z0) < 0.002
    assert np.linalg.norm(world.velocities()[0]) < 1e-3


def test_reaches_one_metre_waypoint_holding_heading():
    world = build_world("waterbot", 1, [[0.0, 0.0, 0.0]], yaws=[0.3])
    world.set_targets([[1.0, 0.0, 0.0]])
    world.step(int(16.0 / world.dt))
    assert np.linalg.norm(world.positions()[0, :2] - [1.0, 0.0]) < 0.05
    assert world.arrived(0.05)[0]
    assert world.yaws()[0] == pytest.approx(0.3, abs=0.02)


def test_disabled_waterbot_drifts_but_floats():
    world = build_world("waterbot", 1, [[0.0, 0.0, 0.0]])
    world.enabled = [False]
    world.set_targets([[1.0, 0.0, 0.0]])
    world.step(int(2.0 / world.dt))
    assert abs(world.positions()[0, 0]) < 1e-6
    assert world.driver.prop_thrust.max() == 0.0
