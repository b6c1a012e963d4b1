"""Cylinders as a component on any MuJoCo actuator: joint, tendon and slider-crank transmissions.

Models here are written in this file (not hydromj's rigs). Expected values
come from statics and geometry worked out by hand: a ram lifting a mass up an
incline carries m g sin(theta); a link held by a cylinder pinned off its hinge
carries the gravity torque over the moment arm (the distance from the hinge to
the cylinder's line); reflected masses are m for a slide and I / r^2 for a
hinge driven at moment arm r.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import tendon_slide_spec
from test_hydraulics import closed_form_steady_state

import hydromj
from hydromj.hydraulics import servo

G = 9.81
PRM = hydromj.CylinderParameters()  # Table 1
A1, A2, PS = PRM.piston_area, PRM.annulus_area, PRM.supply_pressure


def _incline(theta_deg: float, mass: float = 40.0) -> mujoco.MjSpec:
    """A ram sliding up an incline of theta (0: horizontal, 90: vertical), its actuator a position servo."""
    return mujoco.MjSpec.from_string(f"""
<mujoco>
  <compiler angle="degree"/>
  <option timestep="0.001" gravity="0 0 -{G}"><flag contact="disable"/></option>
  <worldbody>
    <body name="guide" euler="0 {-theta_deg} 0">
      <body name="carriage">
        <joint name="slide" type="slide" axis="1 0 0" damping="350" range="0 0.61"/>
        <geom type="box" size="0.05 0.05 0.05" mass="{mass}"/>
        <site name="end"/>
      </body>
    </body>
  </worldbody>
  <actuator><position name="lift" joint="slide" kp="5000"/></actuator>
</mujoco>""")


# Link of mass m, length 1 m, hinged at the origin about y; cylinder from a pin on the ground below the
# hinge to a pin 0.4 m along the link.
LINK_MASS, LINK_LENGTH, PIN_GROUND, PIN_LINK = 25.0, 1.0, np.array([0.0, 0.0, -0.5]), 0.4


def _link(transmission: str) -> mujoco.MjSpec:
    if transmission == "tendon":
        actuator = '<general name="cylinder" tendon="cylinder_line"/>'
        tendon = (
            '<tendon><spatial name="cylinder_line"><site site="ground_pin"/><site site="link_pin"/></spatial></tendon>'
        )
    else:  # MuJoCo's slider-crank: the slider site moves along its z axis, the crank pin is on the link
        actuator = f'<general name="cylinder" cranksite="link_pin" slidersite="ground_pin" cranklength="{0.9:g}"/>'
        tendon = ""
    i_centre = LINK_MASS * LINK_LENGTH**2 / 12
    return mujoco.MjSpec.from_string(f"""
<mujoco>
  <option timestep="0.0005" gravity="0 0 -{G}"><flag contact="disable"/></option>
  <worldbody>
    <site name="ground_pin" pos="{PIN_GROUND[0]} {PIN_GROUND[1]} {PIN_GROUND[2]}" zaxis="0.4 0 0.5"/>
    <body name="link">
      <joint name="hinge" type="hinge" axis="0 -1 0" damping="30" armature="0.02"/>
      <!-- A thin rod: I = m L^2 / 12 about its centre, m L^2 / 3 about the hinge. -->
      <inertial pos="{LINK_LENGTH / 2} 0 0" mass="{LINK_MASS}" diaginertia="1e-4 {i_centre} {i_centre}"/>
      <geom type="capsule" fromto="0 0 0 {LINK_LENGTH} 0 0" size="0.03" mass="0"/>
      <site name="link_pin" pos="{PIN_LINK} 0 0"/>
    </body>
  </worldbody>
  {tendon}
  <actuator>{actuator}</actuator>
</mujoco>""")


def _bind(spec: mujoco.MjSpec, actuator: str, offset_from_length: float | None = None, prm=PRM, qpos=None):
    hydromj.make_force_actuators(spec, [actuator])
    model = spec.compile()
    data = mujoco.MjData(model)
    if qpos is not None:
        data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    offset = 0.0 if offset_from_length is None else float(data.actuator_length[0]) - offset_from_length
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder(actuator, prm, stroke_offset=offset)])
    return model, data, cylinders


@pytest.mark.parametrize("theta", [0.0, 30.0, 90.0])
def test_static_balance_on_an_incline_holds_the_weight(theta):
    """Reset: A1 P1 - A2 P2 = m g sin(theta) with P1 + P2 = Ps; 10 s at rest then drifts < 0.1 mm."""
    model, data, cylinders = _bind(_incline(theta), "lift", qpos=[0.3])
    force = cylinders.reset(data)
    weight = 40.0 * G * math.sin(math.radians(theta))
    assert_allclose(force, [[weight]], rtol=1e-9, atol=1e-9)
    p1, p2 = cylinders.pressures()[0, 0]
    assert_allclose(A1 * p1 - A2 * p2, weight, rtol=1e-9, atol=1e-6)
    assert_allclose(p1 + p2, PS, rtol=1e-12)
    assert_allclose(cylinders.effective_mass(data), [[40.0]], rtol=1e-9)
    y0 = cylinders.strokes(data).copy()
    stroke, _ = cylinders.step(data, y0[0], n_steps=10_000)
    assert np.abs(stroke - y0).max() < 1e-4


def test_without_the_balance_a_vertical_ram_sags():
    """The same vertical ram started at P1 = P2 balance of no load moves (so the test above is not vacuous)."""
    model, data, cylinders = _bind(_incline(90.0), "lift", qpos=[0.3])
    cylinders.reset(data)
    p = PS * A2 / (A1 + A2)
    cylinders.states[0, 0, :2] = [p, PS - p]
    data.ctrl[:] = 0.0
    y0 = cylinders.strokes(data).copy()
    stroke, _ = cylinders.step(data, y0[0], n_steps=2000)
    assert np.abs(stroke - y0).max() > 1e-4


def test_ramp_up_a_vertical_incline_matches_the_loaded_closed_form():
    """Lifting at constant speed: the steady opening and speed obey the steady state with load -m g."""
    model, data, cylinders = _bind(_incline(90.0), "lift", qpos=[0.05])
    cylinders.reset(data)
    speed, dt = 0.08, model.opt.timestep
    t = np.arange(3000) * dt
    refs = (0.05 + speed * t)[:, None, None]
    stroke, _ = cylinders.step(data, refs)
    v_sim = (stroke[-1, 0, 0] - stroke[-201, 0, 0]) / (200 * dt)
    xv = cylinders.states[0, 0, servo.XV]
    # Same steady state as test_hydraulics, with b = 350 N s/m and the weight against the extension.
    assert_allclose(v_sim, closed_form_steady_state(xv, load=-40.0 * G)[0], rtol=1e-4)
    assert_allclose(v_sim, speed, rtol=1e-4)
    unloaded = closed_form_steady_state(xv)[0]
    assert unloaded > 1.02 * v_sim, "the weight slows the ram measurably"


def _moment_arm(angle: float) -> float:
    """Distance from the hinge to the cylinder's line at link angle ``angle`` (tendon case), by geometry."""
    pin = PIN_LINK * np.array([math.cos(angle), 0.0, math.sin(angle)])
    line = pin - PIN_GROUND
    return float(np.linalg.norm(np.cross(-PIN_GROUND, line)) / np.linalg.norm(line))


@pytest.mark.parametrize("angle_deg", [-20.0, 10.0, 35.0])
def test_link_on_a_tendon_cylinder_holds_still_against_gravity(angle_deg):
    """Torque balance about the hinge: f r = m g (L / 2) cos(angle); I / r^2 reflected; 10 s still."""
    angle = math.radians(angle_deg)
    model, data, cylinders = _bind(_link("tendon"), "cylinder", offset_from_length=0.3, qpos=[angle])
    force = cylinders.reset(data)[0, 0]
    r = _moment_arm(angle)
    # Positive cylinder force pushes the pins apart (the tendon's length grows): it lifts the link.
    assert_allclose(force, LINK_MASS * G * 0.5 * LINK_LENGTH * math.cos(angle) / r, rtol=1e-6)
    inertia = LINK_MASS * LINK_LENGTH**2 / 3 + 0.02  # the rod about its end, plus the joint's armature
    assert_allclose(cylinders.effective_mass(data)[0, 0], inertia / r**2, rtol=1e-9)
    y0 = cylinders.strokes(data).copy()
    assert_allclose(y0, 0.3, atol=1e-12)
    stroke, _ = cylinders.step(data, y0[0], n_steps=20_000)  # 10 s at 0.5 ms
    assert np.abs(stroke - y0).max() < 1e-4
    assert abs(data.qpos[0] - angle) < 1e-4


def test_slider_crank_cylinder_holds_still_and_moves_on_command():
    """MuJoCo's slider-crank transmission: balance from its own moment arm, then a stroke step."""
    model, data, cylinders = _bind(_link("slider_crank"), "cylinder", offset_from_length=0.3, qpos=[0.2])
    force = cylinders.reset(data)[0, 0]
    torque = LINK_MASS * G * 0.5 * LINK_LENGTH * math.cos(0.2)
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    assert_allclose(force * moment[0, 0], torque, rtol=1e-9)
    y0 = cylinders.strokes(data).copy()
    stroke, _ = cylinders.step(data, y0[0], n_steps=4000)
    assert np.abs(stroke - y0).max() < 1e-4
    stroke, _ = cylinders.step(data, y0[0] + 0.02, n_steps=8000)  # a 20 mm step
    # Through the crank the loop is lightly damped: it rings around the new stroke (+/- 2 mm after 2 s).
    assert_allclose(stroke[-4000:].mean(), y0 + 0.02, atol=5e-4)
    assert np.abs(stroke[-4000:] - y0 - 0.02).max() < 3e-3
    assert abs(data.qpos[0] - 0.2) > 1e-3, "the link turned"


def test_make_force_actuators_and_the_checks():
    spec = _incline(30.0)
    model = spec.compile()
    with pytest.raises(ValueError, match="make_force_actuators"):
        hydromj.HydraulicCylinders(model, [hydromj.Cylinder("lift", PRM)])
    with pytest.raises(ValueError, match="nope.*lift"):
        hydromj.HydraulicCylinders(model, [hydromj.Cylinder("nope", PRM)])
    with pytest.raises(ValueError, match="actuators: lift"):
        hydromj.make_force_actuators(spec, ["nope"])
    hydromj.make_force_actuators(spec, ["lift"])
    model = spec.compile()
    assert model.actuator_gainprm[0, 0] == 1.0 and not model.actuator_biasprm[0].any()
    data = mujoco.MjData(model)
    data.ctrl[0] = 123.0
    mujoco.mj_forward(model, data)
    assert data.actuator_force[0] == 123.0  # the control is the force


def test_the_example_runs(tmp_path):
    """examples/attach_cylinders.py: a two-link arm nobody wrote for hydromj holds still, moves, plots."""
    import subprocess
    import sys

    example = Path(__file__).resolve().parents[1] / "examples" / "attach_cylinders.py"
    proc = subprocess.run(
        [sys.executable, str(example), "--out", str(tmp_path / "arm.png"), "--seconds", "3"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "arm.png").stat().st_size > 20_000
    drift = float(proc.stdout.split("tip moved ")[1].split(" mm")[0])
    assert drift < 0.1


# ------------------------------------------------------------- the component guards itself


def _slide(mass: float, timestep: float, stops: bool = True) -> mujoco.MjModel:
    """A horizontal rod of ``mass`` on a slide joint, with stiff end stops at [0, 0.61] m or none at all."""
    limits = 'range="0 0.61" solreflimit="0.002 1" solimplimit="0.99 0.999 0.001"' if stops else 'limited="false"'
    spec = mujoco.MjSpec.from_string(f"""
<mujoco>
  <option timestep="{timestep}"><flag contact="disable" gravity="disable"/></option>
  <worldbody>
    <body name="rod">
      <joint name="slide" type="slide" axis="1 0 0" damping="350" {limits}/>
      <geom type="box" size="0.05 0.05 0.05" mass="{mass}"/>
    </body>
  </worldbody>
  <actuator><general name="ram" joint="slide"/></actuator>
</mujoco>""")
    hydromj.make_force_actuators(spec, ["ram"])
    return spec.compile()


def _stable_limit(mass: float) -> float:
    """Closed form: omega_max dt <= 2, omega_max the faster of the oil column at the cap end and the spool."""
    v1, v2 = PRM.line_volume, PRM.annulus_area * PRM.stroke + PRM.line_volume
    oil = math.sqrt(PRM.bulk_modulus * (A1**2 / v1 + A2**2 / v2) / mass)
    return 2.0 / max(oil, PRM.spool_natural_frequency)


def test_a_timestep_past_the_stable_limit_is_refused_when_built_reset_or_changed():
    limit = _stable_limit(20.0)
    assert 1.85e-3 < limit < 1.95e-3  # 20 kg: 1.897 ms
    with pytest.raises(ValueError, match=rf"cylinder 'ram': timestep 0.002 s is past its stable limit {limit:.4g} s"):
        hydromj.HydraulicCylinders(_slide(20.0, 0.002), [hydromj.Cylinder("ram", PRM)])
    model = _slide(20.0, 0.0018)  # just inside: accepted, and the limit reported is the closed form's
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)])
    data = mujoco.MjData(model)
    data.qpos[0] = 0.3
    cylinders.reset(data)
    assert_allclose(cylinders.max_stable_timestep(data), limit, rtol=1e-9)
    cylinders.step(data, [[0.3]], n_steps=10)
    model.opt.timestep = 0.002  # changed after the build: the next step refuses it
    with pytest.raises(ValueError, match="past its stable limit"):
        cylinders.step(data, [[0.3]])
    with pytest.raises(ValueError, match="past its stable limit"):
        cylinders.reset(data)
    # The explicit opt-out builds, resets and steps at the unstable step.
    unchecked = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)], check_timestep=False)
    unchecked.reset(data)
    unchecked.step(data, [[0.3]], n_steps=10)


def test_a_blow_up_stops_with_the_cylinder_and_time_instead_of_garbage():
    """At 3 ms (1.6x the limit, checks off) the oil column diverges: step raises before MuJoCo gets the force."""
    model = _slide(20.0, 0.003, stops=False)
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)], check_timestep=False)
    data = mujoco.MjData(model)
    data.qpos[0] = 0.24
    cylinders.reset(data)
    t = np.arange(3000) * 0.003
    with pytest.raises(hydromj.SimulationDiverged, match=r"cylinder 'ram' of rig 0 at t=0\.\d+ s: ") as err:
        cylinders.step(data, (0.24 + 0.2 * np.sin(0.5 * np.pi * t))[:, None, None])
    assert err.value.cylinder == "ram" and err.value.rig == 0 and 0 < err.value.step < 3000
    assert "\n" not in str(err.value)
    # The same model at 1 ms runs the 9 s sine through without a complaint.
    stable = _slide(20.0, 0.001, stops=False)
    cylinders = hydromj.HydraulicCylinders(stable, [hydromj.Cylinder("ram", PRM)])
    data = mujoco.MjData(stable)
    data.qpos[0] = 0.24
    cylinders.reset(data)
    t = np.arange(9000) * 0.001
    stroke, _ = cylinders.step(data, (0.24 + 0.2 * np.sin(0.5 * np.pi * t))[:, None, None])
    assert np.isfinite(cylinders.states).all() and 0.0 < stroke.min() < stroke.max() < 0.61


@pytest.mark.parametrize(
    "overtravel, reason",
    [
        (0.02, "the stroke left \\[0, L\\]"),
        pytest.param(
            1.0,
            "a chamber volume became non-positive",
            marks=pytest.mark.xfail(
                strict=True,
                reason="known limitation: past its stroke the rod chamber's oil (V = A2 (L - y) + V_line -> 0) "
                "outruns the 1 ms step and RK4 holds it in a spurious equilibrium at y = 0.657 m, P2 = 12.4 MPa, "
                "before the volume reaches 0 (no dynamic stiff-mode check yet)",
            ),
        ),
    ],
)
def test_a_rod_past_its_end_stop_stops_the_step_but_a_stop_that_holds_does_not(overtravel, reason):
    """A reference far past the stroke: stiff stops hold the rod; with no stop it runs out and step says so."""
    for stops in (False,):
        model = _slide(10.0, 0.001, stops=stops)
        cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)], overtravel=overtravel)
        data = mujoco.MjData(model)
        data.qpos[0] = 0.3
        cylinders.reset(data)
        with pytest.raises(hydromj.SimulationDiverged, match=f"cylinder 'ram' of rig 0 at t=0.\\d+ s: {reason}") as err:
            cylinders.step(data, [[1.0]], n_steps=3000)
        y = float(data.actuator_length[0])
        if overtravel < 1.0:
            assert PRM.stroke + overtravel < y < PRM.stroke + overtravel + 0.01  # caught on the step it crossed
        else:  # the rod chamber's volume A2 (L - y) + V_line reaches 0 at y = L + V_line / A2
            assert y >= PRM.stroke + PRM.line_volume / A2 - 0.01
        assert err.value.step > 0
    model = _slide(10.0, 0.001, stops=True)
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)])
    data = mujoco.MjData(model)
    data.qpos[0] = 0.3
    cylinders.reset(data)
    stroke, _ = cylinders.step(data, [[1.0]], n_steps=3000)
    assert PRM.stroke - 1e-3 < stroke[-1, 0, 0] < PRM.stroke + 1e-3  # held at the stop
    with pytest.raises(ValueError, match="overtravel"):
        hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)], overtravel=-1.0)


def _two_link_arm() -> mujoco.MjSpec:
    """A boom and a stick in a vertical plane; the stick's cylinder runs from the ground to the stick.

    The boom cylinder (ground -> boom) turns the shoulder only; the stick
    cylinder (ground -> stick) spans both joints, so the moment matrix is
    triangular, not diagonal, and the static balance must solve with its
    transpose.
    """
    return mujoco.MjSpec.from_string(f"""
<mujoco>
  <option timestep="0.0005" gravity="0 0 -{G}"><flag contact="disable"/></option>
  <default><joint type="hinge" axis="0 -1 0" damping="50" armature="0.05"/></default>
  <worldbody>
    <site name="boom_barrel" pos="0.25 0 -0.35"/>
    <site name="stick_barrel" pos="-0.2 0 0.3"/>
    <body name="boom">
      <joint name="shoulder"/>
      <inertial pos="0.5 0 0" mass="60" diaginertia="0.1 5 5"/>
      <site name="boom_rod" pos="0.4 0 0"/>
      <body name="stick" pos="1 0 0">
        <joint name="elbow"/>
        <inertial pos="0.4 0 0" mass="30" diaginertia="0.05 1.6 1.6"/>
        <site name="stick_rod" pos="0.15 0 0.1"/>
        <site name="tip" pos="0.8 0 0"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="boom_line"><site site="boom_barrel"/><site site="boom_rod"/></spatial>
    <spatial name="stick_line"><site site="stick_barrel"/><site site="stick_rod"/></spatial>
  </tendon>
  <actuator><general name="boom" tendon="boom_line"/><general name="stick" tendon="stick_line"/></actuator>
</mujoco>""")


def test_a_cylinder_that_moves_two_joints_holds_the_arm_still():
    """Static balance through a triangular moment matrix: J^T f = gravity torques, J = dL/dq by finite differences."""
    prm = hydromj.CylinderParameters(
        supply_pressure=10e6,
        piston_area=3.1e-3,
        annulus_area=2.1e-3,
        stroke=0.5,
        line_volume=2e-5,
        proportional_gain=100.0,
    )
    spec = _two_link_arm()
    hydromj.make_force_actuators(spec, ["boom", "stick"])
    model = spec.compile()
    data = mujoco.MjData(model)
    q = np.array([0.3, -1.2])  # shoulder up 17 degrees, elbow down 69 degrees (axis -y: positive lifts)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    lengths = data.actuator_length.copy()
    cylinders = hydromj.HydraulicCylinders(
        model,
        [
            hydromj.Cylinder(name, prm, stroke_offset=float(length) - 0.25)
            for name, length in zip(("boom", "stick"), lengths)
        ],
    )
    force = cylinders.reset(data)[0]
    # Independent statics: moment arms dL_i/dq_j by central differences of the pin distances ...
    jac = np.empty((2, 2))
    probe = mujoco.MjData(model)
    for j in range(2):
        lengths_at = []
        for h in (1e-6, -1e-6):
            probe.qpos[:] = q + h * np.eye(2)[j]
            mujoco.mj_forward(model, probe)
            lengths_at.append(probe.ten_length.copy())
        jac[:, j] = (lengths_at[0] - lengths_at[1]) / 2e-6
    assert abs(jac[0, 1]) < 1e-9 and abs(jac[1, 0]) > 0.1 and abs(jac[1, 1]) > 0.03  # triangular
    # ... and the gravity torques of the two centres of mass about each joint (axis -y: torque = g x-lever * m).
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    tau = np.array([G * (60 * 0.5 * c1 + 30 * (1.0 * c1 + 0.4 * c12)), G * 30 * 0.4 * c12])
    assert_allclose(jac.T @ force, tau, rtol=1e-6)  # the cylinders carry the weight exactly
    tip = data.site("tip").xpos.copy()
    y0 = cylinders.strokes(data)[0].copy()
    cylinders.step(data, y0, n_steps=4000)  # 2 s held
    assert np.linalg.norm(data.site("tip").xpos - tip) < 1e-4
    # Without the transpose the stick would push the boom: the same forces do not hold it.
    assert np.abs(jac @ force - tau).max() > 10.0


def test_a_nan_state_stops_the_step_before_mujoco_gets_its_force():
    """A non-finite chamber pressure makes the force NaN: step names the fault on that step and MuJoCo's data
    (its control, its state, its clock) never sees it."""
    model = _slide(20.0, 0.001)
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", PRM)])
    data = mujoco.MjData(model)
    data.qpos[0] = 0.3
    cylinders.reset(data)
    cylinders.step(data, [[0.3]], n_steps=10)
    ctrl, qpos, qvel, t = data.ctrl.copy(), data.qpos.copy(), data.qvel.copy(), float(data.time)
    cylinders.states[0, 0, servo.P1] = np.nan
    with pytest.raises(hydromj.SimulationDiverged, match="a state became non-finite") as err:
        cylinders.step(data, [[0.3]], n_steps=10)
    assert err.value.step == 0 and err.value.cylinder == "ram"
    assert np.array_equal(data.ctrl, ctrl) and np.array_equal(data.qpos, qpos) and np.array_equal(data.qvel, qvel)
    assert data.time == t


def test_use_parameters_refuses_what_the_model_was_built_with():
    """MuJoCo's damping holds the viscous seal friction of the build: another value would be silently ignored."""
    prm = hydromj.CylinderParameters(viscous_friction=200.0)
    model = _slide(20.0, 0.001)
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("ram", prm)])
    assert model.dof_damping[0] == pytest.approx(350.0 + 200.0)
    for changed in ({"viscous_friction": 900.0}, {"viscous_friction": 0.0}, {"control_period": 0.002}):
        (key,) = changed
        with pytest.raises(ValueError, match=rf"ram\.{key}: fixed when the model was built"):
            cylinders.use_parameters([[dataclasses.replace(prm, **changed)]])
    cylinders.use_parameters([[dataclasses.replace(prm, spool_gain=2 * prm.spool_gain)]])  # anything else may change
    assert model.dof_damping[0] == pytest.approx(350.0 + 200.0)


def test_seal_friction_on_a_tendon_is_coulomb_plus_viscous():
    """A cylinder on a tendon along a slide (damping 350 N s/m) extending steadily at v: its force is
    F_c + (350 + b_s) v, as on the joint itself (the seal's viscous part in the tendon's damping)."""
    v, f_c, b_s = 0.05, 400.0, 200.0
    spec = tendon_slide_spec()
    hydromj.make_force_actuators(spec, ["cyl"])
    model = spec.compile()
    data = mujoco.MjData(model)
    prm = hydromj.CylinderParameters(coulomb_friction=f_c, viscous_friction=b_s)
    cylinders = hydromj.HydraulicCylinders(model, [hydromj.Cylinder("cyl", prm)])
    cylinders.reset(data)
    t = np.arange(3000) * 1e-3
    stroke, _ = cylinders.step(data, (0.3 + v * t)[:, None, None])
    assert_allclose(np.gradient(stroke[:, 0, 0], 1e-3)[2000:], v, rtol=1e-3)
    assert cylinders.forces()[0, 0] == pytest.approx(f_c + (350.0 + b_s) * v, rel=1e-3)
