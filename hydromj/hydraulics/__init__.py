"""Servovalve and cylinder physics that MuJoCo lacks (paper Eqs. 1-3), and cylinders on MuJoCo actuators.

``parameters``: the frozen parameter dataclasses (Table 1; the power unit). ``layout``: the columns of
the packed row the compiled code reads (the valve block, then the cylinder's own). ``servo``: the pure
right-hand side of one cylinder's valve and chambers (its volume law, ``chamber_volumes``) and its RK4
step. ``supply``: the power unit's model. ``kernel``: the compiled loop that steps them with MuJoCo
(``jit_cache`` keeps its on-disk cache in step with every module compiled into it). ``cylinder``:
cylinders bound to MuJoCo actuators, the loop's Python face (imported on its own: it loads MuJoCo).

The compiled models (``orifice_flows``, ``ram_rhs``) are imported on first use, so that reading the
parameters (what a config does) does not load numba.
"""

from __future__ import annotations

import importlib
from typing import Any

from hydromj.hydraulics.parameters import PACKED_FIELDS, CylinderParameters, RamParameters, pack

_COMPILED = {"orifice_flows": "hydromj.hydraulics.servo", "ram_rhs": "hydromj.hydraulics.servo"}

__all__ = ["PACKED_FIELDS", "CylinderParameters", "RamParameters", "pack", "orifice_flows", "ram_rhs"]


def __getattr__(name: str) -> Any:
    if name not in _COMPILED:
        raise AttributeError(f"module 'hydromj.hydraulics' has no attribute {name!r}")
    return getattr(importlib.import_module(_COMPILED[name]), name)
