"""Servovalve and cylinder physics that MuJoCo lacks (paper Eqs. 1-3), and cylinders on MuJoCo actuators.

``parameters``: the frozen parameter dataclass (Table 1). ``servo``: the pure
right-hand side of one cylinder's valve and chambers and its RK4 step.
``cylinder``: cylinders bound to MuJoCo actuators and the compiled loop that
steps them with MuJoCo (imported on its own: it loads MuJoCo).
"""

from hydromj.hydraulics.parameters import PACKED_FIELDS, CylinderParameters, RamParameters, pack
from hydromj.hydraulics.servo import orifice_flows, ram_rhs

__all__ = ["PACKED_FIELDS", "CylinderParameters", "RamParameters", "pack", "orifice_flows", "ram_rhs"]
