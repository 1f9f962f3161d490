"""MuJoCo's C functions callable from compiled code: their addresses in the shipped library, and numba
intrinsics that call a ``void`` function at an address given at run time.

The addresses are arguments, never constants compiled in: the library loads at another address in each
process, and the kernels are cached on disk across processes. Pointers are int64 (``array.ctypes.data``,
``MjModel._address``), ``int`` arguments int32 in C.
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import NamedTuple

import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from nudgebot.errors import NudgebotError

__all__ = ["CFunctions", "c_functions", "call_pp", "call_ppp", "call_ppppi", "model_address", "data_address"]

_PTR = ir.IntType(8).as_pointer()


class CFunctions(NamedTuple):
    """The addresses (int) of the MuJoCo functions the physics batch calls."""

    step1: int
    step2: int
    jac_site: int
    full_m: int
    solve_m: int
    mat2quat: int


_cache: list[CFunctions] = []


def c_functions() -> CFunctions:
    """The addresses in the libmujoco the ``mujoco`` package loaded (the same library, already in memory)."""
    if not _cache:
        here = os.path.dirname(mujoco.__file__)
        found = sorted(glob.glob(os.path.join(here, "libmujoco.so*")) + glob.glob(os.path.join(here, "libmujoco*.dylib")))
        if not found:
            raise NudgebotError(f"expected MuJoCo's shared library (libmujoco.so*) in {here}")
        lib = ctypes.CDLL(found[0])
        addr = lambda name: int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value)  # noqa: E731
        _cache.append(CFunctions(addr("mj_step1"), addr("mj_step2"), addr("mj_jacSite"), addr("mj_fullM"),
                                 addr("mj_solveM"), addr("mju_mat2Quat")))
    return _cache[0]


def model_address(model: mujoco.MjModel) -> int:
    """The ``mjModel*`` of ``model`` (valid while it lives)."""
    return int(model._address)


def data_address(data: mujoco.MjData) -> int:
    """The ``mjData*`` of ``data`` (valid while it lives)."""
    return int(data._address)


def _call(builder, args, ints=()):
    kinds = [ir.IntType(32) if i in ints else _PTR for i in range(len(args) - 1)]
    fnty = ir.FunctionType(ir.VoidType(), kinds)
    fn = builder.inttoptr(args[0], fnty.as_pointer())
    values = [builder.trunc(a, ir.IntType(32)) if i in ints else builder.inttoptr(a, _PTR)
              for i, a in enumerate(args[1:])]
    builder.call(fn, values)


@intrinsic
def call_pp(typingctx, fn, a, b):
    """``void fn(void* a, void* b)``; all int64."""
    def codegen(context, builder, signature, args):
        _call(builder, args)
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64), codegen


@intrinsic
def call_ppp(typingctx, fn, a, b, c):
    """``void fn(void* a, void* b, void* c)``; all int64."""
    def codegen(context, builder, signature, args):
        _call(builder, args)
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64, types.int64), codegen


@intrinsic
def call_ppppi(typingctx, fn, a, b, c, d, i):
    """``void fn(void* a, void* b, void* c, void* d, int i)``; all int64 (i truncated to int)."""
    def codegen(context, builder, signature, args):
        _call(builder, args, ints=(4,))
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64, types.int64, types.int64, types.int64), codegen


def addresses_of(*arrays: np.ndarray) -> tuple[int, ...]:
    """The data pointers of C-contiguous ``arrays`` (each checked: MuJoCo reads them as dense)."""
    for a in arrays:
        if not a.flags.c_contiguous or a.dtype != np.float64:
            raise NudgebotError("expected C-contiguous float64 arrays for MuJoCo's C functions")
    return tuple(int(a.ctypes.data) for a in arrays)
