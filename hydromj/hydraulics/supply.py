"""A hydraulic power unit shared by the cylinders of one rig: pump, accumulator, relief valve, line.

The paper's supply is ideal: every valve sees the constant supply pressure P_s
whatever flow the cylinders draw. A real power unit has a pump of finite flow
with a pressure compensator, often a gas accumulator near the valves, a relief
valve, and a supply line whose oil and walls are compliant. The supply
pressure p [Pa gauge] of one rig then obeys

    C(p) dp/dt = Q_pump(p) - Q_relief(p) - sum_i Q_s,i

with

* Q_pump = Q_max min(1, (p_set - p) / band) for p < p_set, else 0: a
  pressure-compensated pump, full flow up to ``p_set - band``, destroking
  linearly to no flow at its setting p_set (= ``hydraulics.supply_pressure``);
* Q_relief = Q_max (p - p_relief) / override for p > p_relief: the relief
  valve passes the pump's full flow at ``override`` above its cracking pressure;
* Q_s,i: what valve i draws from its P port (``servo.full_flows``), negative
  when a loaded cylinder pushes oil back into the supply;
* C(p) = V_line / beta + V_gas / (n (p + p_atm)) for p above the precharge p_0,
  with the accumulator's gas volume V_gas = V_0 ((p_0 + p_atm) / (p + p_atm))^(1/n)
  (the gas side is isentropic, exponent n; below p_0 the bladder is empty and
  only the line is compliant).

One step is linearly implicit in p (the pump's and relief's slopes are stiff
against a small line volume), explicit in the valves' draw, which is taken
at the end of the cylinders' step.

``pump_flow = inf`` (the default) is the paper's ideal supply; the state is then
not integrated at all.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

from hydromj.errors import ConfigError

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
(QMAX, BAND, PRELIEF, OVERRIDE, VLINE, BETA, V0, P0, NGAS, PATM) = range(len(SUPPLY_FIELDS))
N_SUPPLY = len(SUPPLY_FIELDS)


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


_jit = numba.njit(cache=True, nogil=True, fastmath=False)


@_jit
def pump_flow(p: float, setting: float, prm: np.ndarray) -> tuple:
    """(Q_pump [m^3/s], dQ_pump/dp) of the pressure-compensated pump at ``p`` [Pa]."""
    if p >= setting:
        return 0.0, 0.0
    if p <= setting - prm[BAND]:
        return prm[QMAX], 0.0
    slope = prm[QMAX] / prm[BAND]
    return slope * (setting - p), -slope


@_jit
def relief_flow(p: float, prm: np.ndarray) -> tuple:
    """(Q_relief [m^3/s], dQ_relief/dp) through the relief valve at ``p`` [Pa]."""
    if p <= prm[PRELIEF]:
        return 0.0, 0.0
    slope = prm[QMAX] / prm[OVERRIDE] if prm[QMAX] > 0.0 else 1e-9
    return slope * (p - prm[PRELIEF]), slope


@_jit
def accumulator_gas_volume(p: float, prm: np.ndarray) -> float:
    """Gas volume V_gas [m^3] of the accumulator at oil pressure ``p`` [Pa gauge] (V_0 at or below precharge)."""
    if prm[V0] <= 0.0 or p <= prm[P0]:
        return prm[V0]
    return prm[V0] * ((prm[P0] + prm[PATM]) / (p + prm[PATM])) ** (1.0 / prm[NGAS])


@_jit
def compliance(p: float, prm: np.ndarray) -> float:
    """C(p) = dV_oil/dp [m^3/Pa] of the supply line and accumulator at ``p`` [Pa]."""
    c = prm[VLINE] / prm[BETA]
    if prm[V0] > 0.0 and p > prm[P0]:
        c += accumulator_gas_volume(p, prm) / (prm[NGAS] * (p + prm[PATM]))
    return c


@_jit
def advance(p: float, demand: float, setting: float, prm: np.ndarray, dt: float) -> float:
    """Supply pressure [Pa] after ``dt`` [s] with the valves drawing ``demand`` [m^3/s] (linearly implicit step)."""
    q_pump, d_pump = pump_flow(p, setting, prm)
    q_relief, d_relief = relief_flow(p, prm)
    rate = q_pump - q_relief - demand
    return p + dt * rate / (compliance(p, prm) - dt * (d_pump - d_relief))
