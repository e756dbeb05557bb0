"""Helpers the application mission types share."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from bmo3d.config import check_range, finite_number
from bmo3d.errors import BmoInputError


def _renamed(exc: BmoInputError, where: str, prefixes: tuple[str, ...]) -> BmoInputError:
    """The field module's error with its own key prefix (``fire.``) replaced by the mission's (``field.``)."""
    msg = str(exc)
    if msg.startswith(f"{where}.") or msg.startswith(f"{where}:"):
        return exc
    for p in prefixes:
        if msg.startswith(p):
            return BmoInputError(f"{where}.{msg[len(p) :]}")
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


def _dataclass_from(cls, table: dict, where: str, base=None, ranges: dict | None = None):
    """``cls`` (or ``replace(base)``) with the keys of ``table``, typed like the defaults: numbers
    finite (:func:`bmo3d.config.finite_number`), integers integers, tuples of their length, each
    key in ``ranges`` (``key -> Range``) within its range (every element of a tuple)."""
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
            v = tuple(_typed(o, x, f"{where}.{k}[{i}]") for i, (o, x) in enumerate(zip(old, v, strict=True)))
        else:
            v = _typed(old, v, f"{where}.{k}")
        if ranges and k in ranges:
            check_range(v, ranges[k], f"{where}.{k}")
        kw[k] = v
    return replace(base, **kw)


def _typed(old, v, where: str):
    """``v`` checked against the type of the default ``old``."""
    if isinstance(old, bool):
        if not isinstance(v, bool):
            raise BmoInputError(f"{where}: expected true or false, got {v!r}")
        return v
    if isinstance(old, int):
        return finite_number(v, where, integer=True)
    if isinstance(old, float):
        return finite_number(v, where)
    if isinstance(old, str) and not isinstance(v, str):
        raise BmoInputError(f"{where}: expected a string, got {v!r}")
    return v
