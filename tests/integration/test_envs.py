"""The RL environments over missions: PettingZoo's and Gymnasium's own checkers, bad input, seeds."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

import bmo3d.envs  # noqa: E402
from bmo3d.mission.load import load_mission  # noqa: E402
from bmo3d.mission.schema import FaultCfg  # noqa: E402

SMALL = ["vehicles.count=3", "iterations=3"]
MISSIONS = ["bflybot_two_lamps", "waterbot_sources", "quadrotor_sources"]


@pytest.mark.parametrize("mission", MISSIONS)
def test_pettingzoo_parallel_api_and_seed(mission):
    env = bmo3d.envs.parallel_env(mission, overrides=SMALL)
    parallel_api_test(env, num_cycles=1000)
    parallel_seed_test(lambda: bmo3d.envs.parallel_env(mission, overrides=SMALL))


def test_gymnasium_check_env_on_the_swarm():
    check_env(bmo3d.envs.swarm_env("bflybot_two_lamps", overrides=SMALL), skip_render_check=True)


def test_a_stopped_robot_terminates_for_good():
    m = load_mission("bflybot_two_lamps", ["vehicles.count=3", "iterations=4"])
    m = replace(m, faults=[FaultCfg("stop", at_s=0.5, robot=1)])
    env = bmo3d.envs.parallel_env(m)
    env.reset(seed=0)
    ended = []
    while env.agents:
        _, _, term, trunc, _ = env.step({a: np.zeros(2) for a in env.agents})
        ended.append(term.get("robot_1"))
        assert ("robot_1" in env.agents) == (not term.get("robot_1") and "robot_1" in term)
    assert True in ended and ended[ended.index(True) + 1 :] == [None] * (len(ended) - ended.index(True) - 1)
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2"]


def test_reset_with_a_seed_repeats_bit_for_bit():
    env = bmo3d.envs.parallel_env("waterbot_sources", overrides=SMALL)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        trace = [np.stack(list(obs.values()))]
        rng = np.random.default_rng(0)
        while env.agents:
            obs, rew, *_ = env.step({a: rng.uniform(-0.1, 0.1, 2) for a in env.agents})
            trace += [np.stack(list(obs.values())), np.array(list(rew.values()))]
        runs.append(trace)
    assert all(np.array_equal(a, b) for a, b in zip(*runs, strict=True))
    other, _ = env.reset(seed=8)
    assert not np.array_equal(np.stack(list(other.values())), runs[0][0])


def test_bad_actions_are_clipped_or_refused():
    env = bmo3d.envs.parallel_env("bflybot_two_lamps", overrides=SMALL)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected finite numbers, got NaN or infinity for robots \[0\]"):
        env.step({"robot_0": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="agent: expected one of robot_0..robot_2, got 'robot_9'"):
        env.step({"robot_9": np.zeros(2)})
    with pytest.raises(ValueError, match=r"expected 2 numbers"):
        env.step({"robot_0": np.zeros(5)})
    _, _, _, _, info = env.step({"robot_0": np.array([50.0, 0.0]), "robot_1": np.zeros(2)})
    assert info["robot_0"]["clipped"] and not info["robot_1"]["clipped"]
    assert info["robot_0"]["safety_change_m"] >= 0.0
    while env.agents:
        env.step({})
    with pytest.raises(RuntimeError, match="call reset"):
        env.step({})
    obs, _ = env.reset(seed=0)  # and the simulator is still there
    assert set(obs) == set(env.possible_agents)


def test_a_custom_reward_replaces_the_scoring_one():
    env = bmo3d.envs.parallel_env("bflybot_two_lamps", overrides=SMALL, reward=lambda run, rec: rec.fitness)
    env.reset(seed=0)
    _, rew, *_ = env.step({a: np.zeros(2) for a in env.agents})
    run = env.core.run
    assert run is not None
    assert [rew[a] for a in env.possible_agents] == pytest.approx(run.records[-1].fitness.tolist())


def test_step_s_holds_each_action_that_long():
    env = bmo3d.envs.swarm_env("quadrotor_sources", overrides=SMALL, step_s=0.5, action="velocity")
    env.reset(seed=0)
    run = env.core.run
    assert run is not None
    t0 = run.time
    env.step(np.zeros((env.core.n, env.core.dim)))
    assert run.time - t0 == pytest.approx(0.5 + env.core.mission.bmo.sense_time_s, abs=0.06)


@pytest.mark.skipif(os.environ.get("MUJOCO_GL") != "egl", reason="needs MUJOCO_GL=egl (an offscreen GL)")
def test_rgb_array_frames():
    env = bmo3d.envs.swarm_env("bflybot_two_lamps", overrides=SMALL, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame is not None and frame.shape == (360, 480, 3) and frame.std() > 0
    env.close()
