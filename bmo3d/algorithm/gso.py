"""Glowworm Swarm Optimization (Krishnanand and Ghose, 2009), the paper's comparison baseline.

Same interface as :class:`bmo3d.algorithm.swarm.Swarm`. For N glowworms at positions x (N, D) with luciferin
l (N,) and decision ranges r_d (N,), one iteration is:

1. Luciferin: ``l_i <- (1 - rho) l_i + gamma J(x_i)``.
2. Neighbours: ``N_i = {j : d_ij < r_d_i and l_i < l_j}``.
3. Choice: i picks j in N_i with probability ``(l_j - l_i) / sum_{k in N_i} (l_k - l_i)``; with
   no neighbour it stays (it is its own "l-mate" in :class:`~bmo3d.algorithm.swarm.History`).
4. Movement: a step of length ``s`` toward the chosen neighbour (the space's step: straight in a
   box, geodesic on a sphere).
5. Range: ``r_d_i <- min(r_s, max(0, r_d_i + beta (n_t - |N_i|)))``.

The probabilistic choice is an inverse-CDF draw: one uniform number per glowworm per iteration from
the swarm's seeded Generator (drawn for every glowworm, so the stream never depends on who has
neighbours or how rows are chunked); the chosen neighbour is the first j whose running sum of
``l_j - l_i`` over N_i exceeds ``u_i`` times the total. Rows are processed in chunks as in
:mod:`bmo3d.algorithm.bmo`: memory O(N x chunk), never N x N for large N, and each row's result depends only
on that row, so any chunk size gives the same bits.

Ranges. K&G's constants (rho 0.4, gamma 0.6, beta 0.08, n_t 5, s 0.03, l0 5) were tuned on
``[-3, 3]^2``, where they used a sensor range ``r_s = 3`` and ``r_d(0) = r_s``. Here ``r_s`` defaults
to ``range_fraction`` (0.5) of the smallest side of the box (3 on ``[-3, 3]^2``; on a sphere, of its
diameter) and ``r_d(0)`` to ``r_s``, so the same config carries to other domains; the step ``s``
does not scale by itself: use :meth:`GSOCfg.for_space` to scale it too (s = 0.005 x side).
Distances are Euclidean (chords on a sphere).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.distance import cdist

from bmo3d.algorithm import bmo
from bmo3d.algorithm.swarm import History, IterativeSwarm
from bmo3d.core.errors import BmoInputError
from bmo3d.core.spaces import Box, Sphere
from bmo3d.fields.base import Field


@dataclass(frozen=True)
class GSOCfg:
    """GSO parameters; defaults are Krishnanand and Ghose's usual constants.

    Attributes:
        rho: luciferin decay, ``0 <= rho <= 1`` (0.4).
        gamma: luciferin enhancement, ``> 0`` (0.6).
        beta: rate of change of the decision range, ``>= 0`` (0.08).
        n_t: desired number of neighbours, ``>= 1`` (5).
        step_size: ``s``, the step toward the chosen neighbour, in field units (0.03 on ``[-3, 3]^2``).
        l0: every glowworm's initial luciferin (5).
        sensor_range: ``r_s``, the largest decision range; ``None``: ``range_fraction`` of the space.
        initial_range: ``r_d(0)``; ``None``: ``r_s``.
        range_fraction: ``r_s`` as a fraction of the smallest box side or the sphere's diameter (0.5).
    """

    rho: float = 0.4
    gamma: float = 0.6
    beta: float = 0.08
    n_t: int = 5
    step_size: float = 0.03
    l0: float = 5.0
    sensor_range: float | None = None
    initial_range: float | None = None
    range_fraction: float = 0.5

    def __post_init__(self):
        def finite(v):
            return isinstance(v, (int, float, np.integer, np.floating)) and bool(np.isfinite(v))

        if not (finite(self.rho) and 0.0 <= self.rho <= 1.0):
            raise BmoInputError(f"rho: expected a number in [0, 1], got {self.rho!r}")
        if not (finite(self.gamma) and self.gamma > 0):
            raise BmoInputError(f"gamma: expected a number > 0, got {self.gamma!r}")
        if not (finite(self.beta) and self.beta >= 0):
            raise BmoInputError(f"beta: expected a number >= 0, got {self.beta!r}")
        if not (isinstance(self.n_t, (int, np.integer)) and self.n_t >= 1):
            raise BmoInputError(f"n_t: expected an integer >= 1, got {self.n_t!r}")
        if not (finite(self.step_size) and self.step_size > 0):
            raise BmoInputError(f"step_size: expected a number > 0, got {self.step_size!r}")
        if not finite(self.l0):
            raise BmoInputError(f"l0: expected a finite number, got {self.l0!r}")
        if self.sensor_range is not None and not (finite(self.sensor_range) and self.sensor_range > 0):
            raise BmoInputError(f"sensor_range: expected a number > 0, got {self.sensor_range!r}")
        if self.initial_range is not None:
            top = self.sensor_range if self.sensor_range is not None else np.inf
            if not (finite(self.initial_range) and 0 <= self.initial_range <= top):
                raise BmoInputError(
                    f"initial_range: expected a number in [0, sensor_range], got {self.initial_range!r}"
                )
        if not (finite(self.range_fraction) and 0 < self.range_fraction <= 1):
            raise BmoInputError(f"range_fraction: expected a number in (0, 1], got {self.range_fraction!r}")

    def ranges(self, space) -> tuple[float, float]:
        """``(r_s, r_d(0))`` for ``space`` (see the module notes on how they are chosen)."""
        r_s = self.sensor_range if self.sensor_range is not None else self.range_fraction * _extent(space)
        r_d0 = self.initial_range if self.initial_range is not None else r_s
        if r_d0 > r_s:
            raise BmoInputError(f"initial_range: expected a number in [0, sensor_range={r_s:g}], got {r_d0!r}")
        return float(r_s), float(r_d0)

    @classmethod
    def for_space(cls, space, **overrides) -> GSOCfg:
        """K&G's constants with the step scaled to ``space``: ``s = 0.005 x`` its extent (0.03 on a side of 6)."""
        return replace(cls(), step_size=0.005 * _extent(space), **overrides)


def _extent(space) -> float:
    """The length the default ranges scale with: the smallest box side, or the sphere's diameter."""
    if isinstance(space, Sphere):
        return 2.0 * space.radius
    if isinstance(space, Box):
        return float(np.min(space.hi - space.lo))
    raise BmoInputError(f"space: expected a Box or a Sphere, got {type(space).__name__}")


def update_luciferin(luciferin: np.ndarray, fitness: np.ndarray, rho: float, gamma: float) -> np.ndarray:
    """Phase 1: ``(1 - rho) l + gamma J``."""
    return (1.0 - rho) * np.asarray(luciferin, dtype=float) + gamma * np.asarray(fitness, dtype=float)


def select_neighbours(
    luciferin: np.ndarray, positions: np.ndarray, ranges: np.ndarray, u: np.ndarray, *, chunk: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Phases 2-3: ``(chosen (N,) int, neighbour counts (N,) int)``; chosen is i when N_i is empty.

    ``u`` (N,) are uniform numbers in [0, 1): glowworm i takes the first j whose running sum of
    ``l_j - l_i`` over its neighbours exceeds ``u_i`` times the total (an inverse-CDF draw).
    Row chunks of ``chunk`` rows (default: as :mod:`bmo3d.algorithm.bmo`) give the same result for any size.
    """
    luciferin = np.asarray(luciferin, dtype=float)
    positions = np.asarray(positions, dtype=float)
    ranges = np.asarray(ranges, dtype=float)
    u = np.asarray(u, dtype=float)
    n = positions.shape[0]
    chosen = np.arange(n)
    counts = np.zeros(n, dtype=np.int64)

    def rows_choose(rows, buf):
        d = cdist(positions[rows], positions, "euclidean", out=buf)  # (rows, N)
        gain = luciferin[None, :] - luciferin[rows, None]  # (rows, N) l_j - l_i
        near = (d < ranges[rows, None]) & (gain > 0.0)  # the diagonal has gain 0: never a neighbour
        counts[rows] = near.sum(axis=1)
        np.copyto(gain, 0.0, where=~near)
        cdf = np.cumsum(gain, axis=1, out=gain)  # (rows, N) non-decreasing
        target = u[rows] * cdf[:, -1]
        pick = np.count_nonzero(cdf <= target[:, None], axis=1)  # first j with cdf_j > target
        over = pick >= n  # u_i x total rounded up to the total: take the last neighbour
        if over.any():
            pick[over] = n - 1 - np.argmax(near[over, ::-1], axis=1)
        chosen[rows] = np.where(counts[rows] > 0, pick, chosen[rows])

    bmo.map_row_chunks(rows_choose, n, chunk)
    return chosen, counts


def update_ranges(ranges: np.ndarray, counts: np.ndarray, r_s: float, beta: float, n_t: int) -> np.ndarray:
    """Phase 5: ``min(r_s, max(0, r_d + beta (n_t - |N_i|)))``."""
    return np.minimum(r_s, np.maximum(0.0, np.asarray(ranges, dtype=float) + beta * (n_t - np.asarray(counts))))


class GSOSwarm(IterativeSwarm):
    """N glowworms running GSO on ``field`` inside ``space``; the interface of :class:`~bmo3d.algorithm.swarm.Swarm`.

    ``history.uv`` holds the luciferin and ``history.lmates`` the chosen neighbour (i itself when
    it had none). The current decision ranges are in :attr:`ranges` ``(N,)``.
    """

    def __init__(
        self,
        field: Field,
        n: int,
        cfg: GSOCfg | None = None,
        *,
        space=None,
        seed: int | np.random.Generator | None = 0,
        positions=None,
        record: bool = False,
        dt: float = 1.0,
    ):
        self.cfg = cfg or GSOCfg()
        self._place(field, n, space, seed, positions, dt)
        self.r_s, r_d0 = self.cfg.ranges(self.space)
        self.luciferin = np.full(n, float(self.cfg.l0))  # (N,)
        self.fitness = np.full(n, np.nan)  # (N,) last sensed
        self.lmates = np.arange(n)  # (N,) chosen neighbours
        self.ranges = np.full(n, r_d0)  # (N,) decision ranges
        self.iteration = 0
        self.history = History() if record else None
        if self.history is not None:
            self.history.positions.append(self.positions.copy())

    @property
    def uv(self) -> np.ndarray:
        """The luciferin, under the name every swarm's interface gives its agents' signal (BMO's UV)."""
        return self.luciferin

    def step(self) -> None:
        """One GSO iteration: sense, update luciferin, choose neighbours, move, update ranges."""
        cfg = self.cfg
        t = self.t
        self.fitness = self.field.value(self.positions, t)
        self.luciferin = update_luciferin(self.luciferin, self.fitness, cfg.rho, cfg.gamma)
        u = self.rng.random(self.n)
        self.lmates, counts = select_neighbours(self.luciferin, self.positions, self.ranges, u)
        new = self.space.step(self.positions, self.lmates, cfg.step_size)
        self.ranges = update_ranges(self.ranges, counts, self.r_s, cfg.beta, cfg.n_t)
        if self.history is not None:
            self.history.record(t, self.luciferin, self.fitness, self.lmates, new)
        self.positions = new
        self.iteration += 1
