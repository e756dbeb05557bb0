"""The scene's look (bmo3d.sim.look): the physics model leaves out the geoms that only show, which moves
nothing, and the look's twin, posed from the physics, has them where the robots are."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bmo3d.sim.arena import ArenaSpec
from bmo3d.sim.kinds import PHYSICAL
from bmo3d.sim.look import shows_only, strip_shows_only
from bmo3d.sim.scene import build_scene, model_path
from bmo3d.sim.world import World


def _start(kind: str, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    xy = np.stack(np.meshgrid(np.arange(3), np.arange(2)), -1).reshape(-1, 2)[:n] * 2.5
    z = 2.0 if kind in ("quadrotor", "crazyflie") else 0.0
    return np.column_stack([xy, np.full(n, z)]), rng.uniform(-np.pi, np.pi, n)


@pytest.mark.parametrize("kind", PHYSICAL)
def test_the_physics_model_leaves_out_only_geoms_that_show(kind):
    robot = mujoco.MjSpec.from_file(str(model_path(kind)))
    kept = [g.name for g in robot.geoms if not shows_only(g)]
    gone = strip_shows_only(robot)
    assert [g.name for g in robot.geoms] == kept
    pos, yaw = _start(kind)
    physics = build_scene(kind, len(pos), pos, yaw, ArenaSpec(size=20.0))
    full = physics.look.model
    assert full.ngeom - physics.model.ngeom == gone * len(pos)
    assert (full.nbody, full.nq, full.nv, full.nmocap) == (
        physics.model.nbody,
        physics.model.nq,
        physics.model.nv,
        physics.model.nmocap,
    )
    np.testing.assert_array_equal(full.body_mass, physics.model.body_mass)
    np.testing.assert_array_equal(full.body_inertia, physics.model.body_inertia)
    if kind in ("quadrotor", "crazyflie"):  # their hub, arms and rotors only show
        assert gone == 3


@pytest.mark.parametrize("kind", PHYSICAL)
def test_robots_move_the_same_bits_without_the_geoms_that_only_show(kind):
    pos, yaw = _start(kind)
    worlds = [
        World(build_scene(kind, len(pos), pos, yaw, ArenaSpec(size=20.0), look=look), yaw) for look in (False, True)
    ]
    target = pos + np.array([1.5, -1.0, 0.5])
    for w in worlds:
        w.set_targets(target)
        w.step(400)
    a, b = (w.data for w in worlds)
    np.testing.assert_array_equal(a.qpos, b.qpos)
    np.testing.assert_array_equal(a.qvel, b.qvel)
    assert np.abs(a.qpos - worlds[0].model.qpos0).max() > 0.1  # they did move


def test_the_look_is_posed_where_the_physics_is():
    pos, yaw = _start("quadrotor")
    w = World(build_scene("quadrotor", len(pos), pos, yaw, ArenaSpec(size=20.0)), yaw)
    w.set_targets(pos + np.array([1.0, 0.0, 1.0]))
    w.step(200)
    look = w.look
    own, other = look.pose(w.data), look.pose(w.data, look.new_data())
    now = mujoco.MjData(w.model)  # the physics' kinematics at its state now (its own xpos lag a step)
    now.qpos[:] = w.data.qpos
    mujoco.mj_kinematics(w.model, now)
    for d in (own, other):
        np.testing.assert_array_equal(d.xpos, now.xpos)
        np.testing.assert_array_equal(d.xmat, now.xmat)
    frame = mujoco.mj_name2id(look.model, mujoco.mjtObj.mjOBJ_GEOM, "g0/r0/frame")
    body = look.model.geom_bodyid[frame]
    expected = now.xpos[body] + now.xmat[body].reshape(3, 3) @ look.model.geom_pos[frame]
    np.testing.assert_allclose(own.geom_xpos[frame], expected, atol=1e-12)
    assert own is not w.data and look.model is not w.model
