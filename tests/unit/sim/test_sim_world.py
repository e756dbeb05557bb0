"""Swarm-level behaviour: separation, collisions, stability with many robots."""

import numpy as np
import pytest

from bmo3d.sim import MIN_SEPARATION, build_world


@pytest.mark.parametrize("kind,seconds", [("quadrotor", 6.0), ("waterbot", 14.0), ("bflybot", 5.0)])
def test_two_robots_with_the_same_target_stay_apart(kind, seconds):
    world = build_world(kind, 2, [[-1.0, 0.0, 0.0], [1.0, 0.3, 0.0]])
    world.set_targets([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    world.step(int(seconds / world.dt))
    d = np.linalg.norm(world.positions()[0, :2] - world.positions()[1, :2])
    assert d > 0.9 * MIN_SEPARATION[kind]
    assert world.count_collisions() == 0 and world.collision_events == 0


def test_collisions_are_counted():
    world = build_world("quadrotor", 3, [[0.0, 0.0, 0.0], [0.55, 0.0, 0.0], [5.0, 0.0, 0.0]])
    world.step(5)
    assert world.count_collisions() == 1  # the first two hulls overlap on the ground
    assert world.collision_events == 1


@pytest.mark.parametrize("kind", ["quadrotor", "waterbot", "bflybot"])
def test_twenty_robots_stay_finite(kind):
    rng = np.random.default_rng(0)
    n = 20
    pos = np.column_stack([np.arange(n) % 5, np.arange(n) // 5, np.zeros(n)]) * 1.2 * MIN_SEPARATION[kind]
    world = build_world(kind, n, pos)
    targets = pos + rng.uniform(-1, 1, (n, 3)) * np.array([1.0, 1.0, 0.0]) + np.array([0, 0, 1.5])
    world.set_targets(targets)
    world.step(int(2.0 / world.dt))
    for a in (world.data.qpos, world.data.qvel, world.positions(), world.yaws(), world.velocities()):
        assert np.isfinite(a).all()
    assert world.robot_body_ids.shape == (n,)


def test_the_lazy_state_from_qpos_reads_what_read_qpos_reads():
    for kind in ("quadrotor", "bflybot"):
        w = build_world(kind, 3, np.array([[0.0, 0.0, 2.0], [3.0, 0.0, 2.0], [0.0, 3.0, 2.0]]))
        w.set_targets(w.positions() + 1.0)
        w.step(50)
        full, lazy = w._idx.read_qpos(w.data), w._idx.read_qpos_lazy(w.data)
        for f in ("pos_w", "vel_w", "rot_wb", "quat_wb", "omega_b"):
            np.testing.assert_array_equal(getattr(lazy, f), getattr(full, f), err_msg=f"{kind} {f}")
