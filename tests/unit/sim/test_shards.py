"""A swarm split into several MuJoCo models (bmo3d.sim.shards) moves as one model while no robots touch."""

import numpy as np
import pytest

from bmo3d.sim.build import build_world
from bmo3d.sim.shards import ShardedWorld, shard_members


def _swarm(kind: str, shard_robots: int | None):
    spacing = {"bflybot": 0.5, "waterbot": 2.0}[kind]
    rng = np.random.default_rng(1)
    grid = np.stack(np.meshgrid(np.arange(8), np.arange(5)), -1).reshape(-1, 2) * spacing
    pos = np.c_[grid + rng.uniform(-0.05, 0.05, grid.shape), np.zeros(len(grid))]
    w = build_world(kind, len(pos), pos, yaws=rng.uniform(-3, 3, len(pos)), shard_robots=shard_robots)
    w.set_targets(pos + np.c_[rng.uniform(-0.4, 0.4, (len(pos), 2)) * spacing, np.zeros(len(pos))])
    w.step(300)
    w.enabled = np.arange(len(pos)) != 3
    w.set_targets(pos)
    w.step(200)
    return w


@pytest.mark.parametrize("kind", ["bflybot", "waterbot"])
def test_a_sharded_swarm_moves_bit_for_bit_as_one_model(kind):
    one, split = _swarm(kind, None), _swarm(kind, 8)
    assert isinstance(split, ShardedWorld) and len(split.scenes) == 5 and not isinstance(one, ShardedWorld)
    for f in ("positions", "yaws", "velocities"):
        assert np.array_equal(getattr(one, f)(), getattr(split, f)())
    assert np.array_equal(one.arrived(0.05), split.arrived(0.05))
    assert one.min_distance == split.min_distance and split.collision_events == 0
    with pytest.raises(AttributeError, match="no single model"):
        _ = split.model


def test_robots_in_different_shards_are_kept_apart_and_their_contacts_counted():
    # two Bflybots head-on: with the safety layer they stop apart; without it they meet, and the meeting
    # is counted although MuJoCo never sees the two together (each is in its own shard)
    pos = np.array([[0.0, 0, 0], [0.6, 0, 0], [5.0, 5, 0]])
    yaw = np.array([0.0, np.pi, 0.0])
    for safety in (True, False):
        w = build_world("bflybot", 3, pos, yaws=yaw, safety=safety, shard_robots=1)
        assert isinstance(w, ShardedWorld)
        assert len(w.scenes) == 3 and w.shard_of[0] != w.shard_of[1]
        w.set_targets(pos[[1, 0, 2]])
        w.step(1000)
        if safety:
            assert w.collision_events == 0 and w.min_distance >= 0.9 * w.min_separation
        else:
            assert w.collision_events >= 1


@pytest.mark.parametrize("n,size", [(10, 3), (1000, 512), (10000, 512), (7, 7)])
def test_shards_partition_the_swarm_into_compact_patches(n, size):
    pos = np.random.default_rng(0).uniform(-50, 50, (n, 2))
    parts = shard_members(pos, size)
    assert len(parts) == -(-n // size) and max(len(p) for p in parts) <= size
    assert np.array_equal(np.sort(np.concatenate(parts)), np.arange(n))
    if len(parts) >= 4:  # a patch is far smaller than the swarm
        spread = np.mean([np.ptp(pos[p], axis=0).prod() for p in parts])
        assert spread < 0.5 * np.ptp(pos, axis=0).prod()


@pytest.mark.parametrize("kind", ["bflybot", "waterbot", "quadrotor", "crazyflie"])
def test_shards_stepped_on_two_threads_move_bit_for_bit_as_on_one(kind):
    """Each shard's controllers and MuJoCo halves on its own thread: the same bits as one thread."""
    from bmo3d.sim.world import MIN_SEPARATION

    rng = np.random.default_rng(2)
    side = 5
    ij = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:24]
    pos = np.c_[ij * 2.0 * MIN_SEPARATION[kind] + rng.uniform(-0.1, 0.1, (24, 2)), np.zeros(24)]
    targets = pos[::-1].copy()
    if kind in ("quadrotor", "crazyflie"):
        targets[:, 2] = 1.5
    runs = []
    for threads in (1, 2):
        w = build_world(kind, 24, pos, shard_robots=5)
        assert isinstance(w, ShardedWorld)
        w.threads = threads
        w.set_targets(targets)
        w.step(400)
        runs.append((w.positions(), w.velocities(), w.collision_events, w.min_distance))
    assert not np.array_equal(runs[0][0], pos)  # they moved
    assert all(np.array_equal(a, b) for a, b in zip(*runs, strict=True))


def test_a_split_swarm_refuses_what_needs_one_model_in_one_line():
    from bmo3d.core.errors import BmoInputError
    from bmo3d.mission.load import load_mission
    from bmo3d.mission.run import MissionRun

    sets = ["vehicles.count=1100", "arena.size=[30.0, 30.0]", "vehicles.placement=random", "sensing.occlusion=true"]
    with pytest.raises(BmoInputError, match=r"sensing\.occlusion: needs one MuJoCo model, at most 1024 robots"):
        MissionRun(load_mission("bflybot_one_lamp", sets), seed=0)


@pytest.mark.parametrize("kind", ["quadrotor", "crazyflie"])
def test_sharded_drones_coast_between_events_bit_for_bit_as_one_model_and_as_stepped(kind):
    """Between the loops' events each shard's drones coast on their thread (QuadrotorDriver.coast): the
    same bits as stepping every step from Python, and as one model."""
    from bmo3d.sim.world import MIN_SEPARATION

    rng = np.random.default_rng(4)
    ij = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2)[:24]
    pos = np.c_[ij * 2.0 * MIN_SEPARATION[kind] + rng.uniform(-0.1, 0.1, (24, 2)), np.full(24, 2.0)]
    runs, coasted = [], []
    for shard_robots, coast in ((5, True), (5, False), (None, True)):
        w = build_world(kind, 24, pos, shard_robots=shard_robots)
        drivers = getattr(w.driver, "drivers", [w.driver])
        steps = [0]
        for drv in drivers:
            can = drv.coasts
            drv.coasts = lambda d, can=can, coast=coast: coast and can(d)
            glide = drv.coast
            drv.coast = lambda m, d, k, glide=glide, steps=steps: (steps.__setitem__(0, steps[0] + k), glide(m, d, k))[
                1
            ]
        w.set_targets(pos[::-1] + np.array([0.0, 0.0, 0.5]))
        w.step(500)
        runs.append((w.positions(), w.velocities(), w.collision_events, w.min_distance))
        coasted.append(steps[0] / len(drivers) if shard_robots else steps[0])
    assert coasted[0] > 250 and coasted[1] == 0 and coasted[2] > 250
    for other in runs[1:]:
        assert all(np.array_equal(a, b) for a, b in zip(runs[0], other, strict=True))
