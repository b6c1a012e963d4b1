"""An independent reference of the paper's coupled rig: one ODE, integrated by scipy at tight tolerances.

Written from the paper's equations (Karpenko, Sepehri, Anderson 2007, Eqs. 1a-1g, 2-3 and 10, Table 1),
not from hydromj's code: it imports nothing of hydromj. The two rams face each other (ram 2 mounted
mirrored), each a rigid mass on its own stroke coordinate y_i in [0, L] driven by its cylinder, its viscous
damping and the object's spring; the valve, chambers and P loop are those of Eqs. 1c-1g. The P loop is
either continuous (u = K_p (y_ref - y) at every instant) or digital: sampled every ``control_period``
seconds and held, so the reference is then integrated interval by interval with the command constant.

State: (y1, y2, v1, v2, P1_1, P2_1, xv_1, vv_1, P1_2, P2_2, xv_2, vv_2).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp


@dataclasses.dataclass(frozen=True)
class PaperRig:
    """Table 1 of the paper and its Sec. 4.1 object, typed in (not read from hydromj)."""

    supply_pressure: float = 6.9e6  # Pa
    return_pressure: float = 0.0
    piston_area: float = 1.14e-3  # m^2
    annulus_area: float = 6.33e-4
    stroke: float = 0.61  # m
    line_volume: float = 4.15e-5  # m^3
    discharge_coefficient: float = 0.6
    orifice_area_gradient: float = 0.02075  # m
    spool_gain: float = 4.06e-5  # m/V
    spool_gain_ratio: tuple[float, float] = (1.0, 1.0)  # each ram's spool gain / spool_gain
    spool_natural_frequency: float = 2 * math.pi * 150.0  # rad/s
    spool_damping_ratio: float = 0.5
    fluid_density: float = 847.0  # kg/m^3
    bulk_modulus: float = 689e6  # Pa
    proportional_gain: float = 250.0  # V/m
    max_command: float = 10.0  # V (the servo amplifier's limit)
    mass: float = 10.0  # kg
    damping: float = 350.0  # N s/m
    spring_k: float = 3000.0  # N/m
    spring_free_length: float = 0.12  # m
    base_distance: float = 0.60  # m between the two rams' bases (x2 = D - y2)
    internal_leakage: float = 0.0  # m^3/(s Pa): laminar leakage across the piston, C_i (P1 - P2)


def _ssqrt(z: float) -> float:
    return math.copysign(math.sqrt(abs(z)), z)


def _rhs(rig: PaperRig, x: np.ndarray, u: tuple[float, float]) -> np.ndarray:
    c = rig.discharge_coefficient * rig.orifice_area_gradient * math.sqrt(2.0 / rig.fluid_density)
    ps, pr, a1, a2 = rig.supply_pressure, rig.return_pressure, rig.piston_area, rig.annulus_area
    wv, zv = rig.spool_natural_frequency, rig.spool_damping_ratio
    # The object: tension F = k (x2 - x1 - l) pulls each rod end along its own extension (Eq. 10).
    tension = rig.spring_k * (rig.base_distance - x[0] - x[1] - rig.spring_free_length)
    out = np.empty(12)
    for i in range(2):
        y, v = x[i], x[2 + i]
        p1, p2, xv, vv = x[4 + 4 * i : 8 + 4 * i]
        if xv >= 0.0:
            q1, q2 = c * xv * _ssqrt(ps - p1), c * xv * _ssqrt(p2 - pr)
        else:
            q1, q2 = c * xv * _ssqrt(p1 - pr), c * xv * _ssqrt(ps - p2)
        leak = rig.internal_leakage * (p1 - p2)
        out[i] = v
        out[2 + i] = (a1 * p1 - a2 * p2 - rig.damping * v + tension) / rig.mass
        out[4 + 4 * i] = rig.bulk_modulus / (a1 * y + rig.line_volume) * (q1 - a1 * v - leak)
        out[5 + 4 * i] = rig.bulk_modulus / (a2 * (rig.stroke - y) + rig.line_volume) * (a2 * v - q2 + leak)
        out[6 + 4 * i] = vv
        out[7 + 4 * i] = wv * wv * (rig.spool_gain * rig.spool_gain_ratio[i] * u[i] - xv) - 2.0 * zv * wv * vv
    return out


def _command(rig: PaperRig, reference: float, y: float) -> float:
    u = rig.proportional_gain * (reference - y)
    return min(max(u, -rig.max_command), rig.max_command)


def initial_state(rig: PaperRig, y0: tuple[float, float]) -> np.ndarray:
    """At rest at strokes ``y0`` with the spools closed, each cylinder balancing the object's force.

    P1 + P2 = Ps + Pr and A1 P1 - A2 P2 = -F_spring (the cylinder holds the object's pull).
    """
    tension = rig.spring_k * (rig.base_distance - y0[0] - y0[1] - rig.spring_free_length)
    a1, a2, s = rig.piston_area, rig.annulus_area, rig.supply_pressure + rig.return_pressure
    p1 = (a2 * s - tension) / (a1 + a2)
    x = np.zeros(12)
    x[0], x[1] = y0
    for i in range(2):
        x[4 + 4 * i], x[5 + 4 * i] = p1, s - p1
    return x


_ATOL = np.array([1e-13] * 4 + [1e-5, 1e-5, 1e-14, 1e-11] * 2)


def simulate(
    rig: PaperRig,
    references: Callable[[float], tuple[float, float]],
    y0: tuple[float, float],
    times: np.ndarray,
    *,
    control_period: float = 0.0,
    rtol: float = 1e-10,
) -> np.ndarray:
    """The state ``(len(times), 12)`` at ``times`` [s] (increasing, from 0) under stroke ``references(t)`` [m].

    ``control_period`` 0: the P loop acts continuously; > 0: it samples y and the reference at
    t = j T and holds its command until the next sample.
    """
    x0 = initial_state(rig, y0)
    t_end = float(times[-1])
    if control_period == 0.0:

        def f(t: float, x: np.ndarray) -> np.ndarray:
            r = references(t)
            return _rhs(rig, x, (_command(rig, r[0], x[0]), _command(rig, r[1], x[1])))

        sol = solve_ivp(f, (0.0, t_end), x0, method="DOP853", t_eval=times, rtol=rtol, atol=_ATOL)
        return np.asarray(sol.y.T)
    out = np.empty((len(times), 12))
    x = x0
    for j in range(math.ceil(t_end / control_period - 1e-9)):
        start, stop = j * control_period, min((j + 1) * control_period, t_end)
        inside = (times >= start - 1e-12) & (times < stop - 1e-12)
        r = references(start)
        u = (_command(rig, r[0], x[0]), _command(rig, r[1], x[1]))
        sol = solve_ivp(
            lambda t, z: _rhs(rig, z, u),
            (start, stop),
            x,
            method="DOP853",
            t_eval=np.clip(np.r_[times[inside], stop], start, stop),
            rtol=rtol,
            atol=_ATOL,
        )
        out[inside] = sol.y.T[:-1]
        x = sol.y[:, -1]
    out[times >= t_end - 1e-12] = x
    return out
