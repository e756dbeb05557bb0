"""MuJoCo's step called from compiled code, so a driver runs several physics steps in one kernel call.

Between the events that need Python (the position loop, the safety layer, the effects, the contact
filter's refresh) a quadrotor's physics step is ``mj_step1``, its compiled inner loop and ``mj_step2``;
a kernel that makes those calls itself saves the Python between them (about 14 us a step). The kernel
gets the library's ``mj_step1`` / ``mj_step2`` and the model's and data's addresses as integers
(:func:`step_functions`, ``MjModel._address``), so numba caches it like any other kernel; the calls are
the same C functions on the same structures as ``mujoco.mj_step1(m, d)``, so the motion is the same bits.

A MuJoCo warning inside is MuJoCo's own (printed, and counted in ``data.warning``). A fatal error, which
the bindings turn into a Python exception, cannot cross compiled code; it comes from running out of the
arena (contacts and constraints), and drivers coast only while no robot can touch anything.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
from collections.abc import Callable
from typing import cast

import mujoco
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def _call_model_data(typingctx, fn, model, data):  # pragma: no cover (compiled)
    """``fn(model, data)`` in a kernel: ``fn`` the address of a C function ``void (const mjModel*,
    mjData*)``, ``model`` and ``data`` the structures' addresses (all integers)."""
    if not all(isinstance(t, types.Integer) for t in (fn, model, data)):
        return None

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fn_t = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        f = builder.inttoptr(args[0], fn_t.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return types.void(fn, model, data), codegen


#: ``call_model_data(fn, model, data)`` in a kernel (the intrinsic's first parameter is numba's own).
call_model_data: Callable[[int, int, int], None] = cast(Callable[[int, int, int], None], _call_model_data)


def _library_path() -> str | None:
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        found = sorted(glob.glob(os.path.join(here, pattern)))
        if found:
            return found[0]
    return None


@functools.cache
def step_functions() -> tuple[int, int] | None:
    """(address of ``mj_step1``, of ``mj_step2``) in the MuJoCo library the bindings use, or None where
    it is not found beside them (drivers then step from Python)."""
    path = _library_path()
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(path)  # already loaded by the bindings: the same library, not a second copy
        step1 = ctypes.cast(lib.mj_step1, ctypes.c_void_p).value
        step2 = ctypes.cast(lib.mj_step2, ctypes.c_void_p).value
    except (OSError, AttributeError):
        return None
    return None if step1 is None or step2 is None else (int(step1), int(step2))


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[int, int]:
    """The structures' addresses, for :func:`call_model_data`."""
    return int(model._address), int(data._address)
