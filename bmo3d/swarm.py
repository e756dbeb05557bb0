"""A small stateful swarm: BMO iterations against a field, with optional history.

The state is a handful of arrays; each :meth:`Swarm.step` is the paper's iteration
``sense -> update UV -> choose l-mates -> move`` built from the pure functions of :mod:`bmo3d.bmo`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bmo3d import bmo
from bmo3d.errors import BmoInputError
from bmo3d.fields.base import Field
from bmo3d.geometry import Box


@dataclass(frozen=True)
class BMOConfig:
    """BMO parameters. Defaults are those the authors' group used on the 3-peaks benchmark.

    Attributes:
        b1: UV memory, ``0 <= b1 <= 1`` (0.3).
        b2: weight of the current fitness, ``> 1`` (25).
        uv0: every Bfly's initial UV (10).
        step_size: ``Bs``, the step toward the l-mate, in field units (0.005 on ``[-3, 3]^2``).
        comm_radius: a Bfly hears (and shares UV with) only Bflies within this distance; ``None``
            is the paper's global communication.
        adaptive_step: shrink a Bfly's step when it is its own l-mate or reverses direction.
        step_shrink, step_grow: factors applied per iteration when adaptive (0.7, 1.5: tuned in
            docs/adaptive_step.md; growth lets a step that shrank after an early turn recover).
        min_step: the floor of the adaptive step (``step_size / 20`` when ``None``).
    """

    b1: float = 0.3
    b2: float = 25.0
    uv0: float = 10.0
    step_size: float = 0.005
    comm_radius: float | None = None
    adaptive_step: bool = False
    step_shrink: float = 0.7
    step_grow: float = 1.5
    min_step: float | None = None

    def __post_init__(self):
        if not (0.0 <= self.b1 <= 1.0):
            raise BmoInputError(f"b1: expected a number in [0, 1], got {self.b1}")
        if not self.b2 > 1.0:
            raise BmoInputError(f"b2: expected a number > 1, got {self.b2}")
        if not (np.isfinite(self.step_size) and self.step_size > 0):
            raise BmoInputError(f"step_size: expected a number > 0, got {self.step_size}")
        if self.comm_radius is not None and not self.comm_radius > 0:
            raise BmoInputError(f"comm_radius: expected a number > 0, got {self.comm_radius}")
        if not (0 < self.step_shrink <= 1):
            raise BmoInputError(f"step_shrink: expected a number in (0, 1], got {self.step_shrink}")
        if not self.step_grow >= 1:
            raise BmoInputError(f"step_grow: expected a number >= 1, got {self.step_grow}")
        if self.min_step is not None and not (0 < self.min_step <= self.step_size):
            raise BmoInputError(f"min_step: expected a number in (0, step_size], got {self.min_step}")

    @property
    def step_floor(self) -> float:
        return self.min_step if self.min_step is not None else self.step_size / 20


def adapt_steps(steps, own_mate, move_prev, move_now, cfg: BMOConfig) -> np.ndarray:
    """Per-Bfly step sizes for the next iteration (pure).

    Shrink by ``step_shrink`` when a Bfly is its own l-mate or turned back (its move points against
    its previous move); otherwise grow by ``step_grow``; always within ``[step_floor, step_size]``.
    """
    reversed_ = np.sum(move_prev * move_now, axis=1) < 0.0
    shrink = own_mate | reversed_
    new = np.where(shrink, steps * cfg.step_shrink, steps * cfg.step_grow)
    return np.clip(new, cfg.step_floor, cfg.step_size)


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
        config: BMO parameters.
        space: where Bflies live; default: a clipping box on ``field.bounds``.
        seed: seed (or Generator) for the initial placement.
        positions: explicit initial positions ``(n, D)`` instead of uniform random ones.
        record: keep a :class:`History`.
        dt: field time advanced per iteration (moving fields).
    """

    def __init__(self, field: Field, n: int, config: BMOConfig | None = None, *, space=None,
                 seed: int | np.random.Generator | None = 0, positions=None, record: bool = False,
                 dt: float = 1.0):
        self.config = config or BMOConfig()
        self._place(field, n, space, seed, positions, dt)
        self.uv = np.full(n, float(self.config.uv0))  # (N,)
        self.fitness = np.full(n, np.nan)  # (N,) last sensed
        self.lmates = np.arange(n)  # (N,)
        self.steps = np.full(n, self.config.step_size)  # (N,) current step sizes
        self._last_move = np.zeros_like(self.positions)
        self.iteration = 0
        self.history = History() if record else None
        if record:
            self.history.positions.append(self.positions.copy())

    def step(self) -> None:
        """One BMO iteration: sense, update UV, choose l-mates, move."""
        cfg = self.config
        t = self.t
        self.fitness = self.field.value(self.positions, t)
        self.uv = bmo.update_uv(self.uv, self.fitness, cfg.b1, cfg.b2)
        self.lmates = bmo.select_lmates(self.uv, self.fitness, self.positions, radius=cfg.comm_radius)
        new = self.space.step(self.positions, self.lmates, self.steps)
        move_now = new - self.positions
        if cfg.adaptive_step:
            own = self.lmates == np.arange(self.n)
            self.steps = adapt_steps(self.steps, own, self._last_move, move_now, cfg)
        self._last_move = move_now
        if self.history is not None:
            self.history.record(t, self.uv, self.fitness, self.lmates, new)
        self.positions = new
        self.iteration += 1
