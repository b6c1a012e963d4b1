"""Servovalve-controlled ram: pure right-hand side, RK4 step, batched kernel.

State of one ram, ``(P_1, P_2, x_v, v_v)``: cap- and rod-side chamber
pressures [Pa], spool displacement [m] and spool velocity [m/s] (paper
Eqs. 1c-1f). Piston position and velocity belong to MuJoCo; over one physics
step they are held at the values MuJoCo reports, the fluid and spool states are
advanced by RK4, and the force from the *end-of-step* pressures is what MuJoCo
applies during its step (the ordering that is stable at 1 ms, see
``MODELLING.md``).

All functions are compiled with numba (``nogil``) so that the whole coupled loop
runs without the interpreter; see ``hydromj.simulator``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Indices into a packed parameter row (see parameters.PACKED_FIELDS).
PS, PR, A1, A2, STROKE, VLINE, CV, W, KV, WV, ZV, RHO, BETA, KP = range(14)
# Indices into a ram state row.
P1, P2, XV, VV = range(4)
N_STATE = 4

_jit = numba.njit(cache=True, nogil=True, fastmath=False)


@_jit
def signed_sqrt(z: float) -> float:
    """sign(z) sqrt(|z|): reverses an orifice flow instead of making NaN."""
    return math.copysign(math.sqrt(abs(z)), z)


@_jit
def orifice_flows(p1: float, p2: float, spool: float, prm: np.ndarray) -> tuple:
    """Control flows (Q_1, Q_2) [m^3/s] of paper Eqs. 2-3.

    Q_1 flows into the cap chamber, Q_2 out of the rod chamber, for spool >= 0
    (supply to cap, rod to return); for spool < 0 the ports swap and both
    flows change sign.
    """
    k = prm[CV] * prm[W] * spool * math.sqrt(2.0 / prm[RHO])
    if spool >= 0.0:
        q1 = k * signed_sqrt(prm[PS] - p1)
        q2 = k * signed_sqrt(p2 - prm[PR])
    else:
        q1 = k * signed_sqrt(p1 - prm[PR])
        q2 = k * signed_sqrt(prm[PS] - p2)
    return q1, q2


@_jit
def ram_rhs(
    state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, out: np.ndarray
) -> None:
    """Time derivative of one ram's fluid and spool state (Eqs. 1c-1f).

    Args:
      state: ``(4,)`` = (P_1 [Pa], P_2 [Pa], x_v [m], v_v [m/s]).
      y: piston position in the ram's own stroke coordinate [m], 0 = cap end.
      v: piston velocity dy/dt [m/s], positive extending.
      u: servovalve command [V].
      prm: packed parameter row.
      out: ``(4,)`` written with the derivative.
    """
    q1, q2 = orifice_flows(state[P1], state[P2], state[XV], prm)
    v1 = prm[A1] * y + prm[VLINE]
    v2 = prm[A2] * (prm[STROKE] - y) + prm[VLINE]
    out[P1] = prm[BETA] / v1 * (q1 - prm[A1] * v)
    out[P2] = prm[BETA] / v2 * (-q2 + prm[A2] * v)
    wv = prm[WV]
    out[XV] = state[VV]
    out[VV] = -wv * wv * state[XV] - 2.0 * prm[ZV] * wv * state[VV] + prm[KV] * wv * wv * u


@_jit
def rk4_ram_step(
    state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, dt: float, work: np.ndarray
) -> None:
    """Advance one ram's state in place by ``dt`` [s] with y, v, u held.

    Args:
      work: scratch ``(5, 4)`` array.
    """
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    ram_rhs(state, y, v, u, prm, k1)
    for i in range(N_STATE):
        tmp[i] = state[i] + 0.5 * dt * k1[i]
    ram_rhs(tmp, y, v, u, prm, k2)
    for i in range(N_STATE):
        tmp[i] = state[i] + 0.5 * dt * k2[i]
    ram_rhs(tmp, y, v, u, prm, k3)
    for i in range(N_STATE):
        tmp[i] = state[i] + dt * k3[i]
    ram_rhs(tmp, y, v, u, prm, k4)
    for i in range(N_STATE):
        state[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit
def piston_force(state: np.ndarray, prm: np.ndarray) -> float:
    """Hydraulic force A_1 P_1 - A_2 P_2 [N] along the ram's extension."""
    return prm[A1] * state[P1] - prm[A2] * state[P2]


@_jit
def advance_rams(
    states: np.ndarray,
    positions: np.ndarray,
    velocities: np.ndarray,
    references: np.ndarray,
    params: np.ndarray,
    dt: float,
    forces: np.ndarray,
) -> None:
    """Advance every ram of every rig by one step and return its force.

    Args:
      states: ``(B, N, 4)`` fluid/spool states, updated in place.
      positions: ``(B, N)`` own-stroke piston positions y [m].
      velocities: ``(B, N)`` dy/dt [m/s].
      references: ``(B, N)`` own-stroke position references [m].
      params: ``(B, N, 14)`` packed parameters.
      dt: step [s].
      forces: ``(B, N)`` written with A_1 P_1 - A_2 P_2 [N] at the end of the step.
    """
    work = np.empty((5, N_STATE))
    n_rigs, n_rams = positions.shape
    for b in range(n_rigs):
        for r in range(n_rams):
            prm = params[b, r]
            y = positions[b, r]
            u = prm[KP] * (references[b, r] - y)
            rk4_ram_step(states[b, r], y, velocities[b, r], u, prm, dt, work)
            forces[b, r] = piston_force(states[b, r], prm)
