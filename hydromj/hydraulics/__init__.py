"""Servovalve and cylinder physics that MuJoCo lacks (paper Eqs. 1-3), and cylinders on MuJoCo actuators.

``parameters``: the frozen parameter dataclasses (Table 1; the power unit). ``servo``: the pure
right-hand side of one cylinder's valve and chambers and its RK4 step. ``supply``: the power unit's
model. ``cylinder``: cylinders bound to MuJoCo actuators and the compiled loop that steps them with
MuJoCo (imported on its own: it loads MuJoCo).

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
