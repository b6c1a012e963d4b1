"""Servovalve and cylinder parameters of one hydraulic ram, and of a rig's power unit, in SI units.

Rigid-body quantities (piston + rod mass, viscous damping) live in
``assets/rig.xml``; MuJoCo has no fluid model, so everything about the oil,
the valve and the chambers lives here.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from hydromj.errors import ConfigError

# The packed row's layout (the valve block, then the cylinder's own; hydraulics/layout.py) is re-exported
# here, beside the dataclass whose fields it packs.
from hydromj.hydraulics.layout import CYLINDER_FIELDS as CYLINDER_FIELDS
from hydromj.hydraulics.layout import N_PACKED as N_PACKED
from hydromj.hydraulics.layout import PACKED_FIELDS as PACKED_FIELDS
from hydromj.hydraulics.layout import VALVE_FIELDS as VALVE_FIELDS

# Each option of the extended model at the value that leaves the paper's model unchanged.
PAPER_VALUES: dict[str, float] = {
    "laminar_pressure": 0.0,
    "spool_overlap": 0.0,
    "null_bias": 0.0,
    "spool_limit": math.inf,
    "internal_leakage": 0.0,
    "external_leakage": 0.0,
    "entrained_air": 0.0,
    "hose_bulk_modulus": math.inf,
    "cavitation_pressure": -math.inf,
}
"""Valve and chamber options; any other value switches a cylinder to the extended model (``servo.rk4_full_step``)."""


@dataclasses.dataclass(frozen=True)
class CylinderParameters:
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

    # ----------------------------------------------------- beyond the paper
    laminar_pressure: float = 0.0
    """p_t [Pa]: below this pressure drop an open orifice turns laminar, Q = c x dp / (dp^2 + p_t^2)^(1/4)
    (smooth, linear at small dp, the square root above; Chrono's hydraulic actuator uses ~2 bar). 0: the
    paper's square root everywhere, whose stiffness is unbounded at dp -> 0. With p_t > 0 the chamber
    states are sub-stepped so the linear region stays resolved (``hydraulic_substeps``)."""
    spool_overlap: float = 0.0
    """x_o [m]: each metering edge opens only past |x_v| > x_o (overlap: a dead band); negative: underlap,
    every edge already open by |x_o| at null (leakage through a centred valve). 0: critically centred."""
    null_bias: float = 0.0
    """u_0 [V]: valve null shift, as a command offset on the spool (x_v rests at k_v u_0 for u = 0)."""
    spool_limit: float = math.inf
    """x_max [m]: the spool's travel stops at |x_v| = x_max (its velocity is stopped there); inf: no stop
    (at zeta = 0.5 a saturated command overshoots k_v u_max by 16 %)."""
    internal_leakage: float = 0.0
    """C_i [m^3/(s Pa)]: leakage past the piston seal, Q = C_i (P_1 - P_2) from cap to rod side."""
    external_leakage: float = 0.0
    """C_e [m^3/(s Pa)]: leakage past the rod seal and fittings, each chamber to drain, Q = C_e (P - P_r)."""
    entrained_air: float = 0.0
    """x_a [-]: free air volume fraction at atmospheric pressure; the oil's effective bulk modulus falls at
    low pressure, 1/beta_e = 1/beta + (x_a / (n p)) (p_atm / p)^(1/n) with p absolute (isentropic air)."""
    air_polytropic: float = 1.4
    """n [-]: polytropic exponent of the entrained air (1.4: fast, adiabatic; 1: slow, isothermal)."""
    atmospheric_pressure: float = 1.013e5
    """p_atm [Pa]: absolute pressure of gauge zero (the chamber pressures are gauge)."""
    hose_bulk_modulus: float = math.inf
    """beta_h [Pa]: the lines' and hoses' wall compliance, in series with the oil (rubber hoses: a few
    hundred MPa); inf: rigid lines."""
    cavitation_pressure: float = -math.inf
    """p_c [Pa gauge]: the chambers cannot fall below this (oil cavitates near -0.09 MPa gauge, i.e. about
    10 kPa absolute); each clip is counted (``pressure_clips``). -inf: unbounded, as in the paper."""
    coulomb_friction: float = 0.0
    """F_c [N]: seal friction while sliding. Applied by MuJoCo's constraint solver as the friction loss of
    the cylinder's joint or tendon (stable at any step), at a level that follows the Stribeck curve."""
    static_friction: float = 0.0
    """F_s [N]: breakaway friction (>= F_c; 0: equal to F_c). The friction level is
    F_c + (F_s - F_c) exp(-(v / v_s)^2) at the cylinder's current velocity v."""
    stribeck_velocity: float = 0.01
    """v_s [m/s]: the Stribeck velocity of the friction curve."""
    viscous_friction: float = 0.0
    """b_s [N s/m]: viscous seal friction, added to the damping of the cylinder's joint or tendon."""
    control_period: float = 0.0
    """T_c [s]: the P loop's sample-and-hold period (a whole number of physics steps); 0: every step."""
    dac_resolution: float = 0.0
    """[V]: quantisation of the valve command by the controller's DAC (e.g. 20 V / 4096 for 12 bits); 0: exact."""

    def validate(self, prefix: str = "hydraulics") -> None:
        """Raise :class:`~hydromj.errors.ConfigError` naming the first non-physical value."""
        positive = [f for f in _TABLE_1 if f != "return_pressure"]
        positive += ["air_polytropic", "atmospheric_pressure", "stribeck_velocity"]
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                key = "control.kp" if name == "proportional_gain" else f"{prefix}.{name}"
                raise ConfigError(f"{key}={value!r}: must be a finite number > 0")
        if self.supply_pressure > MAX_PRESSURE:
            raise ConfigError(
                f"{prefix}.supply_pressure={self.supply_pressure!r}: must be at most {MAX_PRESSURE:g} Pa "
                f"(no hydraulic component is rated for more)"
            )
        if self.discharge_coefficient > 1.0:
            raise ConfigError(
                f"{prefix}.discharge_coefficient={self.discharge_coefficient!r}: must be in (0, 1] "
                f"(an orifice passes at most its ideal flow)"
            )
        if not (0 <= self.return_pressure < self.supply_pressure):
            raise ConfigError(
                f"{prefix}.return_pressure={self.return_pressure!r}: must be in "
                f"[0, {prefix}.supply_pressure={self.supply_pressure!r})"
            )
        for name in (
            "laminar_pressure",
            "internal_leakage",
            "external_leakage",
            "entrained_air",
            "coulomb_friction",
            "static_friction",
            "viscous_friction",
            "control_period",
            "dac_resolution",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{prefix}.{name}={value!r}: must be a finite number >= 0")
        for name in ("spool_limit", "hose_bulk_modulus"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{prefix}.{name}={getattr(self, name)!r}: must be > 0 (inf: none)")
        if not math.isfinite(self.spool_overlap) or abs(self.spool_overlap) >= self.spool_gain * self.max_command:
            raise ConfigError(
                f"{prefix}.spool_overlap={self.spool_overlap!r}: must be finite and smaller than the full "
                f"opening spool_gain * max_command = {self.spool_gain * self.max_command:g} m"
            )
        if not (math.isfinite(self.null_bias) and abs(self.null_bias) < self.max_command):
            raise ConfigError(f"{prefix}.null_bias={self.null_bias!r}: must be a finite voltage below max_command")
        if not self.cavitation_pressure < self.return_pressure:
            raise ConfigError(
                f"{prefix}.cavitation_pressure={self.cavitation_pressure!r}: must be below the return "
                f"pressure ({self.return_pressure:g} Pa; -inf: no floor)"
            )
        if self.cavitation_pressure != -math.inf and self.cavitation_pressure <= -self.atmospheric_pressure:
            raise ConfigError(
                f"{prefix}.cavitation_pressure={self.cavitation_pressure!r}: must be above absolute zero "
                f"(-atmospheric_pressure = {-self.atmospheric_pressure:g} Pa gauge)"
            )
        if self.static_friction and self.static_friction < self.coulomb_friction:
            raise ConfigError(
                f"{prefix}.static_friction={self.static_friction!r}: must be >= coulomb_friction "
                f"({self.coulomb_friction:g} N), or 0"
            )

    @property
    def extended(self) -> bool:
        """Whether any valve or chamber option differs from the paper's model."""
        return any(getattr(self, name) != value for name, value in PAPER_VALUES.items())

    @property
    def has_friction(self) -> bool:
        """Whether the seal has Coulomb or static friction."""
        return self.coulomb_friction > 0 or self.static_friction > 0

    def hydraulic_substeps(self, timestep: float) -> int:
        """Chamber sub-steps per physics step of ``timestep`` [s] that keep the laminar region stable.

        Near zero pressure drop a fully open orifice into the smallest chamber
        (the line volume) decays at rate beta c x_max / (V sqrt(p_t)); RK4 is
        kept at rate x step <= 1.5 (its stable bound is 2.8).
        """
        if self.laminar_pressure <= 0:
            return 1
        c = self.discharge_coefficient * self.orifice_area_gradient * math.sqrt(2.0 / self.fluid_density)
        opening = min(self.spool_limit, 1.2 * self.spool_gain * (self.max_command + abs(self.null_bias))) + abs(
            self.spool_overlap
        )
        rate = self.bulk_modulus * c * opening / (self.line_volume * math.sqrt(self.laminar_pressure))
        return max(1, math.ceil(rate * timestep / 1.5))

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

        The step must keep ``rate * dt <= STABILITY_LIMIT`` for the fastest of
        the modes of :meth:`stiff_modes`.
        """
        return STABILITY_LIMIT / self.fastest_mode(ram_mass)

    def fastest_mode(self, ram_mass: float) -> float:
        """Highest rate [rad/s or 1/s] among :meth:`stiff_modes`.

        Args:
          ram_mass: moving mass of piston and rod [kg].
        """
        return max(self.stiff_modes(ram_mass).values())

    def stiff_modes(self, ram_mass: float) -> dict[str, float]:
        """The fast modes the explicit step must resolve, ``{name: rate}`` (see :data:`MODE_FIELDS`).

        * ``oil column``: the hydraulic spring of both chambers on the moving
          mass with the piston at the cap end (the smallest cap volume, the
          line volume alone), sqrt(beta (A_1^2 / V_1 + A_2^2 / V_2) / m) [rad/s];
        * ``spool``: its natural frequency, or for an overdamped spool
          (zeta > 1) its fast real pole omega_v (zeta + sqrt(zeta^2 - 1)) [rad/s];
        * ``position loop``: the P loop's velocity gain through a fully
          pressurised orifice into the smaller area,
          K_p k_v C_v w sqrt(2 P_s / rho) / A_2 [1/s] (a stroke error is closed
          at this rate; its discrete loop is unstable past the limit, and a
          saturated command then overshoots each step);
        * ``leakage``: the pressure relaxation through the seals,
          beta (C_i + C_e) / V_line [1/s].

        Args:
          ram_mass: moving mass of piston and rod [kg].

        The chamber volumes are the kernel's own law, ``servo.chamber_volumes``, run here as the Python
        function numba compiles (the same operations: nothing is compiled for a config check).
        """
        from hydromj.hydraulics.servo import chamber_volumes  # not at the top: numba only once asked

        v1, v2 = chamber_volumes.py_func(self.packed(), 0.0)  # the piston at the cap end
        zeta, omega_v = self.spool_damping_ratio, self.spool_natural_frequency
        flow_gain = (
            self.discharge_coefficient
            * self.orifice_area_gradient
            * math.sqrt(2.0 * self.supply_pressure / self.fluid_density)
        )
        return {
            "oil column": math.sqrt(
                self.bulk_modulus * (self.piston_area**2 / v1 + self.annulus_area**2 / v2) / ram_mass
            ),
            "spool": omega_v * (zeta + math.sqrt(zeta * zeta - 1.0)) if zeta > 1.0 else omega_v,
            "position loop": self.proportional_gain * self.spool_gain * flow_gain / self.annulus_area,
            "leakage": self.bulk_modulus * (self.internal_leakage + self.external_leakage) / self.line_volume,
        }


_FIELDS = tuple(f.name for f in dataclasses.fields(CylinderParameters))
_TABLE_1 = _FIELDS[: _FIELDS.index("laminar_pressure")]
"""Table 1's parameters (with K_p and the command limit), in the dataclass's order: each > 0 but P_r."""


def check_packed_layout(packed: Sequence[str], fields: Sequence[str]) -> None:
    """Raise ``ImportError`` naming the first field that the packed row's columns ``packed`` drop, repeat or
    invent against the dataclass's ``fields`` (run on ``PACKED_FIELDS`` as this module is imported).
    """
    for name in fields:
        if (count := list(packed).count(name)) != 1:
            raise ImportError(
                f"CylinderParameters.{name} is {count} columns of PACKED_FIELDS: each field is one "
                f"(hydromj/hydraulics/layout.py)"
            )
    for name in packed:
        if name not in fields:
            raise ImportError(f"PACKED_FIELDS column {name!r} is no field of CylinderParameters")


check_packed_layout(PACKED_FIELDS, _FIELDS)

MODE_FIELDS: dict[str, tuple[str, ...]] = {
    "oil column": ("bulk_modulus", "piston_area", "annulus_area", "line_volume", "stroke"),
    "spool": ("spool_natural_frequency", "spool_damping_ratio"),
    "position loop": (
        "proportional_gain",
        "spool_gain",
        "discharge_coefficient",
        "orifice_area_gradient",
        "supply_pressure",
        "fluid_density",
        "annulus_area",
    ),
    "leakage": ("bulk_modulus", "internal_leakage", "external_leakage", "line_volume"),
}
"""The parameters that set each of :meth:`CylinderParameters.stiff_modes` (the oil column also the moving mass)."""


MAX_HYDRAULIC_SUBSTEPS = 1000
"""Most chamber sub-steps per physics step (``CylinderParameters.hydraulic_substeps``): a laminar region so
narrow that it needs more is refused (at 1 ms and Table 1: laminar_pressure >= 11 Pa)."""

MAX_PRESSURE = 1e9
"""Highest supply pressure accepted [Pa] (1000 MPa: ultra-high-pressure pumps reach about 700 MPa)."""

RamParameters = CylinderParameters
"""The paper's name for the same class (its actuators are rams): kept for code that imports it."""

# rate * dt allowed; see CylinderParameters.max_stable_timestep. Measured on the
# sine task at Table 1 values: 1 ms (oil column omega dt = 1.5) and 1.25 ms are
# clean, 2 ms leaves a visible ripple, 2.5 ms diverges. On a 10 kg ram at 1 ms,
# the position loop (25.5 1/s at Table 1) diverged past 64 x the spool gain
# (rate dt 1.6 stable, 3.3 not), an overdamped spool past zeta = 2 (rate dt 3.5).
STABILITY_LIMIT = 2.0


def pack(parameters: Sequence[CylinderParameters], n_rigs: int) -> np.ndarray:
    """Stack per-ram parameters for every rig.

    Args:
      parameters: one ``CylinderParameters`` per ram, length N.
      n_rigs: number of rigs B sharing them.

    Returns:
      Array ``(B, N, N_PACKED)`` for the compiled kernel.
    """
    row = np.stack([p.packed() for p in parameters])
    return np.array(np.broadcast_to(row, (n_rigs,) + row.shape))  # a writable copy


# ----------------------------------------------------------------- power unit
SUPPLY_FIELDS: tuple[str, ...] = (
    "pump_flow",
    "compensator_band",
    "relief_pressure",
    "relief_override",
    "line_volume",
    "bulk_modulus",
    "accumulator_volume",
    "accumulator_precharge",
    "gas_polytropic",
    "atmospheric_pressure",
)


MAX_PUMP_FLOW = 1.0
"""Largest finite pump flow accepted [m^3/s] (60 000 L/min, some fifty times the largest industrial pumps;
a larger one is the ideal supply, ``inf``)."""


@dataclasses.dataclass(frozen=True)
class SupplyParameters:
    """One rig's power unit. Defaults: the paper's ideal supply (infinite pump flow)."""

    pump_flow: float = math.inf
    """Q_max [m^3/s]: the pump's full flow (e.g. 20 L/min = 3.33e-4); inf: ideal supply at constant pressure."""
    compensator_band: float = 0.5e6
    """[Pa]: the pump destrokes from full flow to none over this band below its setting."""
    relief_pressure: float = math.inf
    """[Pa gauge]: the relief valve cracks here; inf: 1.15 x the supply setting."""
    relief_override: float = 0.5e6
    """[Pa]: pressure rise above cracking at which the relief passes the pump's full flow."""
    line_volume: float = 1.0e-3
    """V_line [m^3]: oil between the pump, the accumulator and the valves' P ports."""
    bulk_modulus: float = 1.5e9
    """beta [Pa]: effective bulk modulus of the supply line (oil and hose walls)."""
    accumulator_volume: float = 0.0
    """V_0 [m^3]: the accumulator's gas volume at precharge; 0: no accumulator."""
    accumulator_precharge: float = 0.0
    """p_0 [Pa gauge]: the gas precharge (typically 0.6-0.9 x the working pressure)."""
    gas_polytropic: float = 1.4
    """n [-]: polytropic exponent of the accumulator gas (1.4: fast cycles, adiabatic)."""
    atmospheric_pressure: float = 1.013e5
    """p_atm [Pa]: absolute pressure of gauge zero."""

    @property
    def ideal(self) -> bool:
        """Whether this is the paper's ideal supply (constant pressure, unlimited flow)."""
        return math.isinf(self.pump_flow)

    def validate(self, supply_pressure: float, prefix: str = "supply") -> None:
        """Raise :class:`~hydromj.errors.ConfigError` naming the first non-physical value (``supply_pressure``:
        the pump setting [Pa]).
        """
        if not (0 <= self.pump_flow <= MAX_PUMP_FLOW or self.pump_flow == math.inf):
            raise ConfigError(
                f"{prefix}.pump_flow={self.pump_flow!r}: must be in [0, {MAX_PUMP_FLOW:g}] m^3/s, or inf "
                f"(the ideal supply)"
            )
        for name in (
            "compensator_band",
            "relief_override",
            "line_volume",
            "bulk_modulus",
            "gas_polytropic",
            "atmospheric_pressure",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{prefix}.{name}={value!r}: must be a finite number > 0")
        for name in ("accumulator_volume", "accumulator_precharge"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"{prefix}.{name}={value!r}: must be a finite number >= 0")
        if not self.relief_setting(supply_pressure) > supply_pressure:
            raise ConfigError(
                f"{prefix}.relief_pressure={self.relief_pressure!r}: must be above the supply setting "
                f"hydraulics.supply_pressure={supply_pressure:g} Pa"
            )
        if self.accumulator_volume > 0 and not self.accumulator_precharge < supply_pressure:
            raise ConfigError(
                f"{prefix}.accumulator_precharge={self.accumulator_precharge!r}: must be below the supply "
                f"setting {supply_pressure:g} Pa (the accumulator would hold no oil)"
            )

    def relief_setting(self, supply_pressure: float) -> float:
        """Cracking pressure [Pa] of the relief valve."""
        return 1.15 * supply_pressure if math.isinf(self.relief_pressure) else self.relief_pressure

    def packed(self, supply_pressure: float) -> np.ndarray:
        """The parameters as a float64 row in ``SUPPLY_FIELDS`` order (relief resolved against ``supply_pressure``)."""
        values = dataclasses.asdict(self)
        values["relief_pressure"] = self.relief_setting(supply_pressure)
        return np.array([values[f] for f in SUPPLY_FIELDS], dtype=np.float64)
