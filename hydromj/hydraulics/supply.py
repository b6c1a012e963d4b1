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

import numba
import numpy as np

from hydromj.hydraulics.layout import column

# The parameters live with the other dataclasses (no numba behind them: the config reads them);
# re-exported here, where the model is.
from hydromj.hydraulics.parameters import MAX_PUMP_FLOW as MAX_PUMP_FLOW
from hydromj.hydraulics.parameters import SUPPLY_FIELDS as SUPPLY_FIELDS
from hydromj.hydraulics.parameters import SupplyParameters as SupplyParameters

# Columns of the packed supply row, each named by its field (a field renamed or dropped stops this import).
QMAX = column("pump_flow", SUPPLY_FIELDS)
BAND = column("compensator_band", SUPPLY_FIELDS)
PRELIEF = column("relief_pressure", SUPPLY_FIELDS)
OVERRIDE = column("relief_override", SUPPLY_FIELDS)
VLINE = column("line_volume", SUPPLY_FIELDS)
BETA = column("bulk_modulus", SUPPLY_FIELDS)
V0 = column("accumulator_volume", SUPPLY_FIELDS)
P0 = column("accumulator_precharge", SUPPLY_FIELDS)
NGAS = column("gas_polytropic", SUPPLY_FIELDS)
PATM = column("atmospheric_pressure", SUPPLY_FIELDS)
N_SUPPLY = len(SUPPLY_FIELDS)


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
