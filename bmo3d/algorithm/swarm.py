"""A small stateful swarm: BMO iterations against a field, with optional history.

The state is a handful of arrays; each :meth:`Swarm.step` senses the field and runs the one
planner iteration, :func:`bmo3d.algorithm.planner.iterate`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bmo3d.algorithm.planner import BMOCfg, PlanState, adapt_steps, iterate
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box
from bmo3d.fields.base import Field

__all__ = ["BMOCfg", "Swarm", "History", "IterativeSwarm", "adapt_steps"]


@dataclass
class History:
    """Per-iteration records: positions ``(T+1, N, D)`` (start included); uv, fitness, lmates ``(T, N)``."""

    positions: list = field(default_factory=list)
    uv: list = field(default_factory=list)
    fitness: list = field(default_factory=list)
    lmates: list = field(default_factory=list)
    times: list = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items()}

    def record(self, t: float, uv, fitness, lmates, new_positions) -> None:
        """Append one iteration (copies)."""
        self.uv.append(uv.copy())
        self.fitness.append(fitness.copy())
        self.lmates.append(lmates.copy())
        self.times.append(t)
        self.positions.append(new_positions.copy())


class IterativeSwarm:
    """What BMO and GSO swarms share: ``positions``, ``iteration``, ``dt``, ``step()`` and ``run()``."""

    positions: np.ndarray
    iteration: int
    dt: float

    @property
    def n(self) -> int:
        return self.positions.shape[0]

    @property
    def t(self) -> float:
        """Field time of the next sensing."""
        return self.iteration * self.dt

    def _place(self, field: Field, n: int, space, seed, positions, dt: float) -> None:
        """Check the swarm's size and space, and place it (uniformly, or at ``positions``)."""
        if not (isinstance(n, (int, np.integer)) and n >= 2):
            raise BmoInputError(f"agents: expected an integer >= 2, got {n!r}")
        self.field = field
        if space is None:
            if field.bounds is None:
                raise BmoInputError(f"{field.name}: the field has no bounds; give a space")
            space = Box(*field.bounds)
        if space.dim != field.dim:
            raise BmoInputError(f"dim: the field {field.name!r} is {field.dim}-D but the space is {space.dim}-D")
        self.space = space
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.dt = dt
        if positions is None:
            self.positions = space.sample(n, self.rng)  # (N, D)
        else:
            self.positions = space.contain(np.array(positions, dtype=float).reshape(n, space.dim))

    def step(self) -> None:
        raise NotImplementedError

    def run(self, iterations: int, callback=None):
        """Run ``iterations`` steps; ``callback(swarm)`` after each."""
        for _ in range(int(iterations)):
            self.step()
            if callback is not None:
                callback(self)
        return self


class Swarm(IterativeSwarm):
    """N Bflies running BMO on ``field`` inside ``space`` (a :class:`Box` or :class:`Sphere`).

    Args:
        field: the signal to climb.
        n: number of Bflies (>= 2).
        cfg: BMO parameters.
        space: where Bflies live; default: a clipping box on ``field.bounds``.
        seed: seed (or Generator) for the initial placement.
        positions: explicit initial positions ``(n, D)`` instead of uniform random ones.
        record: keep a :class:`History`.
        dt: field time advanced per iteration (moving fields).
    """

    def __init__(
        self,
        field: Field,
        n: int,
        cfg: BMOCfg | None = None,
        *,
        space=None,
        seed: int | np.random.Generator | None = 0,
        positions=None,
        record: bool = False,
        dt: float = 1.0,
    ):
        self.cfg = cfg or BMOCfg()
        self._place(field, n, space, seed, positions, dt)
        self.state = PlanState.initial(n, self.space.dim, self.cfg)
        self.fitness = np.full(n, np.nan)  # (N,) last sensed
        self.lmates = np.arange(n)  # (N,)
        self.iteration = 0
        self.history = History() if record else None
        if self.history is not None:
            self.history.positions.append(self.positions.copy())

    @property
    def uv(self) -> np.ndarray:
        return self.state.uv

    @property
    def steps(self) -> np.ndarray:
        """(N,) current step sizes."""
        return self.state.steps

    def step(self) -> None:
        """One BMO iteration: sense the field, then the planner's iteration."""
        t = self.t
        plan = iterate(self.cfg, self.space, self.state, self.positions, self.field.value(self.positions, t))
        self.state, self.fitness, self.lmates = plan.state, plan.fitness, plan.lmates
        if self.history is not None:
            self.history.record(t, self.uv, self.fitness, self.lmates, plan.targets)
        self.positions = plan.targets
        self.iteration += 1
