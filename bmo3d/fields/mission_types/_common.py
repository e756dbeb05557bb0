"""Helpers the application mission types share."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from bmo3d.errors import BmoInputError


def _renamed(exc: BmoInputError, where: str, prefixes: tuple[str, ...]) -> BmoInputError:
    """The field module's error with its own key prefix (``fire.``) replaced by the mission's (``field.``)."""
    msg = str(exc)
    for p in prefixes:
        if msg.startswith(p):
            return BmoInputError(f"{where}.{msg[len(p):]}")
    return BmoInputError(f"{where}: {msg}")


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


def _dataclass_from(cls, table: dict, where: str, base=None):
    """``cls`` (or ``replace(base)``) with the keys of ``table``; tuples checked for their length."""
    names = {f.name for f in fields(cls)} - {"ships"}
    unknown = sorted(set(table) - names)
    if unknown:
        raise BmoInputError(f"{where}.{unknown[0]}: unknown key; expected one of {', '.join(sorted(names))}")
    base = base if base is not None else cls()
    kw = {}
    for k, v in table.items():
        old = getattr(base, k)
        if isinstance(old, tuple):
            if not isinstance(v, list) or len(v) != len(old):
                raise BmoInputError(f"{where}.{k}: expected a list of {len(old)} numbers, got {v!r}")
            v = tuple(v)
        elif isinstance(old, (int, float)) and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise BmoInputError(f"{where}.{k}: expected a number, got {v!r}")
        elif isinstance(old, int) and not isinstance(old, bool) and not isinstance(v, int):
            raise BmoInputError(f"{where}.{k}: expected an integer, got {v!r}")
        kw[k] = v
    return replace(base, **kw)
