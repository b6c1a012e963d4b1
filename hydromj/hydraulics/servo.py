"""Servovalve-controlled ram: pure right-hand side, RK4 step, batched kernel.

State of one ram, ``(P_1, P_2, x_v, v_v)``: cap- and rod-side chamber
pressures [Pa], spool displacement [m] and spool velocity [m/s] (paper
Eqs. 1c-1f). Piston position and velocity belong to MuJoCo; over one physics
step they are held at the step's midpoint stroke and mean velocity, the fluid
and spool states are advanced by RK4 (the kernel staggers them against MuJoCo's
step: second order, see ``docs/modelling.md``).

All functions are compiled with numba (``nogil``) so that the whole coupled loop
runs without the interpreter; see ``hydromj.hydraulics.cylinder.run_steps``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hydromj.hydraulics.layout import column

# Columns of a packed parameter row, each named by its field (hydromj/hydraulics/layout.py): a column
# renamed or dropped there stops this import, naming it. The valve, oil and controller block:
PS = column("supply_pressure")
PR = column("return_pressure")
CV = column("discharge_coefficient")
W = column("orifice_area_gradient")
KV = column("spool_gain")
WV = column("spool_natural_frequency")
ZV = column("spool_damping_ratio")
RHO = column("fluid_density")
BETA = column("bulk_modulus")
KP = column("proportional_gain")
UMAX = column("max_command")
PT = column("laminar_pressure")
XO = column("spool_overlap")
U0 = column("null_bias")
XMAX = column("spool_limit")
XA = column("entrained_air")
NPOLY = column("air_polytropic")
PATM = column("atmospheric_pressure")
BHOSE = column("hose_bulk_modulus")
PCAV = column("cavitation_pressure")
TC = column("control_period")
DAC = column("dac_resolution")
# The single-rod cylinder's own block:
A1 = column("piston_area")
A2 = column("annulus_area")
STROKE = column("stroke")
VLINE = column("line_volume")
CI = column("internal_leakage")
CE = column("external_leakage")
FC = column("coulomb_friction")
FS = column("static_friction")
VS = column("stribeck_velocity")
BV = column("viscous_friction")

# Indices into a ram state row.
P1, P2, XV, VV = range(4)
N_STATE = 4

_jit = numba.njit(cache=True, nogil=True, fastmath=False)


@_jit
def chamber_volumes(prm: np.ndarray, y: float) -> tuple:
    """Oil volumes (V_1, V_2) [m^3] of the cap and rod chambers at stroke ``y`` [m] (0 = cap end).

    The single-rod cylinder's volume law, V_1 = A_1 y + V-bar and V_2 = A_2 (L - y) + V-bar (paper
    Eqs. 1c-1d), written once: the RK4 steps, the kernel's fault check and the stiff modes
    (``CylinderParameters.stiff_modes``, from Python) all call it. ``prm``: a packed parameter row.
    """
    return prm[A1] * y + prm[VLINE], prm[A2] * (prm[STROKE] - y) + prm[VLINE]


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
def _derivatives(
    p1, p2, xv, vv, flow_gain, ps, pr, cap_flow, rod_flow, cap_stiffness, rod_stiffness, wv2, damping, drive
):
    # Eqs. 1c-1f with everything that is constant over a step precomputed.
    q1, q2 = _flows(p1, p2, xv, flow_gain, ps, pr)
    return (
        cap_stiffness * (q1 - cap_flow),
        rod_stiffness * (rod_flow - q2),
        vv,
        drive - wv2 * xv - damping * vv,
    )


@_jit
def ram_rhs(state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, out: np.ndarray) -> None:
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
def _cylinder_constants(prm: np.ndarray) -> tuple:
    """What a step needs of one cylinder's parameter row, whatever its stroke, velocity and command."""
    wv = prm[WV]
    return (
        prm[CV] * prm[W] * math.sqrt(2.0 / prm[RHO]),  # orifice flow per (spool * sqrt(Pa))
        prm[PS],
        prm[PR],
        wv * wv,
        2.0 * prm[ZV] * wv,
        prm[KV] * wv * wv,  # spool drive per volt
        prm[A1],
        prm[A2],
        prm[BETA],
        prm[U0],
    )


@_jit
def _held(v: float, u: float, v1: float, v2: float, a1, a2, beta, drive_gain, u0) -> tuple:
    """What is constant over a step at velocity v, command u and chamber volumes v1, v2 (at its stroke):
    piston flows, chamber stiffnesses, drive."""
    return (
        a1 * v,  # flow swept by the piston, cap side
        a2 * v,  # rod side
        beta / v1,  # oil stiffness of the cap chamber
        beta / v2,  # rod chamber
        drive_gain * (u + u0),  # u0: null shift (0 in the paper's model)
    )


@_jit
def _step_constants(y: float, v: float, u: float, prm: np.ndarray) -> tuple:
    flow_gain, ps, pr, wv2, damping, drive_gain, a1, a2, beta, u0 = _cylinder_constants(prm)
    v1, v2 = chamber_volumes(prm, y)
    cap_flow, rod_flow, cap_stiffness, rod_stiffness, drive = _held(v, u, v1, v2, a1, a2, beta, drive_gain, u0)
    return flow_gain, ps, pr, cap_flow, rod_flow, cap_stiffness, rod_stiffness, wv2, damping, drive


# Many cylinders stepped together: their states and constants as rows of contiguous arrays (one
# column per cylinder), so the RK4 stages are loops over cylinders that the compiler turns into SIMD
# instructions. One cylinder is the case of one column.
N_CONSTANTS = 10
"""Rows of :func:`ram_constants` (those of ``_cylinder_constants``)."""


@_jit
def ram_constants(params: np.ndarray, rig: np.ndarray, cylinder: np.ndarray) -> np.ndarray:
    """``(10, P)`` the step constants of cylinders ``params[rig[j], cylinder[j]]`` (:func:`rk4_ram_steps`)."""
    out = np.empty((N_CONSTANTS, rig.shape[0]))
    for j in range(rig.shape[0]):
        for i, value in enumerate(_cylinder_constants(params[rig[j], cylinder[j]])):
            out[i, j] = value
    return out


@_jit
def packed_rows(params: np.ndarray, rig: np.ndarray, cylinder: np.ndarray) -> np.ndarray:
    """``(P, N_PACKED)`` the packed rows ``params[rig[j], cylinder[j]]`` of P cylinders, one row each (a copy)."""
    out = np.empty((rig.shape[0], params.shape[2]))
    for j in range(rig.shape[0]):
        out[j] = params[rig[j], cylinder[j]]
    return out


@_jit
def _stage(k: np.ndarray, held: np.ndarray, base: np.ndarray, scale: float, slope: np.ndarray, out: np.ndarray) -> None:
    """``out`` = the derivative (Eqs. 1c-1f) at the states ``base + scale * slope``, column by column."""
    for j in range(base.shape[1]):
        d = _derivatives(
            base[0, j] + scale * slope[0, j],
            base[1, j] + scale * slope[1, j],
            base[2, j] + scale * slope[2, j],
            base[3, j] + scale * slope[3, j],
            k[0, j],
            k[1, j],
            k[2, j],
            held[0, j],
            held[1, j],
            held[2, j],
            held[3, j],
            k[3, j],
            k[4, j],
            held[4, j],
        )
        for i in range(N_STATE):
            out[i, j] = d[i]


@_jit
def rk4_ram_steps(
    k: np.ndarray,
    rows: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    v: np.ndarray,
    u: np.ndarray,
    dt: float,
    work: np.ndarray,
) -> None:
    """Advance the ``(4, P)`` states ``x`` of P cylinders by ``dt`` [s] (RK4), column by column.

    Strokes ``y``, velocities ``v`` and commands ``u`` ``(P,)`` are held over the step; ``k``: the
    cylinders' :func:`ram_constants`; ``rows``: their :func:`packed_rows` (the chamber volumes'
    geometry); ``work``: ``(21, P)`` scratch.
    """
    held, a, b, e, f = work[0:5], work[5:9], work[9:13], work[13:17], work[17:21]
    for j in range(x.shape[1]):
        v1, v2 = chamber_volumes(rows[j], y[j])
        c = _held(v[j], u[j], v1, v2, k[6, j], k[7, j], k[8, j], k[5, j], k[9, j])
        for i in range(5):
            held[i, j] = c[i]
    h = 0.5 * dt
    _stage(k, held, x, 0.0, x, a)
    _stage(k, held, x, h, a, b)
    _stage(k, held, x, h, b, e)
    _stage(k, held, x, dt, e, f)
    w = dt / 6.0
    for i in range(N_STATE):
        for j in range(x.shape[1]):
            x[i, j] = x[i, j] + w * (a[i, j] + 2.0 * b[i, j] + 2.0 * e[i, j] + f[i, j])


@_jit
def rk4_ram_step(state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, dt: float) -> None:
    """Advance one ram's state in place by ``dt`` [s] with y, v, u held (RK4): :func:`rk4_ram_steps` of one column."""
    params = prm.reshape((1, 1, prm.shape[0]))
    index = np.zeros(1, dtype=np.int64)
    x = np.empty((N_STATE, 1))
    x[:, 0] = state
    rk4_ram_steps(
        ram_constants(params, index, index),
        params[0],
        x,
        np.full(1, y),
        np.full(1, v),
        np.full(1, u),
        dt,
        np.empty((21, 1)),
    )
    state[:] = x[:, 0]


# ------------------------------------------------------------ beyond the paper
@_jit
def orifice_law(dp: float, laminar_pressure: float) -> float:
    """Flow per unit (c x) through a metering edge at pressure drop ``dp`` [Pa].

    The square root of Eqs. 2-3 (signed), or with a laminar region below
    p_t: dp / (dp^2 + p_t^2)^(1/4), linear at small dp and -> sqrt(|dp|) above.
    """
    if laminar_pressure > 0.0:
        return dp / (dp * dp + laminar_pressure * laminar_pressure) ** 0.25
    return signed_sqrt(dp)


@_jit
def chamber_stiffness(p: float, volume: float, prm: np.ndarray) -> float:
    """beta_e / V [Pa/m^3] of a chamber at gauge pressure ``p`` [Pa]: oil, hose walls and entrained air in series."""
    compliance = 1.0 / prm[BETA] + 1.0 / prm[BHOSE]
    if prm[XA] > 0.0:
        absolute = max(p + prm[PATM], 1e-3 * prm[PATM])
        n = prm[NPOLY]
        compliance += prm[XA] / (n * absolute) * (prm[PATM] / absolute) ** (1.0 / n)
    return 1.0 / (compliance * volume)


@_jit
def full_flows(p1: float, p2: float, xv: float, prm: np.ndarray, ps: float) -> tuple:
    """(Q_1 into the cap, Q_2 out of the rod, Q_s from the supply) [m^3/s] through four metering edges.

    Edge P->A and B->T open by max(x_v - x_o, 0), A->T and P->B by
    max(-x_v - x_o, 0): overlap x_o > 0 is a dead band, underlap x_o < 0 opens
    every edge at null. With x_o = 0 and the square root law these are Eqs. 2-3.
    """
    c = prm[CV] * prm[W] * math.sqrt(2.0 / prm[RHO])
    pr, pt, xo = prm[PR], prm[PT], prm[XO]
    forward = max(xv - xo, 0.0)
    backward = max(-xv - xo, 0.0)
    supply_a = c * forward * orifice_law(ps - p1, pt)
    supply_b = c * backward * orifice_law(ps - p2, pt)
    q1 = supply_a - c * backward * orifice_law(p1 - pr, pt)
    q2 = c * forward * orifice_law(p2 - pr, pt) - supply_b
    return q1, q2, supply_a + supply_b


@_jit
def full_rhs(p1, p2, xv, vv, y, v, u, prm, ps) -> tuple:
    """Time derivative of (P_1, P_2, x_v, v_v) in the extended model (docs/hydraulics.md)."""
    q1, q2, _ = full_flows(p1, p2, xv, prm, ps)
    leak_in = prm[CI] * (p1 - p2)
    v1, v2 = chamber_volumes(prm, y)
    k1 = chamber_stiffness(p1, v1, prm)
    k2 = chamber_stiffness(p2, v2, prm)
    wv = prm[WV]
    return (
        k1 * (q1 - prm[A1] * v - leak_in - prm[CE] * (p1 - prm[PR])),
        k2 * (prm[A2] * v - q2 + leak_in - prm[CE] * (p2 - prm[PR])),
        vv,
        prm[KV] * wv * wv * (u + prm[U0]) - wv * wv * xv - 2.0 * prm[ZV] * wv * vv,
    )


@_jit
def rk4_full_step(
    state: np.ndarray, y: float, v: float, u: float, prm: np.ndarray, dt: float, ps: float, substeps: int
) -> tuple:
    """Advance one cylinder's state by ``dt`` [s] in the extended model, in ``substeps`` RK4 steps.

    Then the spool stops at +/- spool_limit and the chambers at the cavitation
    floor. Returns (number of chambers clipped, supply flow at the end [m^3/s]).
    """
    h = dt / substeps
    p1, p2, xv, vv = state[P1], state[P2], state[XV], state[VV]
    for _ in range(substeps):
        a = full_rhs(p1, p2, xv, vv, y, v, u, prm, ps)
        b = full_rhs(
            p1 + 0.5 * h * a[0], p2 + 0.5 * h * a[1], xv + 0.5 * h * a[2], vv + 0.5 * h * a[3], y, v, u, prm, ps
        )
        e = full_rhs(
            p1 + 0.5 * h * b[0], p2 + 0.5 * h * b[1], xv + 0.5 * h * b[2], vv + 0.5 * h * b[3], y, v, u, prm, ps
        )
        f = full_rhs(p1 + h * e[0], p2 + h * e[1], xv + h * e[2], vv + h * e[3], y, v, u, prm, ps)
        w = h / 6.0
        p1 += w * (a[0] + 2.0 * b[0] + 2.0 * e[0] + f[0])
        p2 += w * (a[1] + 2.0 * b[1] + 2.0 * e[1] + f[1])
        xv += w * (a[2] + 2.0 * b[2] + 2.0 * e[2] + f[2])
        vv += w * (a[3] + 2.0 * b[3] + 2.0 * e[3] + f[3])
        if abs(xv) > prm[XMAX]:
            xv = math.copysign(prm[XMAX], xv)
            vv = 0.0
    clips = 0
    if p1 < prm[PCAV]:
        p1 = prm[PCAV]
        clips += 1
    if p2 < prm[PCAV]:
        p2 = prm[PCAV]
        clips += 1
    state[P1], state[P2], state[XV], state[VV] = p1, p2, xv, vv
    return clips, full_flows(p1, p2, xv, prm, ps)[2]


@_jit
def friction_level(v: float, prm: np.ndarray) -> float:
    """Seal friction force magnitude [N] at velocity ``v``: F_c + (F_s - F_c) exp(-(v / v_s)^2)."""
    fs = prm[FS] if prm[FS] > 0.0 else prm[FC]
    return prm[FC] + (fs - prm[FC]) * math.exp(-((v / prm[VS]) ** 2))


@_jit
def quantise(value: float, step: float) -> float:
    """``value`` rounded to a multiple of ``step`` (0: unchanged)."""
    if step > 0.0:
        return math.floor(value / step + 0.5) * step
    return value


@_jit
def piston_force(state: np.ndarray, prm: np.ndarray) -> float:
    """Hydraulic force A_1 P_1 - A_2 P_2 [N] along the ram's extension."""
    return prm[A1] * state[P1] - prm[A2] * state[P2]


@_jit
def servo_command(reference: float, y: float, prm: np.ndarray) -> float:
    """P control u = K_p (y_ref - y) [V] (Eq. 1g), saturated at +/- max_command."""
    u = prm[KP] * (reference - y)
    return min(max(u, -prm[UMAX]), prm[UMAX])
