"""A scripted policy flying a bmo3d mission through the RL environments (nothing is trained).

Each robot steps toward the strongest message it heard when that sender read more than it did,
else takes a small random step: a one-line swarm search. It runs through the PettingZoo
``ParallelEnv`` (one agent per robot) and through ``gymnasium.vector.SyncVectorEnv`` over the
whole-swarm ``Env``. Run it: ``python examples/scripted_policy.py [MISSION] [--robots N] [--iterations T]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from gymnasium.spaces import Box
from gymnasium.vector import SyncVectorEnv

import bmo3d.envs

#: Small enough for a test: a few robots, a few iterations.
OVERRIDES = ["vehicles.count=4", "iterations=4"]


def policy(obs: np.ndarray, bound: float, dim: int, rng: np.random.Generator) -> np.ndarray:
    """(N, dim) target offsets from (N, 4 + 5k) observations: toward the strongest better message."""
    own, best_dx, best_fit, heard = obs[:, 3], obs[:, 4:7], obs[:, 7], obs[:, 8] > 0
    follow = heard & (best_fit > own)
    wander = rng.uniform(-0.3, 0.3, (len(obs), 3))
    step = np.where(follow[:, None], best_dx, wander)[:, :dim]
    return np.clip(step, -bound, bound)


def fly_parallel(mission: str, overrides=OVERRIDES, seed: int = 0) -> float:
    """One episode through the ParallelEnv; the total reward."""
    env = bmo3d.envs.parallel_env(mission, overrides=overrides)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    space = env.action_space(env.possible_agents[0])
    total = 0.0
    while env.agents:
        names = list(obs)
        act = policy(np.stack([obs[a] for a in names]), float(space.high[0]), space.shape[0], rng)
        obs, rewards, _, _, _ = env.step(dict(zip(names, act, strict=True)))
        total += sum(rewards.values())
    env.close()
    return total


def fly_vector(mission: str, overrides=OVERRIDES, copies: int = 2, seed: int = 0) -> np.ndarray:
    """One episode of ``copies`` whole-swarm envs in a SyncVectorEnv; each copy's total reward."""
    envs = SyncVectorEnv([lambda: bmo3d.envs.swarm_env(mission, overrides=overrides) for _ in range(copies)])
    rng = np.random.default_rng(seed)
    obs, _ = envs.reset(seed=seed)
    space = envs.single_action_space
    assert isinstance(space, Box)
    bound, dim = float(space.high.flat[0]), space.shape[1]
    totals = np.zeros(copies)
    done = np.zeros(copies, dtype=bool)
    while not done.all():
        act = np.stack([policy(o, bound, dim, rng) for o in obs])
        obs, reward, term, trunc, _ = envs.step(act)
        totals += np.where(done, 0.0, reward)
        done |= term | trunc
    envs.close()
    return totals


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("mission", nargs="?", default="bflybot_two_lamps")
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--iterations", type=int, default=4)
    args = parser.parse_args(argv)
    overrides = [f"vehicles.count={args.robots}", f"iterations={args.iterations}"]
    out = {
        "parallel_reward": fly_parallel(args.mission, overrides),
        "vector_rewards": fly_vector(args.mission, overrides),
    }
    print(f"{args.mission}: ParallelEnv total reward {out['parallel_reward']:.3f}")
    print(f"{args.mission}: SyncVectorEnv totals {out['vector_rewards']}")
    return out


if __name__ == "__main__":
    main()
