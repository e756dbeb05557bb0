"""What the viewer needs from a simulation: :class:`SimulationView` and the small views it is made of.

The mission loop's ``MissionRun`` (:mod:`bmo3d.mission.run`) and the viewer's stand-in
(:mod:`bmo3d.viewer.testing`) both satisfy it; nothing else of theirs is read. Members are read-only
properties (a class attribute of a narrower type fits), except ``mission``, which a Reset with new
values replaces; hence the protocol is generic in the mission's type. Positions are in the MuJoCo
world's frame unless a name says otherwise; the mission frame is the world shifted by ``offset``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, TypeVar, runtime_checkable

import mujoco
import numpy as np

from bmo3d.fields.base import Field
from bmo3d.sim.look import Look


class WorldView(Protocol):
    """The robots: a MuJoCo model and data (``None`` for point agents), and where the robots are."""

    @property
    def n(self) -> int: ...
    @property
    def model(self) -> mujoco.MjModel | None: ...
    @property
    def data(self) -> mujoco.MjData | None: ...
    @property
    def look(self) -> Look | None: ...  # the scene as it looks (its geoms that only show too)
    @property
    def robot_body_ids(self) -> np.ndarray: ...  # (N,) root body of each robot
    def positions(self) -> np.ndarray: ...  # (N, 3) world frame


@runtime_checkable
class Separated(Protocol):
    """A world that keeps its robots apart: the kind's safety radius (smallest centre distance, m)."""

    @property
    def min_separation(self) -> float: ...


class RecordView(Protocol):
    """One iteration's result: each robot's UV and l-mate (its own index when it stays)."""

    @property
    def uv(self) -> np.ndarray: ...  # (N,)
    @property
    def lmates(self) -> np.ndarray: ...  # (N,) int


class _Step(Protocol):
    @property
    def step_size(self) -> float: ...


class _Vehicles(Protocol):
    @property
    def count(self) -> int: ...
    @property
    def altitude(self) -> float: ...


class _Arena(Protocol):
    @property
    def origin(self) -> list[float]: ...
    @property
    def size(self) -> list[float]: ...


class _Success(Protocol):
    @property
    def detection_radius(self) -> float: ...


class MissionView(Protocol):
    """The few mission values the viewer shows or changes on Reset."""

    @property
    def bmo(self) -> _Step: ...
    @property
    def vehicles(self) -> _Vehicles: ...
    @property
    def arena(self) -> _Arena: ...
    @property
    def success(self) -> _Success: ...


class SphereView(Protocol):
    @property
    def radius(self) -> float: ...


M = TypeVar("M", bound=MissionView)


class SimulationView(Protocol[M]):
    """A simulation the viewer can draw, step and reset."""

    mission: M  # replaced on Reset with new values; reset() picks it up

    @property
    def world(self) -> WorldView: ...
    @property
    def field(self) -> Field | None: ...
    @property
    def seed(self) -> int: ...
    @property
    def iteration(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def done(self) -> bool: ...
    @property
    def offset(self) -> np.ndarray: ...  # (3,): mission frame = world frame + offset
    @property
    def sphere(self) -> SphereView | None: ...  # agents on a sphere centred at the origin, or None
    def step_iteration(self) -> RecordView: ...
    def reset(self, seed: int | None = None) -> None: ...
    def sources(self) -> np.ndarray | None: ...  # (P, D) true source positions, mission frame
    def metrics(self) -> dict: ...


@runtime_checkable
class PhysicsHook(Protocol):
    """A simulation that calls ``on_physics(sim)`` every few physics steps inside an iteration."""

    on_physics: Callable[[Any], None] | None


def safety_radius(world: WorldView) -> float | None:
    """The kind's safety radius when the world keeps robots apart, else None (point agents)."""
    return float(world.min_separation) if isinstance(world, Separated) else None
