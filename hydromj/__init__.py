"""hydromj: hydraulic actuators on MuJoCo.

``import hydromj`` registers the Gymnasium ids (``hydromj/DualRam-v0``, by
string entry points: :mod:`hydromj.envs`), so ``gymnasium.make`` finds them
after ``import hydromj`` (``gymnasium.register_envs(hydromj)``).

Public names (imported on first use, so ``import hydromj`` alone loads
neither MuJoCo nor torch, and entry points can still choose MuJoCo's GL backend):

* :class:`CylinderParameters` (valve, chamber, oil and P-loop parameters),
  :class:`Cylinder` (a cylinder bound to a named MuJoCo actuator),
  :class:`HydraulicCylinders` (the cylinders of any model: static balance,
  stepping, pressures), :func:`make_force_actuators` (prepare a user's MjSpec),
  :class:`ForceProbe`, :class:`SimulationDiverged`;
* :func:`build_ram_rig`, :class:`RigDescription`, :class:`SpringObject`,
  :class:`RigSimulator`: the paper's rig and its N-ram chains, batched.
"""

from __future__ import annotations

import importlib
from typing import Any

from hydromj import envs as _envs  # noqa: F401  # registers the Gymnasium ids; imports gymnasium alone

_PUBLIC = {
    "Cylinder": "hydromj.hydraulics.cylinder",
    "ForceProbe": "hydromj.hydraulics.cylinder",
    "HydraulicCylinders": "hydromj.hydraulics.cylinder",
    "SimulationDiverged": "hydromj.hydraulics.cylinder",
    "make_force_actuators": "hydromj.hydraulics.cylinder",
    "RamParameters": "hydromj.hydraulics.parameters",
    "CylinderParameters": "hydromj.hydraulics.parameters",
    "RigDescription": "hydromj.rig",
    "SpringObject": "hydromj.rig",
    "build_ram_rig": "hydromj.rig",
    "RigSimulator": "hydromj.simulator",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name not in _PUBLIC:
        raise AttributeError(f"module 'hydromj' has no attribute {name!r}")
    value = getattr(importlib.import_module(_PUBLIC[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
