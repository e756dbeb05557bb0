"""The safety layer in real MuJoCo worlds: converging robots never touch with it, and collide without it."""

import numpy as np
import pytest

from bmo3d.sim import MIN_SEPARATION, build_world


def _converge(kind: str, safety: bool, n: int = 12, rounds: int = 3) -> tuple[int, float]:
    """``n`` robots on a grid sent toward their centre ``rounds`` times; (collisions, min distance)."""
    sep = MIN_SEPARATION[kind]
    pos = np.column_stack([np.arange(n) % 4, np.arange(n) // 4, np.zeros(n)]) * 1.3 * sep
    world = build_world(kind, n, pos, safety=safety)
    if kind == "quadrotor":
        world.takeoff(3.0)
        world.step(int(3.0 / world.dt))
    center = world.positions().mean(axis=0)
    for _ in range(rounds):
        p = world.positions()
        d = center - p
        d[:, 2] = 0.0
        world.set_targets(p + 0.6 * d)  # most of the way in at once: paths cross and crowd
        world.targets_adjusted = world.targets  # no target spreading: the safety layer alone
        world.driver.on_targets(world.state(), world.targets)
        world.step(int(4.0 / world.dt))
    return world.collision_events, world.min_distance


@pytest.mark.parametrize("kind", ["quadrotor", "waterbot", "bflybot"])
def test_converging_robots_never_touch_with_the_safety_layer(kind):
    collisions, closest = _converge(kind, safety=True)
    assert collisions == 0
    assert closest >= 0.9 * MIN_SEPARATION[kind]


@pytest.mark.parametrize("kind", ["quadrotor", "bflybot"])
def test_without_the_safety_layer_the_same_robots_collide(kind):
    collisions, closest = _converge(kind, safety=False)
    assert collisions > 0 and closest < 0.9 * MIN_SEPARATION[kind]
