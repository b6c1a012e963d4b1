"""Servovalve-controlled ram: pure right-hand side, RK4 step, batched kernel.

State of one ram, ``(P_1, P_2, x_v, v_v)``: cap- and rod-side chamber
pressures [Pa], spool displacement [m] and spool velocity [m/s] (paper
Eqs. 1c-1f). Piston position and velocity belong to MuJoCo; over one physics
step they are held at the values MuJoCo reports, the fluid and spool states are
advanced by RK4, and the force from the *end-of-step* pressures is what MuJoCo
applies during its step (the ordering that is stable at 1 ms, see
``docs/modelling.md``).

All functions are compiled with numba (``nogil``) so that the whole coupled loop
runs without the interpreter; see ``hydromj.hydraulics.cylinder.run_steps``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Indices into a packed parameter row (see parameters.PACKED_FIELDS).
PS, PR, A1, A2, STROKE, VLINE, CV, W, KV, WV, ZV, RHO, BETA, KP, UMAX = range(15)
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
    return _flows(p1, p2, spool, prm[CV] * prm[W] * math.sqrt(2.0 / prm[RHO]), prm[PS], prm[PR])


@_jit
def _flows(p1: float, p2: float, spool: float, flow_gain: float, ps: float, pr: float) -> tuple:
    k = flow_gain * spool
    if spool >= 0.0:
        return k * signed_sqrt(ps - p1), k * signed_sqrt(p2 - pr)
    return k * signed_sqrt(p1 - pr), k * signed_sqrt(ps - p2)


@_jit
def _derivatives(p1, p2, xv, vv, flow_gain, ps, pr, cap_flow, rod_flow, cap_stiffness, rod_stiffness, wv2, damping, drive):
    # Eqs. 1c-1f with everything that is constant over a step precomputed.
    q1, q2 = _flows(p1, p2, xv, flow_gain, ps, pr)
    return (
        cap_stiffness * (q1 - cap_flow),
        rod_stiffness * (rod_flow - q2),
        vv,
        drive - wv2 * xv - damping * vv,
    )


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
    c = _step_constants(y, v, u, prm)
    d = _derivatives(state[P1], state[P2], state[XV], state[VV], *c)
    for i in range(N_STATE):
        out[i] = d[i]


@_jit
def _step_constants(y: float, v: float, u: float, prm: np.ndarray) -> tuple:
    wv = prm[WV]
    return (
        prm[CV] * prm[W] * math.sqrt(2.0 / prm[RHO]),  # orifice flow per (spool * sqrt(Pa))
        prm[PS],
        prm[PR],
        prm[A1] * v,  # flow swept by the piston, cap side
        prm[A2] * v,  # rod side
        prm[BETA] / (prm[A1] * y + prm[VLINE]),  # oil stiffness of the cap chamber
        prm[BETA] / (prm[A2] * (prm[STROKE] - y) + prm[VLINE]),  # rod chamber
        wv * wv,
        2.0 * prm[ZV] * wv,
        prm[KV] * wv * wv * u,
    )


@_jit
def rk4_ram_step(state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, dt: float) -> None:
    """Advance one ram's state in place by ``dt`` [s] with y, v, u held (RK4)."""
    c = _step_constants(y, v, u, prm)
    p1, p2, xv, vv = state[P1], state[P2], state[XV], state[VV]
    h = 0.5 * dt
    a = _derivatives(p1, p2, xv, vv, *c)
    b = _derivatives(p1 + h * a[0], p2 + h * a[1], xv + h * a[2], vv + h * a[3], *c)
    e = _derivatives(p1 + h * b[0], p2 + h * b[1], xv + h * b[2], vv + h * b[3], *c)
    f = _derivatives(p1 + dt * e[0], p2 + dt * e[1], xv + dt * e[2], vv + dt * e[3], *c)
    w = dt / 6.0
    state[P1] = p1 + w * (a[0] + 2.0 * b[0] + 2.0 * e[0] + f[0])
    state[P2] = p2 + w * (a[1] + 2.0 * b[1] + 2.0 * e[1] + f[1])
    state[XV] = xv + w * (a[2] + 2.0 * b[2] + 2.0 * e[2] + f[2])
    state[VV] = vv + w * (a[3] + 2.0 * b[3] + 2.0 * e[3] + f[3])


@_jit
def piston_force(state: np.ndarray, prm: np.ndarray) -> float:
    """Hydraulic force A_1 P_1 - A_2 P_2 [N] along the ram's extension."""
    return prm[A1] * state[P1] - prm[A2] * state[P2]


@_jit
def servo_command(reference: float, y: float, prm: np.ndarray) -> float:
    """P control u = K_p (y_ref - y) [V] (Eq. 1g), saturated at +/- max_command."""
    u = prm[KP] * (reference - y)
    return min(max(u, -prm[UMAX]), prm[UMAX])
