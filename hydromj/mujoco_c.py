"""Direct bindings of ``mj_step``, ``mj_step1`` and ``mj_step2`` from MuJoCo's shared library.

The coupled hydraulic/rigid-body loop runs inside one compiled numba function;
calling MuJoCo's C functions from there removes the interpreter from the
1 kHz physics loop. The library and the ``MjModel``/``MjData`` pointers are the
ones the ``mujoco`` Python package itself uses, so the result is bit-identical
to ``mujoco.mj_step`` (checked in ``tests/test_rig.py``).
"""

from __future__ import annotations

import ctypes
import glob
import os

import mujoco


def _library() -> ctypes.CDLL:
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"libmujoco not found in {folder}")
    return ctypes.CDLL(found[0])


_LIB = _library()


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
