"""Hydraulic kernel checked against closed-form orifice/force balances.

Every expected value here is derived in this file from Table 1 of Karpenko,
Sepehri and Anderson (2007) and the orifice law, never from an earlier run of
the code under test.

Notation (paper Eqs. 1-3): cap area A1, annulus area A2, supply Ps, return Pr,
orifice coefficient c = Cv w sqrt(2 / rho), so a port with opening |xv| and
pressure drop dp passes Q = c |xv| sqrt(dp).
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import paper_simulator, reset_at

import hydromj
from hydromj.hydraulics import kernel, layout, servo
from hydromj.hydraulics.parameters import CylinderParameters, check_packed_layout

# Paper Table 1, typed in from the paper (not read from the package).
TABLE1 = dict(
    supply_pressure=6.9e6,
    return_pressure=0.0,
    piston_area=1.14e-3,
    annulus_area=6.33e-4,
    stroke=0.61,
    line_volume=4.15e-5,
    discharge_coefficient=0.6,
    orifice_area_gradient=0.02075,
    spool_gain=4.06e-5,
    spool_natural_frequency=2 * math.pi * 150.0,
    spool_damping_ratio=0.5,
    fluid_density=847.0,
    bulk_modulus=689e6,
    proportional_gain=250.0,
)
MASS = 10.0  # kg, Table 1
DAMPING = 350.0  # N s/m, Table 1

P = CylinderParameters(**TABLE1)
A1, A2 = P.piston_area, P.annulus_area
PS, PR = P.supply_pressure, P.return_pressure
C_ORIFICE = P.discharge_coefficient * P.orifice_area_gradient * math.sqrt(2.0 / P.fluid_density)


def ssq(z):
    """z |z|: inverse of the signed square root."""
    return z * abs(z)


def closed_form_steady_state(xv: float, b: float = DAMPING, load: float = 0.0) -> tuple[float, float, float]:
    """Steady piston velocity and chamber pressures for a fixed spool opening.

    Unknowns v, P1, P2; equations (steady chambers, steady rigid body):
      Q1(P1, xv) = A1 v,  Q2(P2, xv) = A2 v,  A1 P1 - A2 P2 = b v - load.
    The two flow equations give P1(v), P2(v) explicitly (inverting the signed
    square root); the force residual is then strictly decreasing in v, so a
    bisection over v finds the unique root.
    """
    k = C_ORIFICE * xv

    def pressures(v):
        if xv >= 0:  # supply -> cap, rod -> return
            p1 = PS - ssq(A1 * v / k)
            p2 = PR + ssq(A2 * v / k)
        else:  # supply -> rod, cap -> return (k < 0)
            p1 = PR + ssq(A1 * v / k)
            p2 = PS - ssq(A2 * v / k)
        return p1, p2

    def residual(v):
        p1, p2 = pressures(v)
        return A1 * p1 - A2 * p2 - b * v + load

    lo, hi = -5.0, 5.0  # m/s, far beyond anything the valve can deliver here
    assert residual(lo) > 0 > residual(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if residual(mid) > 0:
            lo = mid
        else:
            hi = mid
    v = 0.5 * (lo + hi)
    return (v,) + pressures(v)


def steady_velocity(xv, load=0.0, b: float = DAMPING):
    """Same steady state in closed form, vectorised: (A1^3 + A2^3) v^2 / k^2 + b |v| = drive.

    ``load`` [N] acts along the ram's extension. With g = c |xv| the positive
    root of the quadratic, rationalised so that xv = 0 gives 0, is
    |v| = 2 d g / (b g + sqrt(b^2 g^2 + 4 (A1^3 + A2^3) d)), where the drive d
    is A1 Ps - A2 Pr + load extending and A2 Ps - A1 Pr - load retracting.
    """
    xv = np.asarray(xv, dtype=np.float64)
    load = np.asarray(load, dtype=np.float64)
    g = C_ORIFICE * np.abs(xv)
    drive = np.where(xv > 0, A1 * PS - A2 * PR + load, A2 * PS - A1 * PR - load)
    speed = 2 * drive * g / (b * g + np.sqrt((b * g) ** 2 + 4 * (A1**3 + A2**3) * drive))
    return np.sign(xv) * speed


def test_table1_defaults():
    """CylinderParameters() defaults are the paper's Table 1."""
    default = CylinderParameters()
    for name, value in TABLE1.items():
        assert_allclose(getattr(default, name), value, rtol=1e-12, err_msg=name)


def test_closed_form_solver_agrees_with_quadratic():
    """The test's two closed forms (bisection, quadratic) agree with each other."""
    for xv in (2.5e-5, 1e-4, -2.5e-5, -1e-4):
        for load in (0.0, 300.0, -300.0):
            assert_allclose(closed_form_steady_state(xv, load=load)[0], steady_velocity(xv, load), rtol=1e-9)
    assert steady_velocity(0.0) == 0.0


SPOOL_OPENINGS = [2.5e-5, 5e-5, 1e-4, 2e-4, -2.5e-5, -5e-5, -1e-4, -2e-4]


def _integrate_fixed_spool(xv: float, duration: float = 1.2, dt: float = 2e-4):
    """One ram, spool pinned at xv, hand-written rigid body m dv/dt = F - b v.

    The spool is held by commanding u = xv / kv (the spool's own equilibrium)
    and re-pinning (xv, vv) each step. Piston position and velocity are held
    over each RK4 step (as in the package); the rigid body is advanced by
    semi-implicit Euler with implicit damping, which leaves the steady state
    (F = b v, Q1 = A1 v, Q2 = A2 v) exactly unchanged. The approach is first
    order with tau up to ~0.1 s (small openings), so 1.2 s settles it to ~1e-6.
    """
    prm = P.packed()
    p1, p2 = P.balanced_pressures()
    state = np.array([p1, p2, xv, 0.0])
    y = 0.05 if xv > 0 else 0.56  # room to travel ~0.2 m either way
    v = 0.0
    u = xv / P.spool_gain
    history = []
    for _ in range(int(round(duration / dt))):
        state[servo.XV] = xv
        state[servo.VV] = 0.0
        servo.rk4_ram_step(state, y, v, u, prm, dt)
        force = A1 * state[servo.P1] - A2 * state[servo.P2]
        v = (v + dt * force / MASS) / (1.0 + dt * DAMPING / MASS)
        y += dt * v
        history.append(v)
    assert 0.0 < y < P.stroke
    return np.array(history), state


@pytest.mark.parametrize("xv", SPOOL_OPENINGS)
def test_fixed_spool_steady_velocity_matches_closed_form(xv):
    """Kernel + hand-written rigid body reach the closed-form steady state."""
    history, state = _integrate_fixed_spool(xv)
    v_expected, p1_expected, p2_expected = closed_form_steady_state(xv)
    # Settled: the last 50 ms do not move.
    assert_allclose(history[-250:], history[-1], rtol=1e-3)
    assert_allclose(history[-1], v_expected, rtol=1e-5)
    assert np.sign(history[-1]) == np.sign(xv)
    assert_allclose([state[servo.P1], state[servo.P2]], [p1_expected, p2_expected], atol=1e-5 * PS)


def test_extension_and_retraction_speeds_differ_as_closed_form_predicts():
    """Same |xv|: the closed form says extension is FASTER (by ~sqrt(A1/A2)).

    With no load and b -> 0 the steady state gives
    v_ext^2 = k^2 A1 Ps / (A1^3 + A2^3) and v_ret^2 = k^2 A2 Ps / (A1^3 + A2^3),
    so v_ext / |v_ret| = sqrt(A1 / A2) = 1.342 > 1 although A1 > A2 (the
    pressure drops, not the flows, are what the valve fixes). This is also what
    makes the baseline object force compressive on the mirrored rig.
    """
    for mag in (5e-5, 1e-4, 2e-4):
        v_ext_cf = closed_form_steady_state(+mag)[0]
        v_ret_cf = closed_form_steady_state(-mag)[0]
        assert v_ext_cf > -v_ret_cf > 0
        assert_allclose(v_ext_cf / -v_ret_cf, math.sqrt(A1 / A2), rtol=0.05)
        v_ext = _integrate_fixed_spool(+mag)[0][-1]
        v_ret = _integrate_fixed_spool(-mag)[0][-1]
        assert v_ext > -v_ret > 0
        assert_allclose(v_ext / -v_ret, v_ext_cf / -v_ret_cf, rtol=1e-5)


def test_ramp_tracking_in_mujoco_matches_closed_form():
    """Through MuJoCo: constant-velocity references put the spool at a fixed opening.

    A type-1 P loop following a ramp settles at constant error, so the spool
    sits at a constant xv = kv Kp e while the piston moves at the ramp speed.
    The object spring is made negligible (k = 1e-6 N/m) so each ram is
    unloaded. Ram 1 is driven extending and ram 2 retracting (each in its own
    stroke coordinate), at several speeds (one rig per speed). The steady
    velocity MuJoCo reports must be the closed-form v(xv) of the settled xv.
    """
    speeds = np.array([0.03, 0.06, 0.10, 0.14])  # m/s
    n_rigs = len(speeds)
    dt = 1e-3
    sim = paper_simulator(n_rigs, k=1e-6, parameters=[P, P])
    y0 = np.array([0.08, 0.52])  # ram 1 extends from 0.08, ram 2 retracts from 0.52
    # Absolute rod ends of the shipped rig: x1 = y1, x2 = 0.60 - y2.
    reset_at(sim, [y0[0], 0.60 - y0[1]])
    n = 1500
    t = np.arange(n) * dt
    ref = np.empty((n, n_rigs, 2))
    ref[:, :, 0] = y0[0] + speeds[None, :] * t[:, None]
    ref[:, :, 1] = y0[1] - speeds[None, :] * t[:, None]
    _, stroke, _ = sim.step(ref)
    assert (stroke > 0).all() and (stroke < P.stroke).all()
    window = 200
    v_sim = (stroke[-1] - stroke[-1 - window]) / (window * dt)  # (B, 2)
    xv = sim.states[..., servo.XV]
    assert (xv[:, 0] > 0).all() and (xv[:, 1] < 0).all()
    v_cf = np.array([[closed_form_steady_state(x)[0] for x in row] for row in xv])
    assert_allclose(v_sim, v_cf, rtol=1e-5)
    assert_allclose(v_sim[:, 0], speeds, rtol=1e-5)
    assert_allclose(v_sim[:, 1], -speeds, rtol=1e-5)
    # Retracting at the same speed needs the wider opening (slower direction).
    assert (np.abs(xv[:, 1]) > xv[:, 0]).all()


def test_saturated_command_gives_closed_form_full_speed():
    """A reference far away saturates u at max_command: a fixed spool opening.

    xv then settles at kv * u_max (the spool's static gain), and the rams move
    at the closed-form steady velocity of that opening: ram 1 extending from
    near its cap end towards a far target, ram 2 retracting from near its rod
    end. Object spring negligible (k = 1e-6 N/m).
    """
    dt = 1e-3
    sim = paper_simulator(1, k=1e-6, parameters=[P, P])
    y0 = np.array([0.02, 0.59])
    reset_at(sim, [y0[0], 0.60 - y0[1]])
    target = np.array([0.60, 0.01])
    sim.step(np.broadcast_to(target, (500, 1, 2)))
    xv_expected = P.spool_gain * P.max_command
    assert_allclose(sim.states[0, :, servo.XV], [xv_expected, -xv_expected], rtol=1e-6)
    _, s2, _ = sim.step(np.broadcast_to(target, (200, 1, 2)))
    s2 = s2[:, 0, :]
    assert s2[-1, 0] < 0.55 and s2[-1, 1] > 0.05  # still far: saturated all along
    v_sim = (s2[-1] - s2[0]) / (199 * dt)
    v_cf = closed_form_steady_state(xv_expected)[0], closed_form_steady_state(-xv_expected)[0]
    assert_allclose(v_sim, v_cf, rtol=1e-6)


def test_static_balance_does_not_drift():
    """Spool closed, A1 P1 = A2 P2, P1 + P2 = Ps: nothing moves for 2 s."""
    sim = paper_simulator(1, parameters=[P, P])
    x0 = np.array([0.24, 0.36])  # sine references at t = 0 (Eqs. 11-12)
    reset_at(sim, x0)
    p1 = PS * A2 / (A1 + A2)  # A1 P1 = A2 (Ps - P1)
    assert_allclose(sim.states[0, :, servo.P1], p1, rtol=1e-12)
    assert_allclose(sim.states[0, :, servo.P2], PS - p1, rtol=1e-12)
    assert_allclose(sim.states[0, :, servo.XV], 0.0, atol=0)
    y0 = np.array([0.24, 0.60 - 0.36])
    ref = np.broadcast_to(y0, (2000, 1, 2))
    force, stroke, _ = sim.step(ref)
    assert_allclose(stroke[:, 0, :] - y0, 0.0, atol=1e-9)
    assert_allclose(sim.data.qpos[:2], y0, atol=1e-9)
    assert_allclose(force, 0.0, atol=1e-6)
    assert_allclose(sim.states[0, :, servo.P1], p1, rtol=1e-9)


def test_static_balance_with_stretched_object_does_not_drift():
    """Reset with the object stretched: the chambers hold the spring force."""
    k, l = 3000.0, 0.12
    sim = paper_simulator(1, k=k, l=l, parameters=[P, P])
    x0 = np.array([0.20, 0.40])
    tension = k * (x0[1] - x0[0] - l)  # 240 N, pulls both rams towards the object
    reset_at(sim, x0)
    st = sim.states[0]
    cyl = A1 * st[:, servo.P1] - A2 * st[:, servo.P2]
    # Tension pulls each rod end along its own extension direction, so each
    # cylinder must push back with -tension; P1 + P2 = Ps.
    assert_allclose(cyl, -tension, rtol=1e-9)
    assert_allclose(st[:, servo.P1] + st[:, servo.P2], PS, rtol=1e-12)
    y0 = np.array([x0[0], 0.60 - x0[1]])
    force, stroke, _ = sim.step(np.broadcast_to(y0, (2000, 1, 2)))
    assert_allclose(stroke[:, 0, :] - y0, 0.0, atol=1e-9)
    assert_allclose(force, tension, rtol=1e-9)


def test_signed_sqrt():
    assert_allclose(servo.signed_sqrt(9.0), 3.0)
    assert_allclose(servo.signed_sqrt(-4.0), -2.0)
    assert servo.signed_sqrt(0.0) == 0.0


@pytest.mark.parametrize("spool", [1e-4, -1e-4])
def test_orifice_flow_reverses_instead_of_nan(spool):
    """Pressures past Ps or below Pr reverse the port flows (signed sqrt)."""
    prm = P.packed()
    dp = 2.0e5
    expected = C_ORIFICE * abs(spool) * math.sqrt(dp)
    if spool > 0:
        # Normal: supply -> cap (Q1 > 0), rod -> return (Q2 > 0).
        q1n, q2n = servo.orifice_flows(PS - dp, PR + dp, spool, prm)
        assert_allclose([q1n, q2n], [expected, expected], rtol=1e-12)
        # Cap above supply and rod below return: both flows reverse.
        q1, q2 = servo.orifice_flows(PS + dp, PR - dp, spool, prm)
    else:
        # Normal: cap -> return (Q1 < 0), supply -> rod (Q2 < 0).
        q1n, q2n = servo.orifice_flows(PR + dp, PS - dp, spool, prm)
        assert_allclose([q1n, q2n], [-expected, -expected], rtol=1e-12)
        # Cap below return and rod above supply: both flows reverse.
        q1, q2 = servo.orifice_flows(PR - dp, PS + dp, spool, prm)
    assert np.isfinite([q1, q2]).all()
    assert_allclose([q1, q2], [-q1n, -q2n], rtol=1e-12)
    # The chamber derivatives stay finite too.
    out = np.empty(4)
    servo.ram_rhs(np.array([PS + dp, PR - dp, spool, 0.0]), 0.3, 0.0, 0.0, prm, out)
    assert np.isfinite(out).all()


def test_orifice_flow_zero_at_null_and_equal_pressure():
    prm = P.packed()
    assert servo.orifice_flows(3e6, 3e6, 0.0, prm) == (0.0, 0.0)
    q1, q2 = servo.orifice_flows(PS, PR, 1e-4, prm)
    assert_allclose([q1, q2], 0.0, atol=0)


def _baseline(dt: float, seconds: float = 10.0):
    from hydromj import config, runner

    cfg = config.compose(["task=sine", "learn=false", f"task.baseline_s={seconds:g}", f"sim.dt={dt:g}"])
    return runner.run(cfg, progress=False)


@pytest.fixture(scope="module")
def baseline_1ms():
    return _baseline(1e-3)


def test_step_halving_converges(baseline_1ms):
    """Baseline rms force and peak at 1 ms vs 0.5 ms differ by < 0.1 % relative (measured: 1.6e-4)."""
    half = _baseline(5e-4)
    rms_1 = baseline_1ms.phases["baseline"]["rms_force_N"]
    rms_h = half.phases["baseline"]["rms_force_N"]
    assert_allclose(rms_1, rms_h, rtol=1e-3)
    assert_allclose(
        baseline_1ms.phases["baseline"]["peak_abs_force_N"], half.phases["baseline"]["peak_abs_force_N"], rtol=1e-3
    )


def test_baseline_force_matches_paper_and_quasi_static_prediction(baseline_1ms):
    """The P-only object force: sign, size and shape, from the valve closed form.

    Quasi-static reasoning: a ram following a reference of speed |v| lags by
    e = xv(|v|) / (kv Kp), where xv(|v|) inverts the steady state above
    (extension or retraction). Moving right, ram 1 extends and ram 2 retracts;
    F = k (x2 - x1 - l) = k sign(v) (e1 - e2) is then always <= 0 (retraction
    lags more) with a rectified-cosine shape and peak at full reference speed.
    Paper: peak ~ 25 N ("nearly 25 N"), rms 16.9 N over 0-10 s (docs/modelling.md).
    """
    k_obj = 3000.0
    kvkp = P.spool_gain * P.proportional_gain

    def lag(speed, extending):
        drive = (A1 * PS - A2 * PR) if extending else (A2 * PS - A1 * PR)
        k = speed * np.sqrt((A1**3 + A2**3) / (drive - DAMPING * speed))
        return k / C_ORIFICE / kvkp

    w = 2 * np.pi * 0.25
    t = np.arange(0, 10.0, 1e-3)
    v = 0.2 * w * np.cos(w * t)
    s = np.abs(v)
    e1 = np.where(v >= 0, lag(s, True), lag(s, False))
    e2 = np.where(v >= 0, lag(s, False), lag(s, True))
    f_pred = k_obj * np.sign(v) * (e1 - e2)
    assert f_pred.max() <= 0

    trace = baseline_1ms.trace
    f_sim = trace["force"][:, 0, 0]
    assert_allclose(trace["t"], t, atol=1e-9)
    settled = t >= 2.0  # skip the start-up transient (starts at rest at full speed)
    assert f_sim.max() <= 1e-6  # always compressive
    assert_allclose(np.abs(f_sim[settled]).max(), np.abs(f_pred).max(), rtol=0.05)
    assert_allclose(np.sqrt(np.mean(f_sim[settled] ** 2)), np.sqrt(np.mean(f_pred[settled] ** 2)), rtol=0.05)
    # Paper numbers over the whole 0-10 s baseline.
    phase = baseline_1ms.phases["baseline"]
    assert_allclose(phase["rms_force_N"], 16.9, rtol=0.02)
    assert_allclose(phase["peak_abs_force_N"], 24.5, rtol=0.03)


def test_baseline_force_matches_reduced_order_model(baseline_1ms):
    """Whole 10 s force trace vs an independent first-order model of the rig.

    Neglecting the spool (150 Hz), oil compliance (>= 240 Hz) and ram inertia,
    each ram moves at the closed-form steady velocity of its current spool
    opening under its current load: dy/dt = V(kv Kp (y_ref - y), F), with
    F = k (x2 - x1 - l) acting along both rams' extension (tension pulls both
    rod ends inwards), x1 = y1 and x2 = 0.60 - y2. Integrated here by RK4 at
    1 ms from rest at the reference. The neglected dynamics only matter around
    the velocity reversals (cusps of |F|), where they round the cusp by ~2 N.
    """
    k_obj, l_obj, dt = 3000.0, 0.12, 1e-3
    kvkp = P.spool_gain * P.proportional_gain
    w = 2 * np.pi * 0.25

    def ref(t):
        x = 0.2 * np.sin(w * t) + np.array([0.24, 0.36])
        return np.array([x[0], 0.60 - x[1]])

    def force(y):
        return k_obj * ((0.60 - y[1]) - y[0] - l_obj)

    def rhs(t, y):
        return steady_velocity(kvkp * (ref(t) - y), force(y))

    y = ref(0.0)
    f_model = np.empty(10000)
    for n in range(f_model.size):
        t = n * dt
        f_model[n] = force(y)
        k1 = rhs(t, y)
        k2 = rhs(t + dt / 2, y + dt / 2 * k1)
        k3 = rhs(t + dt / 2, y + dt / 2 * k2)
        k4 = rhs(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    f_sim = baseline_1ms.trace["force"][:, 0, 0]
    rms_sim = np.sqrt(np.mean(f_sim**2))
    assert_allclose(rms_sim, np.sqrt(np.mean(f_model**2)), rtol=0.01)
    assert_allclose(np.abs(f_sim).max(), np.abs(f_model).max(), rtol=0.01)
    assert_allclose(f_sim.mean(), f_model.mean(), rtol=0.02)  # cusp rounding shifts the mean most
    diff = f_sim - f_model
    assert np.sqrt(np.mean(diff**2)) < 0.05 * rms_sim
    assert np.abs(diff).max() < 0.12 * np.abs(f_sim).max()


# ------------------------------------------------------- every term of Eqs. 1-3
# The right-hand side written out again here, from the paper's equations, with
# names instead of the kernel's precomputed constants:
#   dP1/dt = beta / (A1 y + V) (Q1 - A1 v)          (cap chamber, Eq. 1c)
#   dP2/dt = beta / (A2 (L - y) + V) (A2 v - Q2)    (rod chamber, Eq. 1d)
#   d2xv/dt2 = kv wv^2 u - wv^2 xv - 2 zeta wv dxv/dt (spool, Eqs. 1e-1f)
#   Q1 = c xv ssqrt(Ps - P1), Q2 = c xv ssqrt(P2 - Pr)  for xv >= 0   (Eq. 2)
#   Q1 = c xv ssqrt(P1 - Pr), Q2 = c xv ssqrt(Ps - P2)  for xv < 0    (Eq. 3)


def _ssqrt(z):
    return math.copysign(math.sqrt(abs(z)), z)


def _paper_rhs(state, y, v, u, prm: CylinderParameters):
    p1, p2, xv, vv = state
    c = prm.discharge_coefficient * prm.orifice_area_gradient * math.sqrt(2.0 / prm.fluid_density)
    ps, pr = prm.supply_pressure, prm.return_pressure
    if xv >= 0:
        q1, q2 = c * xv * _ssqrt(ps - p1), c * xv * _ssqrt(p2 - pr)
    else:
        q1, q2 = c * xv * _ssqrt(p1 - pr), c * xv * _ssqrt(ps - p2)
    v1 = prm.piston_area * y + prm.line_volume
    v2 = prm.annulus_area * (prm.stroke - y) + prm.line_volume
    wv, zeta = prm.spool_natural_frequency, prm.spool_damping_ratio
    return np.array(
        [
            prm.bulk_modulus / v1 * (q1 - prm.piston_area * v),
            prm.bulk_modulus / v2 * (prm.annulus_area * v - q2),
            vv,
            prm.spool_gain * wv**2 * u - wv**2 * xv - 2.0 * zeta * wv * vv,
        ]
    )


# Parameters that differ from each other and from Table 1 in every field, with
# a non-zero return pressure, so that no term can be swapped for another unseen.
ODD = CylinderParameters(
    supply_pressure=7.3e6,
    return_pressure=0.4e6,
    piston_area=1.31e-3,
    annulus_area=5.2e-4,
    stroke=0.47,
    line_volume=3.3e-5,
    discharge_coefficient=0.64,
    orifice_area_gradient=0.018,
    spool_gain=3.7e-5,
    spool_natural_frequency=2 * math.pi * 120.0,
    spool_damping_ratio=0.62,
    fluid_density=870.0,
    bulk_modulus=1.1e9,
    proportional_gain=310.0,
    max_command=9.0,
)


def _random_states(prm, n, seed):
    rng = np.random.default_rng(seed)
    # Pressures also outside [Pr, Ps] (reversed flows), both spool signs.
    p = rng.uniform(prm.return_pressure - 1e6, prm.supply_pressure + 1e6, size=(n, 2))
    xv = rng.uniform(-3e-4, 3e-4, size=n)
    vv = rng.uniform(-0.5, 0.5, size=n)
    y = rng.uniform(0.0, prm.stroke, size=n)
    v = rng.uniform(-0.4, 0.4, size=n)
    u = rng.uniform(-12.0, 12.0, size=n)
    return np.column_stack([p, xv, vv]), y, v, u


@pytest.mark.parametrize("prm", [P, ODD], ids=["table1", "odd"])
def test_rhs_equals_the_papers_equations_term_by_term(prm):
    states, ys, vs, us = _random_states(prm, 400, seed=11)
    packed = prm.packed()
    out = np.empty(4)
    for state, y, v, u in zip(states, ys, vs, us):
        servo.ram_rhs(state, y, v, u, packed, out)
        assert_allclose(out, _paper_rhs(state, y, v, u, prm), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("prm", [P, ODD], ids=["table1", "odd"])
def test_rk4_step_is_classical_rk4_of_the_paper_rhs(prm):
    """One kernel step equals the textbook RK4 stage sum of the hand-written rhs."""
    states, ys, vs, us = _random_states(prm, 100, seed=12)
    packed = prm.packed()
    dt = 2e-4
    for state, y, v, u in zip(states, ys, vs, us):
        k1 = _paper_rhs(state, y, v, u, prm)
        k2 = _paper_rhs(state + dt / 2 * k1, y, v, u, prm)
        k3 = _paper_rhs(state + dt / 2 * k2, y, v, u, prm)
        k4 = _paper_rhs(state + dt * k3, y, v, u, prm)
        expected = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        got = state.copy()
        servo.rk4_ram_step(got, y, v, u, packed, dt)
        assert_allclose(got, expected, rtol=1e-11, atol=1e-6)


def test_each_column_of_a_batched_step_is_that_cylinder_stepped_alone():
    """The many-cylinder RK4 (columns stepped together, as the kernel does) gives each column exactly what that
    cylinder gets stepped alone, whatever the other columns' parameters (two sets mixed) or spool signs."""
    rows = []
    for prm, seed in ((P, 13), (ODD, 14)):
        states, ys, vs, us = _random_states(prm, 60, seed=seed)
        rows += [(prm.packed(), state, y, v, u) for state, y, v, u in zip(states, ys, vs, us)]
    order = np.random.default_rng(15).permutation(len(rows))
    rows = [rows[i] for i in order]
    params = np.stack([r[0] for r in rows])[:, None, :]  # (P, 1, fields): one rig per column
    x = np.stack([r[1] for r in rows], axis=1)  # (4, P)
    y, v, u = (np.array([r[i] for r in rows]) for i in (2, 3, 4))
    assert (x[servo.XV] < 0).any() and (x[servo.XV] > 0).any()
    dt = 1e-3
    expected = x.T.copy()
    for j in range(len(rows)):
        servo.rk4_ram_step(expected[j], y[j], v[j], u[j], params[j, 0], dt)
    rig, cylinder = np.arange(len(rows)), np.zeros(len(rows), dtype=np.int64)
    constants, packed = servo.ram_constants(params, rig, cylinder), servo.packed_rows(params, rig, cylinder)
    servo.rk4_ram_steps(constants, packed, x, y, v, u, dt, np.empty((21, len(rows))))
    assert np.array_equal(x.T, expected), np.abs(x.T - expected).max()


def test_piston_force_and_servo_command():
    """F = A1 P1 - A2 P2 (Eq. 1b); u = Kp (y_ref - y) clipped to +/- max_command on both sides."""
    packed = ODD.packed()
    state = np.array([3.1e6, 4.7e6, 0.0, 0.0])
    assert_allclose(servo.piston_force(state, packed), ODD.piston_area * 3.1e6 - ODD.annulus_area * 4.7e6, rtol=1e-14)
    assert_allclose(servo.servo_command(0.30, 0.29, packed), ODD.proportional_gain * 0.01, rtol=1e-12)
    assert_allclose(servo.servo_command(0.29, 0.30, packed), -ODD.proportional_gain * 0.01, rtol=1e-12)
    assert servo.servo_command(0.40, 0.0, packed) == ODD.max_command
    assert servo.servo_command(0.0, 0.40, packed) == -ODD.max_command


def test_spool_step_response_is_the_second_order_closed_form():
    """Spool of Eqs. 1e-1f, unit step in u: x_v(t) = kv u (1 - e^(-z w t) (cos wd t + z / sqrt(1 - z^2) sin wd t)).

    For zeta = 0.5 the first overshoot is exp(-pi z / sqrt(1 - z^2)) = 16.3 % at
    t = pi / wd. The pressures do not feed back on the spool, so any y, v do.
    """
    for prm in (P, ODD):
        packed = prm.packed()
        u, dt = 2.5, 2e-6
        w, z = prm.spool_natural_frequency, prm.spool_damping_ratio
        wd = w * math.sqrt(1 - z * z)
        total = prm.supply_pressure + prm.return_pressure
        state = np.array([0.5 * total, 0.5 * total, 0.0, 0.0])
        n = int(round(4 * math.pi / wd / dt))
        xv = np.empty(n)
        for k in range(n):
            servo.rk4_ram_step(state, 0.2, 0.0, u, packed, dt)
            xv[k] = state[servo.XV]
        t = dt * np.arange(1, n + 1)
        closed = (
            prm.spool_gain * u * (1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
        )
        assert_allclose(xv, closed, rtol=0, atol=1e-9 * prm.spool_gain * u)
        overshoot = xv.max() / (prm.spool_gain * u) - 1
        assert_allclose(overshoot, math.exp(-math.pi * z / math.sqrt(1 - z * z)), rtol=1e-4)
        assert_allclose(t[np.argmax(xv)], math.pi / wd, atol=2 * dt)
    assert_allclose(math.exp(-math.pi * 0.5 / math.sqrt(0.75)), 0.163, atol=5e-4)


@pytest.mark.parametrize("y, v", [(0.05, 0.2), (0.4, -0.15), (0.0, 0.1), (0.61, -0.1)])
def test_closed_spool_chamber_pressures_follow_the_oil_stiffness(y, v):
    """Spool closed, piston moving at v: dP1/dt = -beta A1 v / (A1 y + V), dP2/dt = beta A2 v / (A2 (L - y) + V).

    Integrated over a step with y, v held the rates are constant, so the
    pressures change linearly (exactly, for RK4 of a constant rate).
    """
    packed = P.packed()
    p1, p2 = P.balanced_pressures()
    state = np.array([p1, p2, 0.0, 0.0])
    dt = 1e-3
    servo.rk4_ram_step(state, y, v, 0.0, packed, dt)
    rate1 = -P.bulk_modulus * A1 * v / (A1 * y + P.line_volume)
    rate2 = P.bulk_modulus * A2 * v / (A2 * (P.stroke - y) + P.line_volume)
    assert_allclose(state[servo.P1], p1 + rate1 * dt, rtol=1e-12)
    assert_allclose(state[servo.P2], p2 + rate2 * dt, rtol=1e-12)
    assert state[servo.XV] == 0.0 and state[servo.VV] == 0.0


def test_balanced_pressures_and_fastest_mode_closed_forms():
    """A1 P1 = A2 P2 with P1 + P2 = Ps + Pr; the oil column at the cap end:
    w^2 = beta (A1^2 / V + A2^2 / (A2 L + V)) / m (about 240 Hz for Table 1 and 10 kg)."""
    for prm in (P, ODD):
        p1, p2 = prm.balanced_pressures()
        assert_allclose(prm.piston_area * p1, prm.annulus_area * p2, rtol=1e-12)
        assert_allclose(p1 + p2, prm.supply_pressure + prm.return_pressure, rtol=1e-12)
    w_oil = math.sqrt(P.bulk_modulus * (A1**2 / P.line_volume + A2**2 / (A2 * P.stroke + P.line_volume)) / MASS)
    assert_allclose(P.fastest_mode(MASS), w_oil, rtol=1e-12)
    assert 230 < w_oil / (2 * math.pi) < 250
    assert_allclose(P.max_stable_timestep(MASS), 2.0 / w_oil, rtol=1e-12)
    # A stiffer spool than the oil sets the limit instead.
    fast_spool = CylinderParameters(spool_natural_frequency=2 * math.pi * 2000.0)
    assert_allclose(fast_spool.fastest_mode(MASS), 2 * math.pi * 2000.0, rtol=1e-12)


def test_rk4_converges_at_fourth_order():
    """Independent of any reference solution: halving the step cuts the error ~16x."""
    packed = ODD.packed()
    start = np.array([2.0e6, 5.5e6, 1.2e-4, 0.0])

    def run(dt, t_end=4e-3):
        s = start.copy()
        for _ in range(int(round(t_end / dt))):
            servo.rk4_ram_step(s, 0.1, 0.05, 3.0, packed, dt)
        return s

    a, b, c = run(2e-5), run(1e-5), run(5e-6)
    ratio = np.abs(a - b)[:3] / np.abs(b - c)[:3]
    assert ((ratio > 12) & (ratio < 20)).all(), ratio


# ------------------------------------------------------------------ volume law and packed layout
def test_chamber_volumes_are_the_cap_and_rod_sides_of_the_stroke():
    """V1 = A1 y + V, V2 = A2 (L - y) + V (Eqs. 1c-1d), compiled and as the Python function the stiff modes run;
    the kernel's fault check refuses a stroke just past where either volume reaches zero."""
    for prm in (P, ODD):
        packed = prm.packed()
        for y in (0.0, 0.17, prm.stroke, -0.01):
            expected = (prm.piston_area * y + prm.line_volume, prm.annulus_area * (prm.stroke - y) + prm.line_volume)
            assert servo.chamber_volumes(packed, y) == expected
            assert servo.chamber_volumes.py_func(packed, y) == expected
        cap_empty = -prm.line_volume / prm.piston_area
        rod_empty = prm.stroke + prm.line_volume / prm.annulus_area
        for y, code in ((cap_empty + 1e-6, 0), (cap_empty - 1e-6, 2), (rod_empty - 1e-6, 0), (rod_empty + 1e-6, 2)):
            assert kernel._fault(y, 0.0, packed, 1.0) == code, (y, code)  # an end stop's give of 1 m: not code 3


# The compiled code's name for each column, as the physics writes it.
INDEX_FIELDS = {
    "PS": "supply_pressure",
    "PR": "return_pressure",
    "A1": "piston_area",
    "A2": "annulus_area",
    "STROKE": "stroke",
    "VLINE": "line_volume",
    "CV": "discharge_coefficient",
    "W": "orifice_area_gradient",
    "KV": "spool_gain",
    "WV": "spool_natural_frequency",
    "ZV": "spool_damping_ratio",
    "RHO": "fluid_density",
    "BETA": "bulk_modulus",
    "KP": "proportional_gain",
    "UMAX": "max_command",
    "PT": "laminar_pressure",
    "XO": "spool_overlap",
    "U0": "null_bias",
    "XMAX": "spool_limit",
    "CI": "internal_leakage",
    "CE": "external_leakage",
    "XA": "entrained_air",
    "NPOLY": "air_polytropic",
    "PATM": "atmospheric_pressure",
    "BHOSE": "hose_bulk_modulus",
    "PCAV": "cavitation_pressure",
    "FC": "coulomb_friction",
    "FS": "static_friction",
    "VS": "stribeck_velocity",
    "BV": "viscous_friction",
    "TC": "control_period",
    "DAC": "dac_resolution",
}


def test_packed_row_is_the_valve_block_then_the_cylinders_own_and_each_index_reads_its_field():
    fields = [f.name for f in dataclasses.fields(CylinderParameters)]
    assert layout.PACKED_FIELDS == layout.VALVE_FIELDS + layout.CYLINDER_FIELDS
    assert sorted(layout.PACKED_FIELDS) == sorted(fields) == sorted(INDEX_FIELDS.values())
    assert set(layout.CYLINDER_FIELDS) == {
        "piston_area",
        "annulus_area",
        "stroke",
        "line_volume",
        "internal_leakage",
        "external_leakage",
        "coulomb_friction",
        "static_friction",
        "stribeck_velocity",
        "viscous_friction",
    }
    row = CylinderParameters(**{name: float(i + 1) for i, name in enumerate(fields)}).packed()  # each value its own
    for index, field in INDEX_FIELDS.items():
        assert row[getattr(servo, index)] == fields.index(field) + 1, index


def test_a_packed_layout_that_drops_repeats_or_invents_a_field_is_refused():
    fields = [f.name for f in dataclasses.fields(CylinderParameters)]
    check_packed_layout(layout.PACKED_FIELDS, fields)
    with pytest.raises(ImportError, match=r"CylinderParameters\.stroke is 0 columns"):
        check_packed_layout([f for f in layout.PACKED_FIELDS if f != "stroke"], fields)
    with pytest.raises(ImportError, match=r"CylinderParameters\.stroke is 2 columns"):
        check_packed_layout([*layout.PACKED_FIELDS, "stroke"], fields)
    with pytest.raises(ImportError, match="column 'stroke_length' is no field"):
        check_packed_layout([*layout.PACKED_FIELDS, "stroke_length"], fields)


def test_the_compiled_code_does_not_import_against_a_layout_without_one_of_its_columns():
    """servo names every column by its field as it is imported: a layout that renamed one stops the import there."""
    code = (
        "import hydromj.hydraulics.layout as layout\n"
        "layout.PACKED_FIELDS = tuple('stroke_m' if f == 'stroke' else f for f in layout.PACKED_FIELDS)\n"
        "import hydromj.hydraulics.servo\n"
    )
    tree = str(Path(hydromj.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=tree)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode != 0
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: the compiled code names the packed column 'stroke',"), last
