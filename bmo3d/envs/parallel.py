"""The PettingZoo ``ParallelEnv`` over a mission: one agent per robot (``robot_0`` ...).

``possible_agents`` is every robot, fixed; ``agents`` the working ones: a robot stopped by a fault
terminates and never comes back. Every agent truncates at the mission's end (``iterations`` or
``max_time_s``). Spaces, observations, actions and rewards: :mod:`bmo3d.envs.core`. ``info`` of
each agent: ``clipped`` (its action was out of bounds and clipped), ``safety_change_m`` (how far
the fence and the separation moved its target), ``collisions`` (the run's so far).
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from bmo3d.envs.core import SwarmCore, as_numbers
from bmo3d.envs.render import Frames


class SwarmParallelEnv(ParallelEnv):
    """See the module docstring; ``options`` are :class:`~bmo3d.envs.core.SwarmCore`'s, plus ``render_mode``."""

    metadata = {"name": "bmo3d_swarm_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, mission, *, render_mode: str | None = None, **options):
        self.core = SwarmCore(mission, **options)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._frames = Frames()
        n = self.core.n
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.core.reset()  # the planning dimension and the first run: the spaces need them
        lo, hi = self.core.position_bounds()
        low = np.full(self.core.obs_dim, -np.inf, dtype=np.float32)
        high = np.full(self.core.obs_dim, np.inf, dtype=np.float32)
        low[:3], high[:3] = lo, hi
        self._obs_space = spaces.Box(low, high, dtype=np.float32)
        b = self.core.action_bound
        self._act_space = spaces.Box(-b, b, shape=(self.core.dim,), dtype=np.float32)

    @functools.cache  # noqa: B019 (one space object per agent, as PettingZoo asks)
    def observation_space(self, agent):
        self._check(agent)
        return self._obs_space

    @functools.cache  # noqa: B019
    def action_space(self, agent):
        self._check(agent)
        return self._act_space

    def _check(self, agent) -> int:
        if agent not in self._index:
            raise ValueError(f"agent: expected one of robot_0..robot_{self.core.n - 1}, got {agent!r}")
        return self._index[agent]

    def reset(self, seed=None, options=None):
        obs = self._observe(self.core.reset(seed))
        self.agents = [a for a in self.possible_agents if not self.core.terminated[self._index[a]]]
        return {a: obs[a] for a in self.agents}, {a: {} for a in self.agents}

    def _observe(self, obs):
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}

    def step(self, actions):
        if not self.agents:
            raise RuntimeError("step() after every agent finished: call reset()")
        if not isinstance(actions, dict):
            raise ValueError(f"actions: expected a dict of agent -> action, got {type(actions).__name__}")
        a = np.zeros((self.core.n, self.core.dim))
        for agent, act in actions.items():
            i = self._check(agent)
            if agent not in self.agents:
                raise ValueError(f"actions: {agent} has finished (terminated or truncated); it takes no action")
            v = as_numbers(act, f"actions[{agent!r}]").reshape(-1)
            if v.shape != (self.core.dim,):
                raise ValueError(f"actions[{agent!r}]: expected {self.core.dim} numbers, got shape {np.shape(act)}")
            a[i] = v
        obs, rew, info = self.core.step(a)
        obs = self._observe(obs)
        trunc = self.core.run.done if self.core.run is not None else True
        live = self.agents
        out = (
            {x: obs[x] for x in live},
            {x: float(rew[self._index[x]]) for x in live},
            {x: bool(self.core.terminated[self._index[x]]) for x in live},
            {x: bool(trunc and not self.core.terminated[self._index[x]]) for x in live},
            {
                x: {
                    "clipped": bool(info["clipped"][self._index[x]]),
                    "safety_change_m": float(info["safety_change_m"][self._index[x]]),
                    "collisions": info["collisions"],
                }
                for x in live
            },
        )
        self.agents = [x for x in live if not (out[2][x] or out[3][x])]
        return out

    def render(self):
        if self.render_mode is None or self.core.run is None:
            return None
        return self._frames.frame(self.core.run)

    def close(self):
        self._frames.close()
