"""The planner protocol: what the swarm does next, decided from what its robots can know.

A :class:`Planner` holds one swarm's algorithm state. Each iteration it is given, per robot, only
what that robot knows: its position estimate (N, D), its reading (N,), whether it works (N,), and
a :class:`Radio` through which each robot broadcasts a message and receives its neighbours' (range,
loss and latency are the radio's physics: the true positions that decide them stay inside the
radio). No field and no true position reaches a planner. It returns a
:class:`~bmo3d.algorithm.plan.Plan`: each robot's target and move, and who it followed (``lmates``).
What each robot broadcast is whatever it sent through the radio (a planner may send several rounds
in one iteration, as BMO does: positions first, then UV).

``radio`` is ``None`` where there is no radio model (``bmo3d optimize``): every working robot
hears every other, the paper's global communication.

The built-in planners (:mod:`bmo3d.algorithm.registry`) are the paper's BMO, its niching variant,
GSO and a constriction PSO; a user's comes in by ``"package.module:Class"`` or the entry point
group ``bmo3d.planners``. A planner class follows the same convention as the built-ins::

    class MyPlanner:
        Config = MyCfg               # a dataclass: the mission's [planner] table (None: no keys)
        def __init__(self, config, *, space, dim, n, rng, step_size): ...
        state: PlanState             # state.uv is the per-robot signal recorded (UV, luciferin, ...)
        def plan(self, estimates, fitness, alive, radio) -> Plan: ...

``space`` (:mod:`bmo3d.core.spaces`) keeps targets inside (``space.contain``); ``rng`` is the
planner's own seeded generator; ``step_size`` is the host's nominal move per iteration (a
mission's ``bmo.step_size``), which planners may default their step to.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from bmo3d.algorithm.plan import Plan, PlanState


class Inbox(Protocol):
    """What every robot received in one round: ``valid`` (N, N) bool, ``valid[i, j]`` when robot i
    received robot j's message, and ``inbox[key]`` (N, N, ...): row i what i received from each j."""

    valid: np.ndarray

    def __getitem__(self, key: str) -> np.ndarray: ...


@runtime_checkable
class Radio(Protocol):
    """One broadcast round: every working robot sends ``fields`` (each (N, ...)); the inbox."""

    def broadcast(self, senders_alive: np.ndarray, kind: str = "message", **fields) -> Inbox: ...


@runtime_checkable
class Planner(Protocol):
    """What the swarm does next (see the module docstring)."""

    state: PlanState

    def plan(self, estimates: np.ndarray, fitness: np.ndarray, alive: np.ndarray, radio: Radio | None) -> Plan: ...


class BoundRadio:
    """A channel (:class:`bmo3d.sim.comms.Channel`) bound to this iteration's true positions, which
    decide who is in range: the planner sends and receives, and never sees them."""

    def __init__(self, channel: Any, true_positions: np.ndarray):
        self._channel, self._true = channel, true_positions

    def broadcast(self, senders_alive: np.ndarray, kind: str = "message", **fields) -> Inbox:
        return self._channel.broadcast(senders_alive, self._true, kind, **fields)

    def links(self, senders_alive: np.ndarray, rounds: int = 1):
        """Who hears whom, when the channel can say so without sending (nothing lost or late), else None."""
        links = getattr(self._channel, "links", None)
        return None if links is None else links(senders_alive, self._true, rounds=rounds)


def bind(radio: Any, true_positions: np.ndarray) -> Radio | None:
    """``radio`` as a :class:`Radio`: a channel bound to ``true_positions``; a Radio or None as is."""
    if radio is None or isinstance(radio, BoundRadio):
        return radio
    return BoundRadio(radio, true_positions)
