"""The resource budget: a run estimated not to fit this machine (memory, time per iteration, time in all)
is refused with one error naming the key that sets its size, unless large runs are allowed
(``--allow-large`` or ``BMO3D_ALLOW_LARGE=1``)."""

from __future__ import annotations

import os

from bmo3d.core.errors import BmoInputError

#: Set by ``--allow-large`` (or ``BMO3D_ALLOW_LARGE=1``): run what the estimates say will not fit.
ALLOW_LARGE = False
#: The longest one iteration may be estimated to take (s) before a run is refused.
MAX_ITERATION_S = 600.0
#: The longest a whole run may be estimated to take (s) before it is refused.
MAX_RUN_S = 24 * 3600.0
#: The most memory a run may be estimated to need (bytes); ``None``: 80% of this machine's.
MEMORY_LIMIT: float | None = None


def memory_bytes() -> int:
    """Physical memory of this machine (bytes); 8 GiB when it cannot be read."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def large_allowed() -> bool:
    return ALLOW_LARGE or os.environ.get("BMO3D_ALLOW_LARGE", "") not in ("", "0")


def _size(b: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if b >= scale:
            return f"{b / scale:.3g} {unit}"
    return f"{b / 1024:.3g} KiB"


def _duration(s: float) -> str:
    for unit, scale in (("days", 86400), ("h", 3600), ("min", 60)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s:.3g} s"


def check_budget(
    key: str, what: str, *, bytes_needed: float = 0.0, iteration_s: float = 0.0, total_s: float = 0.0
) -> None:
    """Refuse (one :class:`BmoInputError` naming ``key``) a run estimated to need more memory than
    80% of this machine's, more than :data:`MAX_ITERATION_S` per iteration or :data:`MAX_RUN_S`
    in all, unless large runs are allowed."""
    if large_allowed():
        return
    have = 0.8 * memory_bytes() if MEMORY_LIMIT is None else MEMORY_LIMIT
    hint = "; pass --allow-large (or set BMO3D_ALLOW_LARGE=1) to run it anyway"
    if not bytes_needed <= have:  # NaN-safe
        raise BmoInputError(
            f"{key}: {what} would need about {_size(bytes_needed)} of memory; at most "
            f"{_size(have)} allowed on this machine of {_size(memory_bytes())}{hint}"
        )
    if not iteration_s <= MAX_ITERATION_S:
        raise BmoInputError(
            f"{key}: {what} would take about {_duration(iteration_s)} per iteration on this "
            f"machine (at most {_duration(MAX_ITERATION_S)} allowed){hint}"
        )
    if not total_s <= MAX_RUN_S:
        raise BmoInputError(
            f"{key}: {what} would take about {_duration(total_s)} in all on this machine "
            f"(at most {_duration(MAX_RUN_S)} allowed){hint}"
        )
