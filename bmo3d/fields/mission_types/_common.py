"""Helpers the application mission types share."""

from __future__ import annotations

import numpy as np

from bmo3d.errors import BmoInputError


def _need_box(mission, where: str, kind: str) -> None:
    if mission.arena.shape != "box":
        raise BmoInputError(f"arena.shape: expected 'box' for field type {kind!r}, got {mission.arena.shape!r}")


def _frame(mission) -> tuple[np.ndarray, np.ndarray]:
    lo = np.asarray(mission.arena.origin, float)
    return lo, lo + np.asarray(mission.arena.size, float)


def _r(x, nd: int = 3):
    """A JSON-ready float (``None`` for NaN / inf)."""
    x = float(x)
    return round(x, nd) if np.isfinite(x) else None
