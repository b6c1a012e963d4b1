"""Hydraulics beyond the paper, each option checked against a closed form or an independent calculation.

Options (``docs/hydraulics.md``): laminar orifice region, cavitation floor,
stiff end stops, seal friction (Coulomb, Stribeck, viscous), internal and
external leakage, valve overlap and null bias, spool travel limit, entrained
air and hose compliance, a finite supply with accumulator and relief, the
controller's sample-and-hold and DAC, chamber-pressure sensors. At their
defaults the paper's model is unchanged (the 100-trial fixture of
``test_regression.py`` holds that for whole runs; here, step by step).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import tendon_slide_spec

from hydromj import paths
from hydromj.hydraulics import servo, supply
from hydromj.hydraulics.cylinder import Cylinder, HydraulicCylinders
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.hydraulics.supply import SupplyParameters

P = CylinderParameters()
C_ORIFICE = P.discharge_coefficient * P.orifice_area_gradient * math.sqrt(2.0 / P.fluid_density)
RAM_MASS = 10.0  # kg, in assets/ram.xml (Table 1)
RAM_DAMPING = 350.0  # N s/m


def single_ram(dt: float = 1e-3, y0: float = 0.3, supply_parameters: SupplyParameters | None = None, **options):
    """One ram of assets/ram.xml, alone, at rest at stroke y0, spools closed."""
    spec = mujoco.MjSpec.from_file(str(paths.assets_dir() / "ram.xml"))
    spec.option.timestep = dt
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[0] = y0
    cylinders = HydraulicCylinders(
        model, [Cylinder("cylinder", CylinderParameters(**options))], supply=supply_parameters
    )
    cylinders.reset(data)
    return model, data, cylinders


def run_held(reference: float, seconds: float, dt: float = 1e-3, **options):
    """Stroke trace (n,) and the cylinders after holding one stroke reference [m]."""
    model, data, cylinders = single_ram(dt, **options)
    n = int(round(seconds / dt))
    stroke, _ = cylinders.step(data, np.full((n, 1, 1), reference))
    return stroke[:, 0, 0], cylinders, data


# ------------------------------------------------------------------ orifice
def test_laminar_orifice_law_is_linear_at_small_drop_and_the_square_root_above():
    p_t = 2e5
    for dp in (1.0, 10.0, 100.0):
        assert servo.orifice_law(dp, p_t) == pytest.approx(dp / math.sqrt(p_t), rel=1e-6)
        assert servo.orifice_law(-dp, p_t) == pytest.approx(-dp / math.sqrt(p_t), rel=1e-6)
    for dp in (50 * p_t, 500 * p_t):
        # dp / (dp^2 + p_t^2)^(1/4) = sqrt(dp) (1 + (p_t/dp)^2)^(-1/4)
        assert servo.orifice_law(dp, p_t) == pytest.approx(math.sqrt(dp) * (1 + (p_t / dp) ** 2) ** -0.25, rel=1e-12)
        assert servo.orifice_law(dp, p_t) / math.sqrt(dp) > 0.9999
    assert servo.orifice_law(3e5, 0.0) == math.sqrt(3e5)


def test_stalled_ram_reaches_return_pressure_independent_of_the_step():
    """Retract into the cap stop with the valve wide open: the cap chamber drains to P_r.

    Steady state: no flow through the open cap-to-return edge, so P_1 = P_r, and
    the rod chamber, open to supply, holds P_2 = P_s. With the square-root law
    the explicit scheme settles on a step-dependent false pressure instead.
    """
    for dt in (1e-3, 5e-4, 2e-4):
        _, cylinders, _ = run_held(-1.0, 1.0, dt, laminar_pressure=2e5)
        p1, p2 = cylinders.states[0, 0, :2]
        assert abs(p1 - P.return_pressure) < 0.01 * P.supply_pressure, dt
        assert p2 == pytest.approx(P.supply_pressure, rel=0.01), dt
    _, square_root, _ = run_held(-1.0, 1.0, 1e-3)
    assert square_root.states[0, 0, 0] > 0.1 * P.supply_pressure  # the gap the laminar region closes


def test_laminar_option_leaves_normal_operation_close_to_the_paper():
    """On the P-loop sine, the laminar region (2 bar of 69) changes the tracking by < 1 %."""
    t = np.arange(2000) * 1e-3
    refs = (0.3 + 0.1 * np.sin(2 * np.pi * 0.5 * t))[:, None, None]
    out = []
    for options in ({}, {"laminar_pressure": 2e5}):
        model, data, cylinders = single_ram(**options)
        stroke, _ = cylinders.step(data, refs)
        out.append(stroke[:, 0, 0])
    error = refs[:, 0, 0] - out[0]
    assert np.sqrt(np.mean((out[1] - out[0]) ** 2)) < 0.01 * np.sqrt(np.mean(error**2)) + 1e-5


# ------------------------------------------------------------ pressure bounds
def test_cavitation_floor_bounds_the_chambers_and_is_counted():
    """A hard reversal at full speed: the expanding cap chamber falls to the floor, never below."""

    def reversal(**options):
        model, data, cylinders = single_ram(y0=0.1, **options)
        cylinders.step(data, np.full((150, 1, 1), 0.4))  # full speed out
        p_min = np.inf
        for _ in range(200):  # slam the valve the other way
            cylinders.step(data, np.full((1, 1, 1), -1.0))
            p_min = min(p_min, cylinders.states[0, 0, 0])
        return p_min, int(cylinders.pressure_clips[0])

    unbounded, clips = reversal()
    assert unbounded < -0.3e6 and clips == 0  # the paper's model goes far below vapour pressure
    floor = -0.09e6
    bounded, clips = reversal(cavitation_pressure=floor)
    assert bounded == pytest.approx(floor, abs=1.0)
    assert clips > 0


@pytest.mark.parametrize("velocity, chamber", [(0.5, 0), (-0.5, 1)])
def test_cavitation_floor_on_either_chamber(velocity, chamber):
    """Valve closed, piston moving: the growing chamber (cap extending, rod retracting) stops at the floor."""
    floor = -0.09e6
    prm = CylinderParameters(cavitation_pressure=floor).packed()
    state = np.array([1e5, 1e5, 0.0, 0.0])
    clips = 0
    for _ in range(50):
        clips += servo.rk4_full_step(state, 0.3, velocity, 0.0, prm, 1e-4, P.supply_pressure, 1)[0]
    assert state[chamber] == floor
    assert state[1 - chamber] > 1e5  # the shrinking chamber is compressed
    assert clips >= 40


def test_pressure_clips_reach_the_metrics():
    from hydromj.metrics import PhaseStatistics

    stats = PhaseStatistics("baseline", 0.0, 1.0, 2, 2)
    stats.add(
        np.zeros((3, 2, 2)), np.zeros((2, 2)), pressure_clips=np.array([2, 0]), supply_pressure=np.array([5e6, 6e6])
    )
    stats.add(
        np.zeros((3, 2, 2)), np.zeros((2, 2)), pressure_clips=np.array([1, 4]), supply_pressure=np.array([6e6, 4e6])
    )
    summary = stats.summary(with_corrections=False)
    assert summary["pressure_clips"].tolist() == [3, 4]
    assert summary["min_supply_pressure_Pa"].tolist() == [5e6, 4e6]


# ------------------------------------------------------------------ end stops
@pytest.mark.parametrize("reference, end", [(-1.0, 0.0), (2.0, P.stroke)])
def test_end_stops_are_stiff(reference, end):
    """Driven into either stop at full supply pressure (4.4 kN / 7.9 kN), the rod stays within 0.5 mm of it."""
    stroke, _, _ = run_held(reference, 1.0, laminar_pressure=2e5)
    overtravel = (end - stroke) if end == 0.0 else (stroke - end)
    assert overtravel.max() < 0.5e-3
    assert overtravel[-1] < 0.05e-3


# ------------------------------------------------------------------ friction
def test_stribeck_curve():
    prm = CylinderParameters(coulomb_friction=300.0, static_friction=700.0, stribeck_velocity=0.02).packed()
    assert servo.friction_level(0.0, prm) == pytest.approx(700.0)
    assert servo.friction_level(0.02, prm) == pytest.approx(300.0 + 400.0 / math.e)
    assert servo.friction_level(-0.02, prm) == pytest.approx(300.0 + 400.0 / math.e)
    assert servo.friction_level(0.04, prm) == pytest.approx(300.0 + 400.0 * math.exp(-4.0))
    assert servo.friction_level(1.0, prm) == pytest.approx(300.0)
    coulomb_only = CylinderParameters(coulomb_friction=300.0).packed()
    assert servo.friction_level(0.0, coulomb_only) == pytest.approx(300.0)


def test_friction_breakaway_force():
    """A slowly ramped reference: the rod stays put until the cylinder force reaches F_s, then moves."""
    model, data, cylinders = single_ram(coulomb_friction=400.0, static_friction=800.0)
    t = np.arange(600) * 1e-3
    stroke, force = [], []
    for ref in 0.3 + 0.002 * t:
        y, _ = cylinders.step(data, np.full((1, 1, 1), ref))
        stroke.append(y[0, 0, 0])
        force.append(cylinders.forces()[0, 0])
    stroke, force = np.array(stroke), np.array(force)
    moved = np.flatnonzero(np.abs(stroke - stroke[0]) > 20e-6)[0]
    assert force[:moved].max() == pytest.approx(800.0, rel=0.03)
    assert abs(stroke[moved - 1] - stroke[0]) < 20e-6


def test_sliding_friction_is_coulomb_plus_viscous():
    """Steady extension at v: the cylinder force is F_c sign(v) + (b + b_s) v (the Stribeck hump has died out)."""
    v, f_c, b_s = 0.05, 400.0, 200.0
    model, data, cylinders = single_ram(coulomb_friction=f_c, viscous_friction=b_s)
    t = np.arange(3000) * 1e-3
    stroke, _ = cylinders.step(data, (0.2 + v * t)[:, None, None])
    velocity = np.gradient(stroke[:, 0, 0], 1e-3)[2000:]
    assert_allclose(velocity, v, rtol=1e-3)
    assert cylinders.forces()[0, 0] == pytest.approx(f_c + (RAM_DAMPING + b_s) * v, rel=1e-3)
    assert model.dof_damping[0] == pytest.approx(RAM_DAMPING + b_s)


def test_friction_on_a_tendon_and_refused_on_a_slider_crank():
    model = tendon_slide_spec().compile()
    data = mujoco.MjData(model)
    cylinders = HydraulicCylinders(model, [Cylinder("cyl", CylinderParameters(coulomb_friction=400.0))])
    cylinders.reset(data)
    t = np.arange(2000) * 1e-3
    cylinders.step(data, (0.3 + 0.05 * t)[:, None, None])
    assert model.tendon_frictionloss[0] == pytest.approx(400.0)
    assert cylinders.forces()[0, 0] == pytest.approx(400.0 + RAM_DAMPING * 0.05, rel=2e-3)

    crank = mujoco.MjModel.from_xml_path(str(paths.assets_dir() / "ram.xml"))
    crank.actuator_trntype[0] = mujoco.mjtTrn.mjTRN_SLIDERCRANK
    with pytest.raises(ValueError, match="joint or tendon transmission"):
        HydraulicCylinders(crank, [Cylinder("cylinder", CylinderParameters(coulomb_friction=1.0))])


# ------------------------------------------------------------------ leakage
def _blocked(prm: CylinderParameters, p1: float, p2: float, seconds: float, dt: float = 1e-4, y: float = 0.3):
    """Integrate a blocked piston (v = 0) with the spool held closed (u = 0); returns (t, P1, P2)."""
    state = np.array([p1, p2, 0.0, 0.0])
    packed = prm.packed()
    out = []
    for _ in range(int(round(seconds / dt))):
        servo.rk4_full_step(state, y, 0.0, 0.0, packed, dt, prm.supply_pressure, 1)
        out.append(state[:2].copy())
    out = np.array(out)
    return (np.arange(len(out)) + 1) * dt, out[:, 0], out[:, 1]


def test_internal_leakage_decay_time_constant():
    """d(P1 - P2)/dt = -beta C_i (1/V1 + 1/V2) (P1 - P2): an exponential with tau = 1 / (beta C_i (1/V1 + 1/V2))."""
    c_i, y = 2e-12, 0.3
    prm = CylinderParameters(internal_leakage=c_i)
    v1 = prm.piston_area * y + prm.line_volume
    v2 = prm.annulus_area * (prm.stroke - y) + prm.line_volume
    tau = 1.0 / (prm.bulk_modulus * c_i * (1 / v1 + 1 / v2))
    t, p1, p2 = _blocked(prm, 5e6, 1e6, 3 * tau, dt=tau / 200)
    assert_allclose(p1 - p2, 4e6 * np.exp(-t / tau), rtol=1e-6)
    # Oil is conserved between the chambers: V1 dP1 = -V2 dP2.
    assert_allclose(v1 * (p1 - 5e6), -v2 * (p2 - 1e6), rtol=1e-6, atol=1e-9)


def test_external_leakage_drains_each_chamber_to_return():
    c_e, y = 1e-12, 0.3
    prm = CylinderParameters(external_leakage=c_e)
    v1 = prm.piston_area * y + prm.line_volume
    tau1 = v1 / (prm.bulk_modulus * c_e)
    v2 = prm.annulus_area * (prm.stroke - y) + prm.line_volume
    tau2 = v2 / (prm.bulk_modulus * c_e)
    t, p1, p2 = _blocked(prm, 5e6, 1e6, tau1, dt=tau1 / 200)
    assert_allclose(p1, 5e6 * np.exp(-t / tau1), rtol=1e-6)
    assert_allclose(p2, 1e6 * np.exp(-t / tau2), rtol=1e-6)


# ------------------------------------------------------------------ valve
def test_overlap_is_a_dead_band_and_underlap_leaks_at_null():
    x_o = 5e-5
    lapped = CylinderParameters(spool_overlap=x_o).packed()
    p1, p2 = 3e6, 2e6
    assert servo.full_flows(p1, p2, 0.9 * x_o, lapped, P.supply_pressure)[:2] == (0.0, 0.0)
    xv = 3 * x_o
    q1, q2, qs = servo.full_flows(p1, p2, xv, lapped, P.supply_pressure)
    assert q1 == pytest.approx(C_ORIFICE * (xv - x_o) * math.sqrt(P.supply_pressure - p1))
    assert q2 == pytest.approx(C_ORIFICE * (xv - x_o) * math.sqrt(p2 - P.return_pressure))
    assert qs == pytest.approx(q1)
    under = CylinderParameters(spool_overlap=-x_o).packed()
    q1, q2, qs = servo.full_flows(p1, p2, 0.0, under, P.supply_pressure)
    # Centred: P->A and A->T both open by x_o, so Q1 = c x_o (sqrt(Ps - P1) - sqrt(P1 - Pr)).
    assert q1 == pytest.approx(C_ORIFICE * x_o * (math.sqrt(P.supply_pressure - p1) - math.sqrt(p1)))
    assert qs == pytest.approx(
        C_ORIFICE * x_o * (math.sqrt(P.supply_pressure - p1) + math.sqrt(P.supply_pressure - p2))
    )


def test_paper_flows_are_the_critically_centred_square_root_valve():
    paper = CylinderParameters().packed()
    for xv in (-3e-4, -1e-5, 0.0, 2e-5, 4e-4):
        for p1, p2 in ((3e6, 2e6), (7.5e6, -1e5)):
            assert servo.full_flows(p1, p2, xv, paper, P.supply_pressure)[:2] == pytest.approx(
                servo.orifice_flows(p1, p2, xv, paper), rel=1e-14, abs=1e-20
            )


def test_null_bias_and_spool_limit():
    # Null bias: the spool's steady state under u = 0 is x_v = k_v u_0 (spool ODE at rest).
    prm = CylinderParameters(null_bias=0.2)
    state = np.array([3e6, 3e6, 0.0, 0.0])
    for _ in range(10000):
        servo.rk4_full_step(state, 0.3, 0.0, 0.0, prm.packed(), 1e-5, prm.supply_pressure, 1)
    assert state[servo.XV] == pytest.approx(prm.spool_gain * 0.2, rel=1e-6)

    # A saturated step: a second-order spool overshoots by exp(-zeta pi / sqrt(1 - zeta^2)) (16.3 % at zeta = 0.5)
    # unless it stops at its travel limit.
    def peak(**options):
        prm = CylinderParameters(**options)
        state = np.array([3e6, 3e6, 0.0, 0.0])
        top = 0.0
        for _ in range(3000):
            servo.rk4_full_step(state, 0.3, 0.0, prm.max_command, prm.packed(), 2e-6, prm.supply_pressure, 1)
            top = max(top, state[servo.XV])
        return top

    full = P.spool_gain * P.max_command
    zeta = P.spool_damping_ratio
    assert peak() == pytest.approx(full * (1 + math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))), rel=1e-3)
    assert peak(spool_limit=1.05 * full) == pytest.approx(1.05 * full)

    # The stop is inelastic: after it the spool leaves x_max from rest, on the free response of
    # x'' + 2 zeta w x' + w^2 (x - x_f) = 0 from (x_max, 0).
    prm = CylinderParameters(spool_limit=1.05 * full)
    state = np.array([3e6, 3e6, 0.0, 0.0])
    dt, w = 2e-6, P.spool_natural_frequency
    trace = []
    for _ in range(3000):
        servo.rk4_full_step(state, 0.3, 0.0, prm.max_command, prm.packed(), dt, prm.supply_pressure, 1)
        trace.append(state[servo.XV])
    trace = np.array(trace)
    at_stop = np.flatnonzero(trace == 1.05 * full)
    first_stop, last_stop = at_stop[0], at_stop[-1]
    assert last_stop - first_stop <= 1  # no dwell: the spool leaves the stop as soon as it has hit it
    t = (np.arange(len(trace)) - last_stop) * dt
    wd = w * math.sqrt(1 - zeta**2)
    free = full + 0.05 * full * np.exp(-zeta * w * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    assert_allclose(trace[last_stop:], free[last_stop:], rtol=2e-4)


# ----------------------------------------------------- air and hose compliance
def test_effective_bulk_modulus_of_oil_with_air_and_hoses():
    """beta_e from the mixture's volume V(p) = V_oil (1 - p/beta) + x_a V_oil (p_atm / p_abs)^(1/n)
    (finite difference).
    """
    x_a, n, beta, p_atm = 0.01, 1.4, P.bulk_modulus, 1.013e5
    prm = CylinderParameters(entrained_air=x_a, air_polytropic=n).packed()

    def mixture_volume(p):
        return (1 - p / beta) + x_a * (p_atm / (p + p_atm)) ** (1 / n)

    for p in (0.0, 1e6, 6e6):
        h = 1.0
        beta_e = 1.0 / (-(mixture_volume(p + h) - mixture_volume(p - h)) / (2 * h))
        assert servo.chamber_stiffness(p, 1.0, prm) == pytest.approx(beta_e, rel=1e-6)
    assert servo.chamber_stiffness(0.0, 1.0, prm) < 0.05 * beta  # 1 % air at atmospheric: oil is ~70x softer
    hose = CylinderParameters(hose_bulk_modulus=400e6).packed()
    assert servo.chamber_stiffness(5e6, 2.0, hose) == pytest.approx(1.0 / (2.0 * (1 / beta + 1 / 400e6)))
    assert servo.chamber_stiffness(5e6, 2.0, CylinderParameters().packed()) == beta / 2.0


def test_extended_model_equals_the_paper_step_at_paper_values():
    paper = CylinderParameters().packed()
    rng = np.random.default_rng(0)
    for _ in range(20):
        state = np.array(
            [rng.uniform(0, 6.9e6), rng.uniform(0, 6.9e6), rng.uniform(-4e-4, 4e-4), rng.uniform(-0.5, 0.5)]
        )
        y, v, u = rng.uniform(0, 0.61), rng.uniform(-0.3, 0.3), rng.uniform(-10, 10)
        a, b = state.copy(), state.copy()
        servo.rk4_ram_step(a, y, v, u, paper, 1e-3)
        servo.rk4_full_step(b, y, v, u, paper, 1e-3, P.supply_pressure, 1)
        assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def test_defaults_run_the_paper_model():
    model, data, cylinders = single_ram()
    cylinders.step(data, np.full((2, 1, 1), 0.3))
    assert cylinders.wiring[0, 0, 0] == 0  # the paper's RK4 step
    assert cylinders.wiring[0, 0, 2] == 0  # a continuous P loop (no sample-and-hold)
    assert cylinders.friction_wiring.shape[0] == 0
    model, data, cylinders = single_ram(laminar_pressure=2e5)
    cylinders.step(data, np.full((2, 1, 1), 0.3))
    assert cylinders.wiring[0, 0, 0] == 1 and cylinders.wiring[0, 0, 1] == 8


# ------------------------------------------------------------------ supply
def test_accumulator_pressure_dip_under_a_step_demand():
    """No pump, demand Q from t = 0: the oil delivered equals Q t, from the gas law (solved by bisection)."""
    setting, q = 7e6, 2e-4
    prm_row = SupplyParameters(
        pump_flow=0.0, accumulator_volume=2e-3, accumulator_precharge=4e6, line_volume=5e-4
    ).packed(setting)
    v0, p0, n, p_atm = 2e-3, 4e6, 1.4, 1.013e5
    line = 5e-4 / 1.5e9

    def stored(p):  # oil in the accumulator plus the line's compression, relative to p = 0
        gas = v0 * ((p0 + p_atm) / (p + p_atm)) ** (1 / n) if p > p0 else v0
        return (v0 - gas) + line * p

    def exact(t):
        lo, hi = p0, setting
        target = stored(setting) - q * t
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stored(mid) < target else (lo, mid)
        return 0.5 * (lo + hi)

    p, dt = setting, 1e-4
    for k in range(1, 20001):
        p = supply.advance(p, q, setting, prm_row, dt)
        if k % 5000 == 0:
            assert p == pytest.approx(exact(k * dt), rel=2e-4), k
    assert exact(2.0) < 0.8 * setting  # a real dip


def test_pump_holds_its_setting_and_the_relief_caps_the_pressure():
    setting = 7e6
    row = SupplyParameters(pump_flow=3e-4).packed(setting)
    p = setting
    for _ in range(2000):
        p = supply.advance(p, 1.5e-4, setting, row, 1e-3)
    # Half the pump's flow drawn: it sits halfway down its compensator band.
    assert p == pytest.approx(setting - 0.5 * 0.5e6, rel=1e-6)
    # Oil pushed back into the supply at twice the pump's flow: the relief passes it all.
    p = setting
    for _ in range(5000):
        p = supply.advance(p, -6e-4, setting, row, 1e-3)
    relief = 1.15 * setting
    assert p == pytest.approx(relief + 0.5e6 * 6e-4 / 3e-4, rel=1e-6)


def test_finite_supply_sags_under_the_rams_and_the_rig_shares_it():
    """Two rams on the sine draw more than a 10 L/min pump gives: the supply dips, the tracking degrades."""
    from hydromj import config
    from hydromj.runner import run

    def go(*extra):
        cfg = config.compose(["learn=false", "task.baseline_s=4", "record.mcap=false", *extra])
        return run(cfg, progress=False).phases["baseline"]

    ideal = go()
    weak = go("supply.pump_flow=1.67e-4", "supply.line_volume=2e-3")
    assert float(ideal["min_supply_pressure_Pa"][0]) == P.supply_pressure
    assert float(weak["min_supply_pressure_Pa"][0]) < 0.9 * P.supply_pressure
    assert float(weak["tracking_rms_m"][0].mean()) > float(ideal["tracking_rms_m"][0].mean())


def test_bad_supply_values_are_refused():
    with pytest.raises(ValueError, match="supply.relief_pressure"):
        SupplyParameters(pump_flow=1e-4, relief_pressure=5e6).validate(6.9e6)
    with pytest.raises(ValueError, match="supply.accumulator_precharge"):
        SupplyParameters(pump_flow=1e-4, accumulator_volume=1e-3, accumulator_precharge=8e6).validate(6.9e6)
    with pytest.raises(ValueError, match="supply.pump_flow"):
        SupplyParameters(pump_flow=-1.0).validate(6.9e6)


# ------------------------------------------------------- controller and sensors
def test_sample_and_hold_ignores_the_reference_between_samples():
    """With a 10-step control period, a reference change at step 3 acts only from step 10."""
    n = 20

    def states(change_at, **options):
        model, data, cylinders = single_ram(**options)
        refs = np.full((n, 1, 1), 0.3)
        refs[change_at:] = 0.31
        out = []
        for k in range(n):
            cylinders.step(data, refs[k : k + 1])
            out.append(cylinders.states[0, 0].copy())
        return np.array(out)

    early, late = states(3, control_period=0.01), states(10, control_period=0.01)
    assert_allclose(early, late, rtol=0, atol=0)
    continuous = states(3)
    assert not np.allclose(continuous[3:10], early[3:10])
    _, data, cylinders = single_ram(control_period=0.0015)
    with pytest.raises(ValueError, match="control_period"):
        cylinders.step(data, np.full((1, 1, 1), 0.3))


def test_dac_quantises_the_command():
    step = 20.0 / 4096
    model, data, cylinders = single_ram(dac_resolution=step)
    for ref in (0.3003, 0.30071, 0.2991):
        cylinders.step(data, np.full((1, 1, 1), ref))
        u = cylinders.held_command[0, 0]
        assert u / step == pytest.approx(round(u / step), abs=1e-9)
        exact = P.proportional_gain * (ref - data.qpos[0])
        assert abs(u - exact) <= 0.5 * step + P.proportional_gain * 1e-4


def test_chamber_pressure_sensors():
    model, data, cylinders = single_ram()
    cylinders.step(data, np.full((5, 1, 1), 0.32))
    assert data.sensor("cylinder_cap_pressure").data[0] == cylinders.states[0, 0, servo.P1]
    assert data.sensor("cylinder_rod_pressure").data[0] == cylinders.states[0, 0, servo.P2]
    assert cylinders.states[0, 0, servo.P1] != CylinderParameters().balanced_pressures()[0]  # they did change


def _baseline_episode(*overrides: str, n_rigs: int = 2, trial_offset: int = 0):
    from hydromj import config
    from hydromj.runner import Episode

    cfg = config.compose(["learn=false", "task.baseline_s=1", "record.mcap=false", f"trials={n_rigs}", *overrides])
    episode = Episode(cfg, trace_rigs=tuple(range(n_rigs)), trial_offset=trial_offset)
    while not episode.done:
        episode.advance(np.zeros((n_rigs, episode.n_rams)))
    return episode.trace()["force"]


def test_load_cell_noise_and_adc():
    """Noise of the configured sigma, independent per trial, from the trial's own stream; ADC steps."""
    clean = _baseline_episode()
    noisy = _baseline_episode("sensors.load_cell_noise=2.0")
    noise = noisy - clean  # (T, 2 rigs, 2 rams)
    assert noise.std() == pytest.approx(2.0, rel=0.05)
    assert abs(noise.mean()) < 0.1
    assert abs(np.corrcoef(noise[:, 0, 0], noise[:, 1, 0])[0, 1]) < 0.1  # trials differ
    assert abs(np.corrcoef(noise[:, 0, 0], noise[:, 0, 1])[0, 1]) < 0.1  # rams differ
    second_alone = _baseline_episode("sensors.load_cell_noise=2.0", n_rigs=1, trial_offset=1)
    assert_allclose(second_alone[:, 0], noisy[:, 1], rtol=0, atol=0)  # trial 1 is trial 1 in any batch
    step = 0.5
    quantised = _baseline_episode(f"sensors.load_cell_resolution={step}")
    assert_allclose(quantised / step, np.round(quantised / step), atol=1e-9)
    assert np.abs(quantised - clean).max() <= step / 2 + 1e-9


def test_environments_observe_chamber_pressures():
    from hydromj.envs.dm_control_env import load
    from hydromj.envs.gym_env import DualRamEnv
    from hydromj.envs.pettingzoo_env import DualRamParallelEnv

    overrides = ["task.baseline_s=0.1", "task.learn_s=0.05", "task.exploit_s=0"]
    env = DualRamEnv(overrides, observe_pressures=True)
    obs, _ = env.reset(seed=0)
    pressures = env.core.episode.sim.hydraulics.pressures()[0] / 1e6  # (2 rams, 2)
    assert obs.shape == (8,) and env.observation_space.shape == (8,)
    assert_allclose(obs[4:], pressures.reshape(-1))
    assert DualRamEnv(overrides).reset(seed=0)[0].shape == (4,)
    par = DualRamParallelEnv(overrides + ["comm=true"], observe_pressures=True)
    obs, _ = par.reset(seed=0)
    assert_allclose(obs["ram2"][3:], par.core.episode.sim.hydraulics.pressures()[0, 1] / 1e6)
    timestep = load(overrides + ["comm=true"], observe_pressures=True).reset()
    assert timestep.observation["chamber_pressures"].shape == (2, 2)
    assert timestep.observation["last_message"].shape == (2, 1)
