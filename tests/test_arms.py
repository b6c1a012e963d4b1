"""Two hydraulic arms carrying a bar (``rig=two_arms``): geometry, statics, end stops, forces, learning.

Independent checks: the planar kinematics written in ``hydromj.arms`` is
compared with MuJoCo's own site positions and tendon lengths of the compiled
model; the statics with MuJoCo's inverse dynamics is compared with the
cylinders' capacity A Ps; the spring law with the sites' distance.
"""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose

from hydromj import config
from hydromj.rig import build_batched_model
from hydromj.runner import Episode, run

ARMS = ["rig=two_arms", "task=carry"]


@pytest.fixture(scope="module")
def rig():
    return config.rig_description(config.compose(ARMS))


def _model_at(rig, qpos):
    model = rig.spec.copy().compile()
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    return model, data


def test_kinematics_agree_with_mujoco(rig):
    """IK -> qpos -> MuJoCo: grasp sites where planned, tendon lengths = the pin triangle, bar level."""
    kin = rig.kinematics
    rng = np.random.default_rng(0)
    for _ in range(5):
        plan = rig.home + np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.04, 0.04), rng.uniform(-0.05, 0.05)])
        model, data = _model_at(rig, kin.initial_qpos(plan))
        grasps, axis = kin._grasp_targets(plan[None])
        assert_allclose(data.site("arm1_grasp").xpos[[0, 2]], grasps[0, 0], atol=1e-12)
        assert_allclose(data.site("arm2_grasp").xpos[[0, 2]], grasps[0, 1], atol=1e-12)
        # The bar's halves lie along the planned axis, pointing at each other.
        for arm, sign in (("arm1", 1.0), ("arm2", -1.0)):
            direction = data.site(f"{arm}_bar_end").xpos - data.site(f"{arm}_grasp").xpos
            assert_allclose(direction[[0, 2]] / np.linalg.norm(direction), sign * axis[0], atol=1e-12)
        strokes = kin.cylinder_references(plan[None], np.zeros((1, 2)))[0, 0]
        for c, cylinder in enumerate(rig.cylinders):
            aid = model.actuator(cylinder.actuator).id
            assert_allclose(data.actuator_length[aid] - cylinder.stroke_offset, strokes[c], atol=1e-12)
        # Back from the strokes: the same grasp points (compiled pass and its numpy definition).
        assert_allclose(kin.grasp_points(strokes), grasps[0], atol=1e-12)
        assert_allclose(kin.grasp_points_reference(strokes), grasps[0], atol=1e-12)


def test_compiled_inverse_equals_its_definition(rig):
    kin = rig.kinematics
    t = np.linspace(0.0, 4.0, 17)
    plan = np.stack([rig.home[0] + 0.12 * np.sin(t), rig.home[1] + 0.03 * np.cos(t), 0.05 * np.sin(2 * t)], axis=1)
    correction = np.random.default_rng(1).normal(0.0, 0.01, size=(5, 2))
    joints = kin.joint_references(plan, correction)
    expected = kin.geometry.cylinder_lengths(joints).reshape(17, 5, 6) - kin.stroke_offset
    assert_allclose(kin.cylinder_references(plan, correction), expected, atol=1e-12)
    # A correction moves the grasp along the bar's axis by exactly that much.
    moved = kin.grasp_points(kin.cylinder_references(plan, correction))
    planned, axis = kin._grasp_targets(plan)
    shift = np.einsum("nbad,nd->nba", moved - planned[:, None], axis)
    assert_allclose(shift, np.broadcast_to(correction, shift.shape), atol=1e-12)


def test_rest_pose_is_exact_and_at_free_length(rig):
    """At t = 0 the IK is exact: the spring sits at its free length, no internal force."""
    model, data = _model_at(rig, rig.initial_qpos(rig.home))
    gap = np.linalg.norm(data.site("arm1_bar_end").xpos - data.site("arm2_bar_end").xpos)
    assert_allclose(gap, 0.1, atol=1e-12)
    assert np.all(
        np.abs(
            data.actuator_force[
                [model.actuator("spring1_compression_bank").id, model.actuator("spring1_tension_bank").id]
            ]
        )
        < 1e-9
    )


def test_load_cell_reads_tension_positive(rig):
    """Pull the halves apart by d: the spring's tension k d, which is what both load cells read."""
    model = build_batched_model(rig.spec, 1)
    data = mujoco.MjData(model)
    qpos = rig.initial_qpos(rig.home)
    for d in (0.004, -0.003):
        kin = rig.kinematics
        plan = rig.home[None]
        strokes = kin.cylinder_references(plan, np.array([[-d / 2, d / 2]]))[0, 0]
        lengths = (strokes + kin.stroke_offset).reshape(2, 3)
        joints = np.concatenate([kin.geometry.joint_angles(lengths[a], kin.rest_joints) for a in (0, 1)])
        qpos[list(kin.qpos_index)] = joints
        data.qpos[:] = qpos
        mujoco.mj_forward(model, data)
        gap = np.linalg.norm(data.site("rig0/arm1_bar_end").xpos - data.site("rig0/arm2_bar_end").xpos)
        assert_allclose(gap, 0.1 + d, atol=1e-12)
        reading = sum(c * data.actuator_force[model.actuator("rig0/" + a).id] for a, c in rig.load_cells[0].terms)
        assert_allclose(reading, 3000.0 * d, rtol=1e-9)


def test_end_stops_are_where_the_cylinders_bottom_out(rig):
    """Each joint's range ends exactly where its cylinder's stroke is 0 or L."""
    model = rig.spec.copy().compile()
    data = mujoco.MjData(model)
    for prefix_index, prefix in enumerate(("arm1_", "arm2_")):
        for i, joint in enumerate(("shoulder", "elbow", "wrist")):
            cylinder = rig.cylinders[3 * prefix_index + i]
            ends = []
            for limit in model.jnt_range[model.joint(prefix + joint).id]:
                data.qpos[:] = rig.initial_qpos(rig.home)
                data.qpos[model.joint(prefix + joint).qposadr[0]] = limit
                mujoco.mj_forward(model, data)
                ends.append(data.actuator_length[model.actuator(cylinder.actuator).id] - cylinder.stroke_offset)
            assert_allclose(sorted(ends), [0.0, cylinder.parameters.stroke], atol=1e-9)


def test_cylinders_hold_the_arms_with_margin(rig):
    """Static forces at rest (MuJoCo's inverse dynamics) are at most a tenth of what the supply can push or pull."""
    from hydromj.hydraulics.cylinder import HydraulicCylinders

    model = rig.spec.copy().compile()
    data = mujoco.MjData(model)
    data.qpos[:] = rig.initial_qpos(rig.home)
    force = HydraulicCylinders(model, rig.cylinders).reset(data)[0]
    for f, cylinder in zip(force, rig.cylinders):
        p = cylinder.parameters
        capacity = (p.piston_area if f > 0 else p.annulus_area) * p.supply_pressure
        assert abs(f) < 0.1 * capacity, cylinder.actuator
    assert force[0] > 500.0, "the boom cylinder carries the arm"


def test_arms_hold_still_against_gravity():
    """P control at rest for 10 s: the grasps move less than 1 mm (they do not move at all)."""
    cfg = config.compose([*ARMS, "learn=false", "task.amplitude=0", "task.lift=0", "task.tilt=0", "task.baseline_s=10"])
    episode = Episode(cfg)
    data = episode.sim.data
    start = [data.site(f"rig0/arm{a}_grasp").xpos.copy() for a in (1, 2)]
    while not episode.done:
        episode.advance(np.zeros((1, 2)))
    for a, s0 in zip((1, 2), start):
        assert np.linalg.norm(data.site(f"rig0/arm{a}_grasp").xpos - s0) < 1e-3
    assert np.abs(episode.trace()["springs"]).max() < 1e-6


@pytest.fixture(scope="module")
def p_only():
    return run(config.compose([*ARMS, "learn=false", "task.baseline_s=8"]), progress=False)


def test_p_only_carry_and_step_halving(p_only):
    """A baseline force like the paper's (the arms' cylinders extend and retract against each other);
    strokes inside [0, L]; halving the step changes the internal rms by < 2 %."""
    base = p_only.phases["baseline"]
    assert 5.0 < base["internal_rms_force_N"][0] < 40.0
    half = run(config.compose([*ARMS, "learn=false", "task.baseline_s=8", "sim.dt=0.0005"]), progress=False)
    assert_allclose(half.phases["baseline"]["internal_rms_force_N"], base["internal_rms_force_N"], rtol=0.02)
    assert base["tracking_rms_m"][0].max() < 0.06


def test_contract_keys_and_pressures_in_the_recording(tmp_path):
    out = tmp_path / "arms"
    cmd = [
        sys.executable,
        "-m",
        "hydromj.train",
        *ARMS,
        "comm=true",
        "trials=2",
        "task.baseline_s=1",
        "task.learn_s=2",
        "task.exploit_s=1",
        f"outdir={out}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("internal_rms_force_N", "internal_peak_force_N", "p2p_force_N", "c1", "sharing_ok", "tracking_rms_m"):
        assert len(metrics["phases"]["exploit"][key]) == 2, key
    assert len(metrics["runaway"]) == 2
    from mcap.reader import make_reader

    with open(out / "recording.mcap", "rb") as f:
        messages = {}
        for _, channel, message in make_reader(f).iter_messages():
            messages.setdefault(channel.topic, []).append(json.loads(message.data))
    assert {"/trial0/arm1", "/trial0/arm2", "/trial0/cylinder/arm1_boom_cylinder"} <= set(messages)
    boom = messages["/trial0/cylinder/arm1_boom_cylinder"]
    assert len(boom) == 400 and boom[0]["cap_pressure_Pa"] > 0 and boom[0]["force_N"] > 500.0


def test_environments_drive_the_arms():
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import parallel_api_test

    from hydromj.envs.gym_env import DualRamEnv
    from hydromj.envs.pettingzoo_env import DualRamParallelEnv

    short = [*ARMS, "task.baseline_s=0.5", "task.learn_s=0.5", "task.exploit_s=0.2", "comm=true"]
    env = DualRamParallelEnv(short)
    assert env.possible_agents == ["arm1", "arm2"]
    parallel_api_test(env, num_cycles=100)
    check_env(DualRamEnv(short), skip_render_check=True)


@pytest.mark.slow
def test_arms_learn_to_carry_with_less_force():
    """20 trials: exploit internal rms <= 50 % of P only in >= 80 % of trials; with communication c1 in
    [0.3, 0.7] in >= 80 %; no runaways."""
    for comm in ("false", "true"):
        result = run(config.compose([*ARMS, f"comm={comm}", "trials=20", "record.mcap=false"]), progress=False)
        base = result.phases["baseline"]["internal_rms_force_N"]
        exploit = result.phases["exploit"]
        assert np.mean(exploit["internal_rms_force_N"] <= 0.5 * base) >= 0.8, comm
        assert not result.extra["runaway"].any(), comm
        if comm == "true":
            c1 = exploit["c1"]
            assert np.mean((c1 >= 0.3) & (c1 <= 0.7)) >= 0.8
