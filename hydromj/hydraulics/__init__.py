"""Servovalve and cylinder physics that MuJoCo lacks (paper Eqs. 1-3)."""

from hydromj.hydraulics.parameters import PACKED_FIELDS, RamParameters, pack
from hydromj.hydraulics.servo import advance_rams, orifice_flows, ram_rhs

__all__ = ["PACKED_FIELDS", "RamParameters", "pack", "advance_rams", "orifice_flows", "ram_rhs"]
