"""Point agents with no physics: they go exactly where they are sent (on a plane or on a sphere).

For applications where the vehicle does not matter (satellites on the seismic sphere, Bflies over
a sea image): the same interface as :class:`bmo3d.sim.world.World`, without MuJoCo.
"""

from __future__ import annotations

import numpy as np


class PointWorld:
    """``n`` point agents; each :meth:`step` moves every enabled agent to its target."""

    kind = "point"
    model = None
    data = None
    look = None

    def __init__(self, initial_positions: np.ndarray, dt: float = 1.0, sphere_radius: float | None = None):
        self._pos = np.array(initial_positions, dtype=float).reshape(-1, 3)
        self.n = self._pos.shape[0]
        self.dt = float(dt)
        self.sphere_radius = sphere_radius
        self.targets = self._pos.copy()
        self.enabled = np.ones(self.n, dtype=bool)
        self._time = 0.0
        self.collision_events = 0
        self.robot_body_ids = np.full(self.n, -1)

    @property
    def time(self) -> float:
        return self._time

    def positions(self) -> np.ndarray:
        return self._pos

    def velocities(self) -> np.ndarray:
        return np.zeros_like(self._pos)

    def yaws(self) -> np.ndarray:
        return np.zeros(self.n)

    def set_targets(self, targets) -> None:
        t = np.array(targets, dtype=float).reshape(self.n, 3)
        if self.sphere_radius is not None:
            t = self.sphere_radius * t / np.linalg.norm(t, axis=1)[:, None]
        self.targets = t

    def set_source_positions(self, positions) -> None:
        pass

    def step(self, n: int = 1) -> None:
        self._pos = np.where(self.enabled[:, None], self.targets, self._pos)
        self._time += self.dt * int(n)

    def arrived(self, tol: float) -> np.ndarray:
        return np.linalg.norm(self._pos - self.targets, axis=1) <= tol

    def count_collisions(self) -> int:
        return 0
