"""Particle swarm optimisation as a planner for robots: the canonical constriction PSO, lbest ring.

Which PSO: Clerc and Kennedy's constriction form (M. Clerc, J. Kennedy, "The particle swarm:
explosion, stability, and convergence in a multidimensional complex space", IEEE Trans. Evol.
Comput. 6(1), 2002), with ``phi = c1 + c2 = 4.1``, ``chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|
~= 0.72984`` (Bratton and Kennedy's "standard PSO", 2007), on a ring (lbest) topology: each
particle's social term is the best of its own and its ring neighbours' personal bests (J. Kennedy,
R. Mendes, "Population structure and particle swarm performance", CEC 2002; X. Li, "Niching
without niching parameters: particle swarm optimization using a ring topology", IEEE Trans. Evol.
Comput. 14(1), 2010, which shows the ring as the usual multimodal form). Per robot i, per iteration::

    v_i <- chi (v_i + c1 r1 * (p_i - x_i) + c2 r2 * (l_i - x_i))      r1, r2 ~ U[0, 1)^D
    x_i <- x_i + v_i

``p_i`` is the best place robot i has read (its own estimate and reading), ``l_i`` the best
personal best among i and the ``neighbours`` robots on each side of it on the ring of robot
indices, as received over the radio (a lost message drops that neighbour this iteration).

Robots: ``|v_i|`` is clamped to ``max_step`` (default the host's step: a mission's
``bmo.step_size``, so PSO moves at most as far per iteration as BMO), the target is kept inside the
space, and the velocity carried on is the move actually planned (a clipped component stops: the
"absorbing wall"). Velocities start at zero. A robot that does not work keeps its state and stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bmo3d.algorithm.plan import Plan, PlanState
from bmo3d.algorithm.protocol import Radio
from bmo3d.core.errors import BmoInputError
from bmo3d.core.validate import check, num


@dataclass(frozen=True)
class PSOCfg:
    """The ``[planner]`` table of ``name = "pso"``.

    Attributes:
        chi: the constriction coefficient (0.72984, Clerc and Kennedy's with phi = 4.1).
        c1, c2: the cognitive and social acceleration coefficients (2.05 each).
        neighbours: ring neighbours on each side of a robot (1: the ring of Li 2010).
        max_step: the largest move per iteration (field units: m for robots); ``None``: the host's step.
    """

    chi: float = num(0.72984, gt=0, le=1)
    c1: float = num(2.05, ge=0)
    c2: float = num(2.05, ge=0)
    neighbours: int = num(1, ge=1)
    max_step: float | None = num(None, gt=0)

    def __post_init__(self):
        check(self.c1 + self.c2 > 0, "c2", "c1 + c2 > 0", self.c2)


@dataclass(frozen=True)
class PSOState(PlanState):
    """PSO's state: ``uv`` is each robot's personal best reading (its signal), ``last_move`` its
    velocity, ``steps`` its speed limit; ``best`` (N, D) where it read its personal best."""

    best: np.ndarray


def ring(n: int, k: int) -> np.ndarray:
    """(N, N) bool: j is one of the ``k`` robots on either side of i on the ring of indices (never i)."""
    d = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
    d = np.minimum(d, n - d)
    return (d >= 1) & (d <= k)


class PSOPlanner:
    """Constriction PSO on a ring, a :class:`~bmo3d.algorithm.protocol.Planner` (module docstring)."""

    Config = PSOCfg

    def __init__(self, config: PSOCfg | None, *, space, dim: int, n: int, rng, step_size: float | None = None):
        self.cfg = config or PSOCfg()
        vmax = self.cfg.max_step if self.cfg.max_step is not None else step_size
        if vmax is None:
            raise BmoInputError("max_step: expected a number > 0 (no host step to default to)")
        self.space, self.rng = space, rng
        self.neighbourhood = ring(n, self.cfg.neighbours)
        self.state = PSOState(
            np.full(n, -np.inf), np.full(n, float(vmax)), np.zeros((n, dim)), np.full((n, dim), np.nan)
        )

    def plan(self, estimates: np.ndarray, fitness: np.ndarray, alive: np.ndarray, radio: Radio | None) -> Plan:
        cfg, st = self.cfg, self.state
        x = np.asarray(estimates, dtype=float)
        n, dim = x.shape
        idx = np.arange(n)
        better = alive & np.isfinite(fitness) & (fitness > st.uv)
        best_fit = np.where(better, fitness, st.uv)
        best = np.where(better[:, None], x, st.best)
        if radio is None:
            heard = self.neighbourhood & alive[None, :]
            rx_fit, rx_best = np.broadcast_to(best_fit, (n, n)), np.broadcast_to(best, (n, n, dim))
        else:
            inbox = radio.broadcast(alive, "pso", best=best, fit=best_fit)
            heard = self.neighbourhood & inbox.valid
            rx_fit, rx_best = inbox["fit"], inbox["best"]
        cand = np.where(heard, rx_fit, -np.inf)
        j = np.argmax(cand, axis=1)
        social = cand[idx, j] > best_fit
        lmates = np.where(social, j, idx)
        lbest = np.where(social[:, None], rx_best[idx, j], best)
        # a robot with no reading yet has no attraction
        p = np.where(np.isfinite(best), best, x)
        lb = np.where(np.isfinite(lbest), lbest, x)
        r1, r2 = self.rng.random((2, n, dim))
        v = cfg.chi * (st.last_move + cfg.c1 * r1 * (p - x) + cfg.c2 * r2 * (lb - x))
        speed = np.linalg.norm(v, axis=1)
        v *= np.minimum(1.0, st.steps / np.maximum(speed, 1e-300))[:, None]
        v[~alive] = 0.0
        targets = self.space.contain(x + v)
        targets[~alive] = x[~alive]
        moves = targets - x
        self.state = PSOState(best_fit, st.steps, moves, best)
        return Plan(self.state, np.asarray(fitness, dtype=float), lmates, targets, moves, lb)
