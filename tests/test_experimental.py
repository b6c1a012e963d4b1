"""Experimental-rig twin: sensor filter, spring banks, double-rod ram, stop-start plan."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.hydraulics import servo
from hydromj.reference import stopstart
from hydromj.rig import spring_force
from hydromj.runner import Plan, run
from hydromj.sensors import LoadCellFilter, encoder_reading

EXP = ["rig=experimental", "task=sine_rig"]


def test_filter_step_response_is_two_poles_at_minus_25():
    a, dt = 25.0, 1e-3
    filt = LoadCellFilter(a, dt, 3)
    filt.reset(np.zeros(3))
    steps = np.ones((400, 3)) * np.array([1.0, -2.0, 10.0])
    out = filt(steps)
    t = dt * np.arange(1, 401)
    closed = 1.0 - np.exp(-a * t) * (1.0 + a * t)  # step response of a^2 / (s + a)^2
    assert_allclose(out, closed[:, None] * np.array([1.0, -2.0, 10.0]), rtol=1e-10, atol=1e-12)
    # Critically damped: no overshoot, and the DC gain is one.
    assert out[:, 0].max() <= 1.0 and out[-1, 0] > 0.999


def test_two_spring_banks_force_law():
    rig = config.rig_description(config.compose(EXP + ["object.tension_stiffness=8000"]))
    model = rig.spec.compile()
    data = mujoco.MjData(model)
    base2 = rig.kinematics.base_x[1]
    assert_allclose(base2, 0.805)
    for y1, y2 in [(0.485, 0.10), (0.49, 0.10), (0.47, 0.10), (0.485, 0.05), (0.485, 0.15)]:
        data.qpos[:] = [y1, y2]
        mujoco.mj_forward(model, data)
        stretch = (base2 - y2) - y1 - 0.22
        k = 8000.0 if stretch > 0 else 5300.0  # tension bank / compression bank
        assert_allclose(spring_force(model, data, rig.springs[0]), k * stretch, atol=1e-9)
        # The bank force sensors of the MJCF say the same.
        banks = data.sensor("spring1_compression_force").data[0] + data.sensor("spring1_tension_force").data[0]
        assert_allclose(banks, k * stretch, atol=1e-9)


def _steady_velocity(prm, spool: float) -> float:
    """Single ram, spool held open, no load: integrate to steady state (10 kg, 350 N s/m)."""
    row = prm.packed()
    total = prm.supply_pressure + prm.return_pressure
    state = np.array([0.5 * total, 0.5 * total, spool, 0.0])
    y, v, dt, mass, damping = 0.1, 0.0, 1e-5, 10.0, 350.0
    for _ in range(40000):
        state[servo.XV], state[servo.VV] = spool, 0.0  # spool held
        servo.rk4_ram_step(state, y, v, 0.0, row, dt)
        force = servo.piston_force(state, row)
        v += dt * (force - damping * v) / mass
        y += dt * v
    return v


@pytest.mark.parametrize("ram", [0, 1])
def test_double_rod_ram_has_equal_velocity_gains(ram):
    prm = config.ram_parameters(config.compose(EXP))[ram]
    assert prm.piston_area == prm.annulus_area
    for spool in (2e-5, 6e-5):
        up, down = _steady_velocity(prm, spool), _steady_velocity(prm, -spool)
        assert up > 0 > down
        assert_allclose(up, -down, rtol=1e-3)  # (single-rod Table 1 rams differ by 34 %)
        # Closed form: A v = k x_v sqrt((P_s - b v / A) / rho) per orifice, both orifices in series.
        k = prm.discharge_coefficient * prm.orifice_area_gradient * spool
        a = prm.piston_area
        # Q = k sqrt(2 (Ps - P1)/rho) = k sqrt(2 P2 / rho) = A v and A (P1 - P2) = b v.
        expected = _solve_symmetric(k, a, prm.supply_pressure, prm.fluid_density, 350.0)
        assert_allclose(up, expected, rtol=2e-3)


def _solve_symmetric(k, a, ps, rho, b):
    lo, hi = 0.0, 10.0
    for _ in range(200):
        v = 0.5 * (lo + hi)
        p2 = rho / 2 * (a * v / k) ** 2
        p1 = ps - p2
        lo, hi = (v, hi) if a * (p1 - p2) > b * v else (lo, v)
    return 0.5 * (lo + hi)


def test_stopstart_reference_is_smooth_and_inside_both_strokes():
    cfg = config.compose(["rig=experimental", "task=stopstart", "imperfections.start_skew_s=[0.0,0.0]"])
    dt = 1e-4
    t = np.arange(0.0, 60.0, dt)
    x = Plan(cfg, config.rig_description(cfg))(t)
    v = np.gradient(x, dt, axis=0)
    # Continuous position and velocity: no jumps larger than a smooth motion allows.
    assert np.abs(np.diff(x, axis=0)).max() < 0.2 * dt  # speeds stay below 0.2 m/s
    assert np.abs(np.diff(v, axis=0)).max() < 1.0 * dt  # accelerations below 1 m/s^2
    # It starts, stops and dwells: long stretches at rest, and real motion.
    still = np.abs(v[:, 0]) < 1e-9
    assert still.mean() > 0.4 and np.abs(v[:, 0]).max() > 0.05
    stroke = config.rig_description(cfg).kinematics.to_cylinder(x)
    for r, prm in enumerate(config.ram_parameters(cfg)):
        assert stroke[:, r].min() > 0.0 and stroke[:, r].max() < prm.stroke
    # Formation constrained: the rams' references keep the object at its free length.
    assert_allclose(x[:, 1] - x[:, 0], 0.22, atol=1e-12)


def test_minimum_jerk_segments_meet_the_waypoints():
    times = np.array([0.0, 1.0, 2.0 + 0.75, 3.5, 3.5 + 2.5 + 2.0])  # dwell, dwell, mid-move, arrived, arrived
    x = stopstart(times, offsets=[0.0], waypoints=[0.0, 0.05, -0.05], move_s=[1.5, 2.0, 1.5], dwell_s=[2.0, 2.5, 2.5])
    assert_allclose(x[:, 0], [0.0, 0.0, 0.025, 0.05, -0.05], atol=1e-12)


def test_encoder_quantises_and_offsets():
    assert_allclose(encoder_reading(np.array([0.1000124, 0.1000126]), 0.0, 2.5e-5), [0.1, 0.100025])
    assert_allclose(encoder_reading(0.2, -1e-3, 0.0), 0.199)


def test_start_skew_delays_one_ram():
    cfg = config.compose(EXP + ["imperfections.start_skew_s=[0.0,0.5]"])
    t = np.array([0.25, 1.0, 2.0])
    x = Plan(cfg, config.rig_description(cfg))(t)
    w = 2 * math.pi * 0.25
    assert_allclose(x[:, 0], 0.05 * np.sin(w * t) + 0.485)
    assert_allclose(x[:, 1], 0.05 * np.sin(w * np.maximum(t - 0.5, 0)) + 0.705)


def test_p_control_benchmark_near_the_papers_40_newtons():
    """Fig. 10: about 40 N peak to peak on Eqs. 22-23 (calibration, +/- 25 %)."""
    result = run(config.compose(EXP + ["learn=false", "task.baseline_s=8"]), progress=False)
    f = result.trace["force"][:, 0, 0]
    t = result.trace["t"]
    cycle = f[t >= 4.0]  # one full period after the start transient
    assert 30.0 <= cycle.max() - cycle.min() <= 50.0
    assert np.isfinite(f).all()
