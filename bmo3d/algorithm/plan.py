"""What one planner iteration carries and returns: :class:`PlanState`, :class:`Plan`, and the adaptive
step rule every variant shares (:func:`adapt_steps`). The variants (:mod:`bmo3d.algorithm.planner`'s
paper BMO, :mod:`bmo3d.algorithm.niching`) import these; nothing here imports a variant."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from bmo3d.algorithm.planner import BMOCfg


def adapt_steps(steps, own_mate, move_prev, move_now, cfg: BMOCfg) -> np.ndarray:
    """Per-Bfly step sizes for the next iteration (pure).

    Shrink by ``step_shrink`` when a Bfly is its own l-mate or turned back (its move points against
    its previous move); otherwise grow by ``step_grow``; always within ``[step_floor, step_size]``.
    """
    reversed_ = np.sum(move_prev * move_now, axis=1) < 0.0
    shrink = own_mate | reversed_
    new = np.where(shrink, steps * cfg.step_shrink, steps * cfg.step_grow)
    return np.clip(new, cfg.step_floor, cfg.step_size)


@dataclass(frozen=True)
class PlanState:
    """What BMO carries from one iteration to the next: ``uv`` (N,), ``steps`` (N,) and each Bfly's
    last move ``last_move`` (N, D) (for the adaptive step)."""

    uv: np.ndarray
    steps: np.ndarray
    last_move: np.ndarray

    @classmethod
    def initial(cls, n: int, dim: int, cfg: BMOCfg) -> PlanState:
        return cls(np.full(n, float(cfg.uv0)), np.full(n, float(cfg.step_size)), np.zeros((n, dim)))


@dataclass(frozen=True)
class Plan:
    """One iteration's outcome: the next ``state``, the ``fitness`` used, ``lmates`` (N,), the
    ``targets`` (N, D) inside the space, the ``moves`` (N, D) = targets - positions, and ``mates``
    (N, D), where each Bfly believed its l-mate to be."""

    state: PlanState
    fitness: np.ndarray
    lmates: np.ndarray
    targets: np.ndarray
    moves: np.ndarray
    mates: np.ndarray
