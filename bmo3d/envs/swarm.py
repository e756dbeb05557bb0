"""The Gymnasium ``Env`` over a mission: the whole swarm as one agent (as gym-pybullet-drones does).

Observation (N, 4 + 5k) and action (N, dim): every robot's, stacked (:mod:`bmo3d.envs.core`); the
reward is the robots' mean reward; ``terminated`` when every robot has stopped, ``truncated`` at the
mission's end. A stopped robot's rows keep its last observation and its action is ignored.
Works with ``gymnasium.vector.SyncVectorEnv`` and ``AsyncVectorEnv``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from bmo3d.envs.core import SwarmCore
from bmo3d.envs.render import Frames


class SwarmEnv(gym.Env):
    """See the module docstring; ``options`` are :class:`~bmo3d.envs.core.SwarmCore`'s, plus ``render_mode``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, mission, *, render_mode: str | None = None, **options):
        self.core = SwarmCore(mission, **options)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._frames = Frames()
        self.core.reset()
        n = self.core.n
        lo, hi = self.core.position_bounds()
        low = np.full((n, self.core.obs_dim), -np.inf, dtype=np.float32)
        high = np.full((n, self.core.obs_dim), np.inf, dtype=np.float32)
        low[:, :3], high[:, :3] = lo, hi
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        b = self.core.action_bound
        self.action_space = spaces.Box(-b, b, shape=(n, self.core.dim), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.core.reset(seed), {}

    def step(self, action):
        obs, rew, info = self.core.step(action)
        run = self.core.run
        alive = run.alive if run is not None else np.zeros(self.core.n, bool)
        reward = float(rew[alive].mean()) if alive.any() else 0.0
        terminated = bool(self.core.terminated.all())
        truncated = bool(run is not None and run.done and not terminated)
        return obs, reward, terminated, truncated, info

    def render(self):
        if self.render_mode is None or self.core.run is None:
            return None
        return self._frames.frame(self.core.run)

    def close(self):
        self._frames.close()
