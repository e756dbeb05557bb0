"""What the emulator needs from a simulator: the :class:`VehicleBackend` protocol, and two backends.

:class:`WorldBackend` wraps a :func:`bmo3d.sim.build_world` MuJoCo world; :class:`KinematicBackend`
is a first-order point-mass model (no MuJoCo) for benchmarks of the MAVLink layer itself. Arrays
are batch-first and in the world ENU frame.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from bmo3d.sim.kinds import kind_spec


@runtime_checkable
class VehicleBackend(Protocol):
    kind: str  # a kind of bmo3d.sim.kinds with a MAV_TYPE
    n: int
    dt: float  # seconds per step

    @property
    def time(self) -> float: ...
    def positions(self) -> np.ndarray: ...  # (N, 3) ENU m
    def velocities(self) -> np.ndarray: ...  # (N, 3) ENU m/s
    def yaws(self) -> np.ndarray: ...  # (N,) ENU rad
    def set_targets(self, targets_w: np.ndarray) -> None: ...  # (N, 3) ENU waypoints
    def set_enabled(self, enabled: np.ndarray) -> None: ...  # (N,) bool: powered (armed)
    def step(self, n: int = 1) -> None: ...
    def battery(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, np.ndarray] | None: ...  # see WorldBackend


class WorldBackend:
    """A MuJoCo world from :func:`bmo3d.sim.build_world` seen as a :class:`VehicleBackend`."""

    def __init__(self, world):
        self.world = world
        self.kind = world.kind
        self.n = int(world.n)
        self.dt = float(world.dt)

    @property
    def time(self) -> float:
        return float(self.world.time)

    def positions(self):
        return np.asarray(self.world.positions(), dtype=float)

    def velocities(self):
        return np.asarray(self.world.velocities(), dtype=float)

    def yaws(self):
        return np.asarray(self.world.yaws(), dtype=float)

    def set_targets(self, targets_w):
        self.world.set_targets(np.asarray(targets_w, dtype=float))

    def set_enabled(self, enabled):
        self.world.enabled[:] = np.asarray(enabled, dtype=bool)

    def step(self, n: int = 1):
        self.world.step(int(n))

    def battery(self):
        """((N,) remaining charge 0-1, (N,) volts, (N,) amps, cells, (N,) mAh consumed since the start), or
        None without ``[physics.battery]``."""
        effects = getattr(self.world, "effects", None)
        b = None if effects is None else effects.battery
        return None if b is None else (b.charge, b.voltage, b.current, b.cells, b.consumed_mah)


class KinematicBackend:
    """Point masses that close on their targets at up to ``speed`` m/s; ground kinds stay at z = 0."""

    def __init__(self, kind: str, initial_positions, dt: float = 0.01, speed: float = 2.0, tau: float = 0.5):
        self.kind = kind
        self._spec = kind_spec(kind)
        self._p = np.array(initial_positions, dtype=float).reshape(-1, 3)  # (N, 3) ENU
        self.n = len(self._p)
        self.dt = float(dt)
        self.speed, self.tau = float(speed), float(tau)
        self._v = np.zeros_like(self._p)
        self._target = self._p.copy()
        self._enabled = np.zeros(self.n, dtype=bool)
        self._yaw = np.zeros(self.n)
        self._t = 0.0

    @property
    def time(self):
        return self._t

    def positions(self):
        return self._p.copy()

    def velocities(self):
        return self._v.copy()

    def yaws(self):
        return self._yaw.copy()

    def set_targets(self, targets_w):
        self._target = np.array(targets_w, dtype=float)
        if not self._spec.flies:
            self._target[:, 2] = self._p[:, 2]

    def set_enabled(self, enabled):
        self._enabled = np.asarray(enabled, dtype=bool).copy()

    def battery(self):
        return None  # point masses carry no pack

    def step(self, n: int = 1):
        for _ in range(int(n)):
            v = (self._target - self._p) / self.tau
            s = np.linalg.norm(v, axis=1, keepdims=True)
            v = np.where(s > self.speed, v * self.speed / np.maximum(s, 1e-12), v)
            v[~self._enabled] = 0.0
            if self._spec.flies:  # unpowered drones fall to the ground
                v[~self._enabled, 2] = np.where(self._p[~self._enabled, 2] > 0, -1.0, 0.0)
            self._v = v
            self._p = self._p + v * self.dt
            self._p[:, 2] = np.maximum(self._p[:, 2], 0.0)
            self._t += self.dt
