"""Direct bindings of ``mj_step``, ``mj_step1`` and ``mj_step2`` from MuJoCo's shared library.

The coupled hydraulic/rigid-body loop runs inside one compiled numba function;
calling MuJoCo's C functions from there removes the interpreter from the
1 kHz physics loop. The library and the ``MjModel``/``MjData`` pointers are the
ones the ``mujoco`` Python package itself uses, so the result is bit-identical
to ``mujoco.mj_step`` (checked in ``tests/test_rig.py``).

Two forms: ctypes function objects (``mj_step``, ``mj_step1``, ``mj_step2``;
numba bakes their address into the compiled code, so a function using them
cannot be cached across processes), and numba external functions called by
symbol name (``mj_step1_symbol``, ``mj_step2_symbol``; the library is loaded
into LLVM's symbol table here, so the compiled code links by name and numba's
on-disk cache can hold it).
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import Any

import llvmlite.binding as llvm
import mujoco
from numba.core import types


def _library() -> ctypes.CDLL:
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(
        glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
    )
    if not found:
        raise ImportError(f"libmujoco not found in {folder}")
    return ctypes.CDLL(found[0])


_LIB = _library()
llvm.load_library_permanently(_LIB._name)


def _bind(name: str):
    function = getattr(_LIB, name)
    function.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    function.restype = None
    return function


mj_step = _bind("mj_step")
mj_step1 = _bind("mj_step1")
"""Position and velocity stages (actuator lengths and velocities are then current)."""
mj_step2 = _bind("mj_step2")
"""Actuation, acceleration and integration (after the controls are written)."""

# Any: a numba type, callable only inside compiled code (numba's stubs type it as a Type, not a function).
mj_step1_symbol: Any = types.ExternalFunction("mj_step1", types.void(types.intp, types.intp))
"""``mj_step1(model_ptr, data_ptr)`` by symbol, for cached numba code."""
mj_step2_symbol: Any = types.ExternalFunction("mj_step2", types.void(types.intp, types.intp))
"""``mj_step2(model_ptr, data_ptr)`` by symbol, for cached numba code."""
