"""The MuJoCo side: rig.xml, batched models, load cell, mounting, mj_step binding.

Expected values come from the rig's geometry as documented (ram 1 base at
x = 0 extending +x, ram 2 base at x = 0.60 m extending -x, so x1 = y1 and
x2 = 0.60 - y2), from Table 1 of the paper, and from symmetry arguments; none
from earlier runs of the code under test.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np
import pytest
from numpy.testing import assert_allclose
from support import X0_RAM2, paper_rig, paper_simulator, reset_at, shipped_stroke

from hydromj import config, mujoco_c, paths
from hydromj.hydraulics import servo
from hydromj.hydraulics.cylinder import HydraulicCylinders
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.rig import build_batched_model

PRM = CylinderParameters()
K_OBJ, L_OBJ = 3000.0, 0.12  # Sec. 4.1
DT = 1e-3
OMEGA = 2 * np.pi * 0.25


def sine_abs(t, amplitude=0.2, offsets=(0.24, 0.36)):
    """Paper Eqs. 11-12, absolute references (T, 2) [m]."""
    return amplitude * np.sin(OMEGA * np.asarray(t))[:, None] + np.asarray(offsets)[None, :]


def make_spec(k=K_OBJ, l=L_OBJ):
    return paper_rig(k, l).spec


def make_sim(n_rigs=1, k=K_OBJ, directions=None):
    return paper_simulator(n_rigs, k=k, directions=directions)


def object_force(model, data, prefix=""):
    """Sum of the two spring banks' force sensors [N] (the load cell of rig.xml)."""
    return sum(data.sensor(prefix + f"spring1_{bank}_force").data[0] for bank in ("compression", "tension"))


# --------------------------------------------------------------------------- 5


def test_rig_xml_compiles_alone_and_is_fully_named():
    model = mujoco.MjModel.from_xml_path(str(paths.rig_xml()))
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home") >= 0
    assert model.ncam >= 2
    counts = {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_SENSOR: model.nsensor,
        mujoco.mjtObj.mjOBJ_CAMERA: model.ncam,
        mujoco.mjtObj.mjOBJ_TENDON: model.ntendon,
        mujoco.mjtObj.mjOBJ_LIGHT: model.nlight,
        mujoco.mjtObj.mjOBJ_KEY: model.nkey,
    }
    for kind, n in counts.items():
        for i in range(n):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"
    assert model.njnt == 2 and model.ntendon == 2  # spring1_length (physics) + spring1 (visual)


def test_rig_xml_rigid_body_values_match_table1():
    model = mujoco.MjModel.from_xml_path(str(paths.rig_xml()))
    for k in (1, 2):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"ram{k}_stroke")
        body = model.jnt_bodyid[jid]
        assert model.jnt_type[jid] == mujoco.mjtJoint.mjJNT_SLIDE
        assert_allclose(model.body_subtreemass[body], 10.0, rtol=1e-12)  # m, Table 1
        assert_allclose(model.dof_damping[model.jnt_dofadr[jid]], 350.0, rtol=1e-12)  # b, Table 1
        assert_allclose(model.jnt_range[jid], [0.0, 0.61], rtol=1e-12)  # L, Table 1
        assert model.jnt_limited[jid]


def test_home_keyframe_is_sine_start_at_free_length():
    """home = rest at x1 = 0.24, x2 = 0.36 (Eqs. 11-12 at t = 0): y = (0.24, 0.24), F = 0."""
    model = mujoco.MjModel.from_xml_path(str(paths.rig_xml()))
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    assert_allclose(data.qpos, shipped_stroke([0.24, 0.36]), atol=1e-12)
    assert_allclose(object_force(model, data), 0.0, atol=1e-9)
    ends = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"ram{k}_end") for k in (1, 2)]
    assert_allclose(data.site_xpos[ends, 0], [0.24, 0.36], atol=1e-12)


def test_built_rig_is_rig_xml():
    """The builder's two-ram rig is rig.xml: same bodies, masses, damping, ranges, mounting, object."""
    shipped = mujoco.MjModel.from_xml_path(str(paths.rig_xml()))
    built = make_spec().compile()
    for field in (
        "body_mass",
        "body_inertia",
        "body_ipos",
        "dof_damping",
        "jnt_range",
        "jnt_axis",
        "body_pos",
        "body_quat",
        "actuator_gear",
        "tendon_length0" if hasattr(shipped, "tendon_length0") else "body_mass",
    ):
        assert_allclose(getattr(built, field), getattr(shipped, field), rtol=0, atol=1e-15, err_msg=field)
    for model in (shipped, built):
        data = mujoco.MjData(model)
        data.qpos[:] = [0.21, 0.25]
        mujoco.mj_forward(model, data)
        x1, x2 = 0.21, X0_RAM2 - 0.25
        assert_allclose(object_force(model, data), K_OBJ * (x2 - x1 - L_OBJ), rtol=1e-12)


def test_batched_kinematics_are_the_per_ram_formulas_element_by_element():
    """x = base_x + direction y and its inverse, for every rig and step of a batch: the same numbers as
    the formulas applied ram by ram (the batched arrays run as one loop: ``tile_rigs``)."""
    kin = paper_rig().kinematics
    rng = np.random.default_rng(7)
    n, n_rigs = 4, 3
    plan = rng.uniform(0.1, 0.5, (n, 2))
    correction = rng.uniform(-0.01, 0.01, (n_rigs, 2))
    strokes = rng.uniform(0.0, 0.4, (n, n_rigs, 2))
    expect_refs = np.empty((n, n_rigs, 2))
    expect_x = np.empty((n, n_rigs, 2))
    for t in range(n):
        for b in range(n_rigs):
            for i in range(2):
                expect_refs[t, b, i] = ((plan[t, i] + correction[b, i]) - kin.base_x[i]) * kin.direction[i]
                expect_x[t, b, i] = kin.base_x[i] + kin.direction[i] * strokes[t, b, i]
    np.testing.assert_array_equal(kin.cylinder_references(plan, correction), expect_refs)
    position, distance = kin.measure(plan, strokes)
    np.testing.assert_array_equal(position, expect_x)
    np.testing.assert_array_equal(distance, np.abs(plan[:, None, :] - expect_x))
    np.testing.assert_array_equal(kin.to_cylinder(expect_x), (expect_x - kin.base_x) * kin.direction)
    np.testing.assert_array_equal(kin.to_task(strokes[0, 0]), expect_x[0, 0])  # one rig's (N,)
    assert_allclose(kin.to_cylinder(kin.to_task(strokes)), strokes, atol=1e-15)


def test_kinematics_and_effective_mass_read_off_the_model():
    rig = paper_rig()
    assert_allclose(rig.kinematics.base_x, [0.0, X0_RAM2], atol=1e-12)
    assert_allclose(rig.kinematics.direction, [1.0, -1.0])
    assert_allclose(rig.home, [0.24, 0.36])
    x = np.array([[0.1, 0.5], [0.3, 0.2]])
    assert_allclose(rig.kinematics.to_cylinder(x), shipped_stroke(x), atol=1e-15)
    assert_allclose(rig.kinematics.to_task(shipped_stroke(x)), x, atol=1e-15)
    model = build_batched_model(rig.spec, 1)
    data = mujoco.MjData(model)
    cylinders = HydraulicCylinders(model, rig.cylinders, prefixes=["rig0/"])
    assert_allclose(cylinders.effective_mass(data), [[10.0, 10.0]], rtol=1e-12)  # Table 1's 10 kg
    assert_allclose(model.dof_damping, [350.0, 350.0])


# --------------------------------------------------------------------------- 6


def test_batch_of_100_steps_one_second_without_warnings():
    n_rigs = 100
    sim = make_sim(n_rigs)
    assert sim.model.nq == 2 * n_rigs and sim.model.nu == 4 * n_rigs  # 2 cylinders + 2 spring banks
    reset_at(sim, [0.24, 0.36])
    ref = shipped_stroke(sine_abs(np.arange(1000) * DT))
    force, stroke, _ = sim.step(np.broadcast_to(ref[:, None, :], (1000, n_rigs, 2)))
    force = force[..., 0]
    assert_allclose(sim.data.warning.number, 0, atol=0)
    assert np.isfinite(force).all() and np.isfinite(sim.states).all()
    assert sim.data.ncon == 0
    # Independent rigs with identical inputs behave identically.
    assert_allclose(force, np.broadcast_to(force[:, :1], force.shape), rtol=0, atol=1e-12)
    # And they did something: the baseline force builds up (compressive).
    assert force.min() < -10.0
    # Every rig tracked its reference within a few centimetres.
    assert np.abs(stroke - ref[:, None, :]).max() < 0.05


# --------------------------------------------------------------------------- 7


@pytest.mark.parametrize("k,l", [(K_OBJ, L_OBJ), (5300.0, 0.10)])
def test_load_cell_is_k_times_stretch(k, l):
    """The object force (the banks' sensors) = k (x2 - x1 - l) with x1 = y1, x2 = X0 - y2.

    The nodes rest one free length apart (0.24 and 0.24 + l), and each stroke
    reads 0.24 m there, so ram 2's base is at X0 = 0.48 + l.
    """
    model = build_batched_model(make_spec(k, l), 2)
    data = mujoco.MjData(model)
    x0_ram2 = 0.48 + l

    def jadr(b, r):
        return model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"rig{b}/ram{r}_stroke")]

    configs = [(0.24, 0.24), (0.10, 0.30), (0.05, 0.52), (0.30, 0.20), (0.40, 0.02), (0.0, 0.0)]
    for y1, y2 in configs:
        for b in range(2):
            # Rig 1 gets a different configuration so the sensors cannot be mixed up.
            data.qpos[jadr(b, 1)] = y1 + 0.01 * b
            data.qpos[jadr(b, 2)] = y2
        mujoco.mj_forward(model, data)
        for b in range(2):
            x1 = y1 + 0.01 * b
            x2 = x0_ram2 - y2
            expected = k * (x2 - x1 - l)
            reading = object_force(model, data, f"rig{b}/")
            assert_allclose(reading, expected, rtol=1e-12, atol=1e-9)
            ends = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"rig{b}/ram{r}_end") for r in (1, 2)]
            assert_allclose(data.site_xpos[ends, 0], [x1, x2], atol=1e-12)
            # Tension (F > 0) pulls each rod end along its own extension.
            dofs = [
                model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"rig{b}/ram{r}_stroke")]
                for r in (1, 2)
            ]
            assert_allclose(data.qfrc_actuator[dofs], [expected, expected], rtol=1e-12, atol=1e-9)


# --------------------------------------------------------------------------- 8


def _run_sine(sim, to_stroke, seconds=4.0):
    n = int(round(seconds / DT))
    x_ref = sine_abs(np.arange(n) * DT)
    reset_at(sim, x_ref[0])
    force, stroke, _ = sim.step(to_stroke(x_ref)[:, None, :])
    return force[:, 0, 0], stroke[:, 0]


def test_same_direction_mounting_cancels_the_force():
    """Rams mounted alike see identical servo loops, so the object force vanishes.

    Modified rig: ram 2 extends +x like ram 1, its base where its stroke reads
    0.24 m at node 2 (x = 0.36): x = l = 0.12 m, so x2 = 0.12 + y2 and the sine
    references need y2 = x2_ref - 0.12 = y1_ref (inside the stroke: [0.04, 0.44] m).
    Both rams then run the same loop on the same stroke reference and
    F = k (y2 - y1) stays ~0. The shipped, mirrored mounting (ram 2 retracting
    while ram 1 extends) gives the paper's ~25 N compressive peak.
    """
    same = make_sim(directions=[1, 1])
    assert_allclose(same.rig.kinematics.direction, [1.0, 1.0])
    assert_allclose(same.rig.kinematics.base_x, [0.0, L_OBJ], atol=1e-12)
    data = mujoco.MjData(same.model)
    mujoco.mj_kinematics(same.model, data)
    assert_allclose(data.site("rig0/ram2_end").xpos[0], L_OBJ, atol=1e-12)  # the model agrees

    def same_stroke(x):
        return np.stack([x[:, 0], x[:, 1] - L_OBJ], axis=-1)

    f_same, s_same = _run_sine(same, same_stroke)
    assert (s_same > 0).all() and (s_same < PRM.stroke).all()
    assert np.abs(f_same).max() < 0.05
    # The rams really moved the full sine.
    assert s_same[:, 0].max() - s_same[:, 0].min() > 0.3

    f_mirror, _ = _run_sine(make_sim(), shipped_stroke)
    assert np.abs(f_mirror).max() > 20.0
    assert f_mirror.max() <= 1e-6  # compressive


# --------------------------------------------------------------------------- 9


def test_batched_rigs_equal_separate_runs():
    """3 rigs in one model = 3 one-rig models, to round-off."""
    n = 1500
    t = np.arange(n) * DT
    amplitudes = [0.2, 0.15, 0.1]
    starts = np.array([[0.24, 0.36], [0.23, 0.37], [0.25, 0.355]])  # perturbed, at rest
    refs = np.stack([shipped_stroke(sine_abs(t, a)) for a in amplitudes], axis=1)  # (n, 3, 2)

    batched = make_sim(3)
    reset_at(batched, starts)
    f_b, s_b, _ = batched.step(refs)

    for b in range(3):
        single = make_sim(1)
        reset_at(single, starts[b])
        f_s, s_s, _ = single.step(refs[:, b : b + 1])
        assert_allclose(f_b[:, b], f_s[:, 0], rtol=0, atol=1e-12)
        assert_allclose(s_b[:, b], s_s[:, 0], rtol=0, atol=1e-12)
        assert_allclose(batched.states[b], single.states[0], rtol=1e-12, atol=0)
    # The three rigs really differ (otherwise the comparison proves nothing).
    assert np.abs(f_b[:, 0] - f_b[:, 2]).max() > 1.0


def test_simulator_loop_equals_python_reference_loop():
    """The compiled loop does what its docstring says, index for index.

    Python re-implementation of one step, by names, with ``mujoco.mj_step1`` / ``mj_step2``:
    y from each ram joint after the position stage; from the second step on, RK4 of the
    fluid/spool over the step that just ended with the midpoint stroke, the mean velocity and
    the continuous P loop's command at the midpoint, u = Kp (mean reference - midpoint y)
    clipped to +/- max_command; the force of those pressures into the ram's cylinder
    actuator; the acceleration stage with half of the joints' damping in MuJoCo's implicit
    term; the object force (the banks' forces) after the step.
    """
    sim = make_sim(2)
    starts = np.array([[0.24, 0.36], [0.22, 0.38]])
    reset_at(sim, starts)
    model = sim.model
    data = mujoco.MjData(model)
    data.qpos[:] = sim.data.qpos
    data.ctrl[:] = sim.data.ctrl
    mujoco.mj_forward(model, data)
    states = sim.states.copy()
    params = PRM.packed()
    n = 300
    refs = np.stack([shipped_stroke(sine_abs(np.arange(n) * DT, a)) for a in (0.2, 0.1)], axis=1)
    f_sim, s_sim, springs = sim.step(refs)

    damping = model.dof_damping.copy()
    previous = np.empty((2, 2))
    f_ref = np.empty((n, 2))
    for k in range(n):
        mujoco.mj_step1(model, data)
        for b in range(2):
            for r in range(2):
                joint = model.joint(f"rig{b}/ram{r + 1}_stroke")
                y = data.qpos[joint.qposadr[0]]
                assert y == s_sim[k, b, r]
                if k > 0:
                    y_mid = 0.5 * (previous[b, r] + y)
                    reference = 0.5 * (refs[k - 1, b, r] + refs[k, b, r])
                    u = np.clip(PRM.proportional_gain * (reference - y_mid), -PRM.max_command, PRM.max_command)
                    servo.rk4_ram_step(states[b, r], y_mid, (y - previous[b, r]) / DT, u, params, DT)
                previous[b, r] = y
                data.actuator(f"rig{b}/ram{r + 1}_cylinder").ctrl = (
                    PRM.piston_area * states[b, r, 0] - PRM.annulus_area * states[b, r, 1]
                )
        model.dof_damping[:] = 0.5 * damping
        mujoco.mj_step2(model, data)
        model.dof_damping[:] = damping
        for b in range(2):
            f_ref[k, b] = object_force(model, data, f"rig{b}/")
    assert_allclose(f_sim[..., 0], f_ref, rtol=0, atol=0)
    assert_allclose(f_sim[..., 1], f_ref, rtol=0, atol=0)  # both rams' cells read the object force
    assert_allclose(springs[..., 0], f_ref, rtol=0, atol=0)
    assert_allclose(sim.data.qpos, data.qpos, rtol=0, atol=0)
    assert_allclose(sim.states, states, rtol=0, atol=0)
    assert_allclose(sim.model.dof_damping, damping, rtol=0, atol=0)  # the full damping back after every step


# -------------------------------------------------------------------------- 10

_c_step = mujoco_c.mj_step


@numba.njit(cache=False)
def _numba_steps(model_ptr, data_ptr, n):
    for _ in range(n):
        _c_step(model_ptr, data_ptr)


def test_numba_mj_step_is_bit_identical_to_mujoco():
    model = build_batched_model(make_spec(), 2)
    d_py = mujoco.MjData(model)
    d_nb = mujoco.MjData(model)
    for d in (d_py, d_nb):
        d.qpos[:] = [0.20, 0.30, 0.26, 0.22]
        d.qvel[:] = [0.1, -0.05, 0.0, 0.2]
        d.ctrl[:] = 0.0
        cyl = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"rig{b}/ram{r}_cylinder")
            for b in (0, 1)
            for r in (1, 2)
        ]
        d.ctrl[cyl] = [150.0, -80.0, 40.0, 120.0]
    n = 400
    for _ in range(n):
        mujoco.mj_step(model, d_py)
    _numba_steps(model._address, d_nb._address, n)
    assert d_nb.time == d_py.time
    assert_allclose(d_py.time, n * model.opt.timestep, rtol=1e-12)
    for field in ("qpos", "qvel", "qacc", "sensordata", "actuator_force", "ten_length"):
        assert_allclose(getattr(d_nb, field), getattr(d_py, field), rtol=0, atol=0, err_msg=field)
    assert np.abs(d_py.qpos - [0.20, 0.30, 0.26, 0.22]).max() > 1e-3  # it moved
    assert_allclose(d_nb.warning.number, 0, atol=0)


def test_non_finite_state_names_time_and_rig():
    """Only rig 2 is made unstable (a 7.5 kHz spool at 1 ms steps): the error must say so."""
    from hydromj.simulator import SimulationDiverged

    sim = make_sim(n_rigs=3)
    sim.params[2, :, servo.WV] *= 50.0
    x_ref = sine_abs(np.arange(2000) * DT)
    reset_at(sim, x_ref[0])
    stroke_ref = np.broadcast_to(shipped_stroke(x_ref)[:, None, :], (2000, 3, 2))
    with pytest.raises(SimulationDiverged, match=r"t=\d+\.\d+ s.*rig 2|rig 2.*t=") as err:
        for k in range(0, 2000, 10):
            sim.step(stroke_ref[k : k + 10])
    assert "rig 0" not in str(err.value) and "rig 1" not in str(err.value)


@pytest.mark.parametrize("xml", sorted(p.name for p in paths.assets_dir().glob("*.xml")))
def test_every_model_in_assets_compiles_and_steps_without_warnings(xml):
    """Menagerie's model test: each MJCF compiles, is fully named, and steps 1 s with no warnings."""
    model = mujoco.MjModel.from_xml_path(str(paths.assets_dir() / xml))
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, data)
    assert_allclose(data.warning.number, 0, atol=0)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    for kind, n in (
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
    ):
        assert all(mujoco.mj_id2name(model, kind, i) for i in range(n)), kind.name


def test_built_chain_steps_without_warnings():
    """The N-ram chains built from rig.xml by MjSpec edits step cleanly too."""
    for n in (3, 4, 6):
        sim = paper_simulator(2, n_rams=n)
        reset_at(sim, sim.rig.home)
        t = np.arange(1000) * DT
        ref = sim.rig.kinematics.to_cylinder(0.2 * np.sin(OMEGA * t)[:, None] + sim.rig.home)
        sim.step(np.broadcast_to(ref[:, None, :], (1000, 2, n)))
        assert_allclose(sim.data.warning.number, 0, atol=0)


def test_spring_stability_limit_is_the_two_mass_closed_form():
    """The object's spring between two 10 kg rams: m_eff = m1 m2 / (m1 + m2) = 5 kg, dt < 2 / sqrt(k / m_eff)."""
    from hydromj.rig import spring_timestep_limit

    for k in (3000.0, 5300.0):
        limit, which = spring_timestep_limit(
            config.rig_description(config.compose(["task=sine", f"object.stiffness={k}"]))
        )
        assert limit == pytest.approx(2.0 / math.sqrt(k / 5.0), rel=1e-9)
        assert "5 kg" in which
    # An inner node of a chain carries two springs but each spring still sees its two end masses.
    limit, _ = spring_timestep_limit(config.rig_description(config.compose(["rig=chain", "rig.n_rams=3", "task=sine"])))
    assert limit == pytest.approx(2.0 / math.sqrt(3000.0 / 5.0), rel=1e-9)


def test_a_batch_too_large_for_one_model_is_refused_with_its_size():
    from hydromj.simulator import MAX_BATCH_RIGS, check_batch

    rig = config.rig_description(config.compose(["task=sine"]))
    check_batch(rig, 100)
    with pytest.raises(ValueError, match=rf"trials={MAX_BATCH_RIGS + 1}: at most {MAX_BATCH_RIGS} rigs .* GiB"):
        check_batch(rig, MAX_BATCH_RIGS + 1)


def _one_rig_attached_b_times(rig_spec: mujoco.MjSpec, n_rigs: int) -> mujoco.MjModel:
    """The plain way to batch: attach the rig B times into one world, each in a frame at (0, 0.3 b, 0)."""
    from hydromj.rig import RIG_SPACING_M, _world_like

    rig_spec = rig_spec.copy()
    for key in list(rig_spec.keys):
        rig_spec.delete(key)
    world = _world_like(rig_spec)
    world.modelname = f"{rig_spec.modelname}_x{n_rigs}"
    for b in range(n_rigs):
        world.attach(rig_spec, prefix=f"rig{b}/", frame=world.worldbody.add_frame(pos=[0.0, RIG_SPACING_M * b, 0.0]))
    return world.compile()


@pytest.mark.parametrize(
    "overrides", [["task=sine"], ["task=sine", "rig=chain", "rig.n_rams=3"], ["rig=two_arms", "task=carry"]]
)
def test_the_block_built_batch_is_bit_identical_to_b_attaches(overrides):
    """Every array and name of the model built in decimal blocks equals the one-at-a-time build's."""
    spec = config.rig_description(config.compose(overrides)).spec
    for n_rigs in (1, 3, 10, 11, 123):
        plain, built = _one_rig_attached_b_times(spec, n_rigs), build_batched_model(spec, n_rigs)
        assert built.names == plain.names, n_rigs
        differing = [
            name
            for name in dir(plain)
            if not name.startswith("_")
            and isinstance(getattr(plain, name, None), np.ndarray)
            and not np.array_equal(getattr(plain, name), getattr(built, name), equal_nan=True)
        ]
        assert differing == [], (n_rigs, differing)
    assert mujoco.mj_id2name(built, mujoco.mjtObj.mjOBJ_ACTUATOR, built.nu - 1).startswith("rig122/")


def test_a_thousand_rig_batch_builds_in_one_pass_per_power_of_ten():
    """1000 rigs: 19 decimal blocks (0-9, 10-90, 100-900), each rig's qpos where its joints are."""
    from hydromj.rig import _aligned_decimal_blocks, rig_qpos_addresses

    assert _aligned_decimal_blocks(1000) == [(0, 1)] + [(10 * d, 1) for d in range(1, 10)] + [
        (100 * d, 2) for d in range(1, 10)
    ]
    assert _aligned_decimal_blocks(125)[-6:] == [(110, 1), (120, 0), (121, 0), (122, 0), (123, 0), (124, 0)]
    model = build_batched_model(config.rig_description(config.compose(["task=sine"])).spec, 1000)
    adr = rig_qpos_addresses(model, 1000)
    for b in (0, 7, 99, 100, 999):
        expected = [model.jnt_qposadr[model.joint(f"rig{b}/ram{r}_stroke").id] for r in (1, 2)]
        assert sorted(adr[b]) == sorted(expected), b
    for b in (0, 1, 123, 999):  # each copy in its own place, 0.3 m apart, to the last bit
        assert model.body(f"rig{b}/ram1_mount").pos.tolist() == [0.0, 0.3 * b, 0.0]


def test_sim_dt_is_refused_past_half_the_springs_stable_limit():
    """The springs' bare limit is 2 / sqrt(k / m_eff) (m_eff = 5 kg); the servo loops add their own dynamics,
    so a run needs sim.dt within half of it: k for a bare limit of 1.5 sim.dt is refused, 2.5 sim.dt is not."""
    dt = 1e-3
    stiffness = lambda ratio: 5.0 * (2.0 / (ratio * dt)) ** 2  # noqa: E731  (bare limit = ratio * dt)
    soft = config.compose(["task=sine", f"sim.dt={dt}", f"object.stiffness={stiffness(2.5)}"])
    assert soft.object.stiffness == pytest.approx(stiffness(2.5))
    with pytest.raises(
        config.ConfigError, match=r"object\.stiffness=.*: the object's springs need sim\.dt <= 0\.00075"
    ):
        config.compose(["task=sine", f"sim.dt={dt}", f"object.stiffness={stiffness(1.5)}"])
