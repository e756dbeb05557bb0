"""The one way bmo3d compiles a kernel: numba's ``njit`` with the house settings.

Every kernel is a plain function decorated with :func:`kernel` where it is defined (numba compiles
it on its first call and keeps the machine code on disk, so later processes load it). No fast-math:
every operation is the IEEE one in the order written, which the exact kernels need. Every kernel
releases the GIL while it runs, so a kernel called on one thread runs beside MuJoCo's step or another
kernel on another (the shards of a large swarm, :mod:`bmo3d.sim.shards`). A parallel kernel comes
with a single-thread twin (:func:`twins`) for small swarms.
"""

from __future__ import annotations

import contextlib
import types
from typing import Any, Literal

import numba


def kernel(fn=None, *, parallel: bool = False, inline: Literal["never", "always"] = "never") -> Any:
    """``numba.njit(cache=True, fastmath=False, nogil=True)`` on ``fn`` (as ``@kernel`` or ``@kernel(inline=...)``)."""

    def wrap(f) -> Any:  # a numba dispatcher, called like f
        return numba.njit(cache=True, fastmath=False, nogil=True, parallel=parallel, inline=inline)(f)

    return wrap if fn is None else wrap(fn)


def _renamed(fn, name: str):
    """``fn`` under another name. numba's disk cache keys a kernel by its name and line, not by
    ``parallel=``: without this the serial and the threaded twin would load each other's machine code."""
    copy = types.FunctionType(fn.__code__, fn.__globals__, name, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = name
    return copy


def twins(fn) -> tuple:
    """``(threaded, serial)``: ``fn`` compiled with ``parallel=True`` and, under its own name, without."""
    return kernel(fn, parallel=True), kernel(_renamed(fn, fn.__name__ + "_serial"))


@contextlib.contextmanager
def chunks_per_thread(n: int):
    """Within the block, a parallel kernel hands its threads ``n`` loop iterations at a time (dynamic
    scheduling: a thread slowed down by other work on the machine takes fewer)."""
    previous = numba.set_parallel_chunksize(n)
    try:
        yield
    finally:
        numba.set_parallel_chunksize(previous)
