"""Servovalve and cylinder parameters of one hydraulic ram, in SI units.

Rigid-body quantities (piston + rod mass, viscous damping) live in
``assets/rig.xml``; MuJoCo has no fluid model, so everything about the oil,
the valve and the chambers lives here.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

# Column order of the packed parameter array handed to the compiled kernel.
PACKED_FIELDS: tuple[str, ...] = (
    "supply_pressure",
    "return_pressure",
    "piston_area",
    "annulus_area",
    "stroke",
    "line_volume",
    "discharge_coefficient",
    "orifice_area_gradient",
    "spool_gain",
    "spool_natural_frequency",
    "spool_damping_ratio",
    "fluid_density",
    "bulk_modulus",
    "proportional_gain",
    "max_command",
)
N_PACKED = len(PACKED_FIELDS)


@dataclasses.dataclass(frozen=True)
class RamParameters:
    """One servovalve-controlled single-rod ram (paper Eqs. 1-3).

    Defaults are Table 1 of Karpenko, Sepehri and Anderson (ASME JDSMC 2007),
    "Parameters of hydraulic actuators used in simulations". The proportional
    gain K_p of Eq. 1g is part of the servo loop, so it is carried here too.
    Mass m = 10 kg and damping b = 350 N s/m of Table 1 are in ``rig.xml``.
    """

    supply_pressure: float = 6.9e6
    """P_s [Pa]: Table 1, 6.9 MPa (1000 psi)."""
    return_pressure: float = 0.0
    """P_r [Pa]: Table 1, 0."""
    piston_area: float = 1.14e-3
    """A_1 [m^2], cap side: Table 1."""
    annulus_area: float = 6.33e-4
    """A_2 [m^2], rod side: Table 1."""
    stroke: float = 0.61
    """L [m]: Table 1."""
    line_volume: float = 4.15e-5
    """V-bar [m^3], volume of the connecting lines: Table 1."""
    discharge_coefficient: float = 0.6
    """C_v [-]: Table 1."""
    orifice_area_gradient: float = 0.02075
    """w [m^2/m], port slot width: Table 1."""
    spool_gain: float = 4.06e-5
    """k_v [m/V], spool position per volt: Table 1."""
    spool_natural_frequency: float = 2.0 * math.pi * 150.0
    """omega_v [rad/s]: Table 1, 150 Hz."""
    spool_damping_ratio: float = 0.5
    """zeta_v [-]: Table 1."""
    fluid_density: float = 847.0
    """rho [kg/m^3]: Table 1."""
    bulk_modulus: float = 689e6
    """beta [Pa]: Table 1, 689 MPa."""
    proportional_gain: float = 250.0
    """K_p [V/m] of the position loop u = K_p (x_ref - x), Eq. 1g: Table 1."""
    max_command: float = 10.0
    """|u| limit [V] of the servo amplifier. Not in Table 1: +/-10 V is the rated
    input of industrial servovalves (e.g. the Moog D765 of Sec. 5.1). The P-only
    sine baseline peaks at 8 V, so the limit only acts when a reference runs far
    from the ram (a runaway learner), where it keeps the valve opening, and so
    the explicit integration, bounded."""

    def validate(self, prefix: str = "hydraulics") -> None:
        """Raise ``ValueError`` naming the first non-physical value."""
        positive = [f for f in PACKED_FIELDS if f not in ("return_pressure",)]
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                key = "control.kp" if name == "proportional_gain" else f"{prefix}.{name}"
                raise ValueError(f"{key}={value!r}: must be a finite number > 0")
        if not (0 <= self.return_pressure < self.supply_pressure):
            raise ValueError(
                f"{prefix}.return_pressure={self.return_pressure!r}: must be in "
                f"[0, supply_pressure={self.supply_pressure!r})"
            )

    def packed(self) -> np.ndarray:
        """Return the parameters as a float64 vector in ``PACKED_FIELDS`` order."""
        return np.array([getattr(self, f) for f in PACKED_FIELDS], dtype=np.float64)

    def balanced_pressures(self) -> tuple[float, float]:
        """Chamber pressures (P_1, P_2) [Pa] at static balance with no load.

        A_1 P_1 = A_2 P_2 with P_1 + P_2 = P_s + P_r: the state a ram settles to
        with the spool closed (both chambers leak to neither port).
        """
        total = self.supply_pressure + self.return_pressure
        p1 = total * self.annulus_area / (self.piston_area + self.annulus_area)
        return p1, total - p1

    def max_stable_timestep(self, ram_mass: float) -> float:
        """Largest physics step [s] the explicit coupled scheme is allowed.

        Args:
          ram_mass: moving mass of piston and rod [kg] (from the MJCF model).

        The stiffest mode is the oil column with the piston at the cap end
        (smallest cap volume, the line volume alone) or the spool, whichever
        is faster; the step must keep ``omega_max * dt <= STABILITY_LIMIT``.
        """
        return STABILITY_LIMIT / self.fastest_mode(ram_mass)

    def fastest_mode(self, ram_mass: float) -> float:
        """Highest natural frequency [rad/s] of the servo loop over the stroke.

        Args:
          ram_mass: moving mass of piston and rod [kg].
        """
        v1 = self.line_volume
        v2 = self.annulus_area * self.stroke + self.line_volume
        oil = math.sqrt(
            self.bulk_modulus
            * (self.piston_area**2 / v1 + self.annulus_area**2 / v2)
            / ram_mass
        )
        return max(oil, self.spool_natural_frequency)


CylinderParameters = RamParameters
"""The public name: parameters of one servovalve-controlled cylinder (Table 1 by default)."""

# omega_max * dt allowed; see RamParameters.max_stable_timestep. Measured on the
# sine task at Table 1 values: 1 ms (omega_max dt = 1.5) and 1.25 ms are clean,
# 2 ms leaves a visible ripple, 2.5 ms diverges.
STABILITY_LIMIT = 2.0


def pack(parameters: Sequence[RamParameters], n_rigs: int) -> np.ndarray:
    """Stack per-ram parameters for every rig.

    Args:
      parameters: one ``RamParameters`` per ram, length N.
      n_rigs: number of rigs B sharing them.

    Returns:
      Array ``(B, N, N_PACKED)`` for the compiled kernel.
    """
    row = np.stack([p.packed() for p in parameters])
    return np.array(np.broadcast_to(row, (n_rigs,) + row.shape))  # a writable copy
