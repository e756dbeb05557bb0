"""The seven parameters of a COMMAND_LONG / COMMAND_INT, read only through checks (NaN, inf, range, integer)."""

from __future__ import annotations

import math


class BadParam(ValueError):
    """A command parameter that is missing, non-finite, out of range or not an integer (-> DENIED)."""


class CommandParams:
    """The seven parameters of one COMMAND_LONG/COMMAND_INT, read only through checks.

    ``number(k)`` and ``integer(k)`` take MAVLink's 1-based index and raise :class:`BadParam` on NaN,
    inf, a value out of ``[lo, hi]`` or (``integer``) a fraction; NaN gives ``default`` where MAVLink
    lets NaN mean "unset" (then ``default`` must be given).
    """

    def __init__(self, p, frame: int | None = None):
        self.p = tuple(float(v) for v in p)
        self.frame = frame  # COMMAND_INT's frame (params 5 and 6 are then degrees * 1e7); None: COMMAND_LONG

    def number(self, k: int, lo: float = -math.inf, hi: float = math.inf, default: float | None = None) -> float:
        v = self.p[k - 1]
        if math.isnan(v) and default is not None:
            return default
        if not (math.isfinite(v) and lo <= v <= hi):
            raise BadParam(f"param{k} = {v!r}: expected a finite number in [{lo:g}, {hi:g}]")
        return v

    def integer(self, k: int, lo: int, hi: int, default: int | None = None) -> int:
        v = self.number(k, lo, hi, default)
        if v != round(v):
            raise BadParam(f"param{k} = {v!r}: expected an integer")
        return int(v)
