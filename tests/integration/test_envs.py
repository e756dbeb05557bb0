"""The RL environments over missions: PettingZoo's and Gymnasium's own checkers, bad input, seeds."""

from __future__ import annotations

import functools
import math
import os
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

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


def _small_swarm(mission: str = "bflybot_two_lamps"):
    return bmo3d.envs.swarm_env(mission, overrides=SMALL)


def _vector_trace(vec, seeds, steps: int) -> list[np.ndarray]:
    obs, _ = vec.reset(seed=seeds)
    trace = [obs]
    rng = np.random.default_rng(3)
    for _ in range(steps):  # past the 3-iteration end: the vector env's autoreset is compared too
        obs, rew, term, trunc, _ = vec.step(rng.uniform(-0.1, 0.1, vec.action_space.shape))
        trace += [obs, rew, term, trunc]
    vec.close()
    return trace


@pytest.mark.slow
def test_async_vector_env_gives_what_the_sync_one_gives():
    from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

    seeds = [0, 5]
    fns = [functools.partial(_small_swarm) for _ in seeds]
    sync = _vector_trace(SyncVectorEnv(fns), seeds, 5)
    asyn = _vector_trace(AsyncVectorEnv(fns), seeds, 5)
    assert all(np.array_equal(a, b) for a, b in zip(sync, asyn, strict=True))
    assert not np.array_equal(sync[0][0], sync[0][1])  # the two seeds are two runs
    assert any(t.any() for t in sync[4::4])  # the runs reached their end inside the trace


_BAD_NUMBER = st.sampled_from([math.nan, math.inf, -math.inf])
_ACTION = st.one_of(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=2, max_size=2),  # in or out of the space: clipped
    st.lists(st.one_of(st.floats(-1.0, 1.0), _BAD_NUMBER), min_size=2, max_size=2),  # maybe NaN or infinite
    st.lists(st.floats(-1.0, 1.0), min_size=0, max_size=4),  # maybe the wrong length
    st.sampled_from(["up", None, {"x": 1.0}, [[0.0], [0.0, 1.0]], object()]),  # not numbers at all
)
_AGENT = st.one_of(st.sampled_from(["robot_0", "robot_1", "robot_2"]), st.sampled_from(["robot_3", "robot_-1", 0, ""]))


def _valid(agent, act) -> bool:
    if agent not in ("robot_0", "robot_1", "robot_2"):
        return False
    try:
        v = np.asarray(act, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return False
    return v.shape == (2,) and bool(np.isfinite(v).all())


@pytest.fixture(scope="module")
def fuzzed_env():
    env = bmo3d.envs.parallel_env("waterbot_sources", overrides=["vehicles.count=3", "iterations=4"])
    env.reset(seed=0)
    return env


@pytest.mark.slow
@settings(
    max_examples=int(os.environ.get("BMO3D_FUZZ_EXAMPLES", "300")) // 6,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(actions=st.dictionaries(_AGENT, _ACTION, max_size=4))
def test_any_action_is_clipped_flown_or_refused_in_one_error(fuzzed_env, actions):
    """Bad input never reaches the simulator: an action dict is flown (out-of-space values clipped, as
    ``info["clipped"]`` says) or refused whole with one ValueError naming it, the run untouched; past
    the episode's end ``step()`` raises RuntimeError until ``reset()``."""
    env = fuzzed_env
    if not env.agents:
        with pytest.raises(RuntimeError, match=r"call reset\(\)"):
            env.step(actions)
        env.reset(seed=0)
    run = env.core.run
    before = (run.iteration, run.time, run.positions().copy(), list(env.agents))
    if not all(_valid(a, v) for a, v in actions.items()):
        with pytest.raises(ValueError, match=r"^(agent|actions)"):
            env.step(actions)
        assert (run.iteration, run.time, list(env.agents)) == (before[0], before[1], before[3])
        assert np.array_equal(run.positions(), before[2])
        event("refused")
        return
    bound = env.core.action_bound
    obs, rew, *_, info = env.step(actions)
    event("flown, some clipped" if any(i["clipped"] for i in info.values()) else "flown")
    assert run.iteration == before[0] + 1 and np.isfinite(run.positions()).all()
    assert all(np.isfinite(o).all() for o in obs.values()) and all(np.isfinite(r) for r in rew.values())
    for a in before[3]:
        asked = np.asarray(actions.get(a, np.zeros(2)), dtype=float)
        assert info[a]["clipped"] == bool(np.any(np.abs(asked) > bound))
    assert info[before[3][0]]["collisions"] == 0


def test_the_env_driven_by_bmo_flies_bmo3d_runs_flight_bit_for_bit():
    """What ``bmo3d bench env`` compares is one flight: the env with the mission's BMO as its policy
    and ``bmo3d run``'s loop end at the same positions, so the CPU ratio is the env's own cost."""
    from bmo3d.bench.env import bench_env, format_table

    out = bench_env(counts=(3,), iterations=2, repeats=1)
    row = out["rows"][0]
    assert row["same_flight"] is True
    assert {"overhead_pct", "own_pct", "env_agent_steps_per_s"} <= set(row)
    assert "overhead_pct" in format_table(out)


def test_observations_hold_the_k_strongest_messages_heard_strongest_first():
    from bmo3d.envs.core import observations

    est = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 2.0, 1.0], [5.0, 5.0, 1.0]])
    fit = np.array([0.5, 0.9, np.nan, 0.7])  # robot 2's sensor failed: it reads 0
    valid = np.array(
        [[0, 1, 1, 1], [0, 0, 0, 0], [1, 1, 0, 0], [1, 0, 1, 0]], dtype=bool
    )  # robot 1 heard nobody; robot 3 heard 0 and 2
    obs = observations(est, fit, est, fit, valid, k=2)
    assert obs.shape == (4, 4 + 10) and obs.dtype == np.float32
    assert obs[2, 3] == 0.0 and obs[1, 3] == np.float32(0.9)
    msgs = obs[:, 4:].reshape(4, 2, 5)
    assert msgs[0].tolist() == [[1.0, 0.0, 0.0, np.float32(0.9), 1.0], [5.0, 5.0, 0.0, np.float32(0.7), 1.0]]
    assert not msgs[1].any()  # nothing heard: all zeros, mask 0
    assert msgs[3].tolist() == [[-5.0, -5.0, 0.0, 0.5, 1.0], [-5.0, -3.0, 0.0, 0.0, 1.0]]
    assert msgs[2, :, 3].tolist() == [np.float32(0.9), 0.5]
