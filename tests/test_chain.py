"""N rams on one object (``rig=chain``): geometry, load cells, P-only forces, sharing, the contract.

Independent reasoning used here: in the chain, rams 1 and 3 are mounted alike
and carry the same load (spring 1 pulls ram 1 along its extension with F1,
spring 2 pulls ram 3 against it with F2 = -F1 by the same argument), so they
track identically, e1 = e3, hence F2 = -F1 exactly, the middle cell reads
F1 - F2 = 2 F1, and the ideal corrections dx* = e - mean(e) are
(e1 - e2)/3 x [1, -2, 1]: shares [0.25, 0.5, 0.25].
"""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hydromj import config
from hydromj.rig import build_batched_model
from hydromj.runner import run


def _p_only(n: int, seconds: float = 10.0):
    cfg = config.compose(["rig=chain", f"rig.n_rams={n}", "task=sine", "learn=false", f"task.baseline_s={seconds:g}"])
    return cfg, run(cfg, progress=False)


@pytest.fixture(scope="module")
def chain3():
    return _p_only(3)


def test_geometry_follows_the_chain_rule():
    """Nodes 120 mm apart from 240 mm; +x rams' bases at c - 0.24, -x rams' at c + 0.24."""
    rig = config.rig_description(config.compose(["rig=chain", "rig.n_rams=4", "task=sine"]))
    centres = 0.24 + 0.12 * np.arange(4)
    assert_allclose(rig.home, centres)
    assert_allclose(rig.kinematics.direction, [1, -1, 1, -1])
    assert_allclose(rig.kinematics.base_x, centres - np.array([1, -1, 1, -1]) * 0.24)
    model = rig.spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    for i in range(4):
        assert_allclose(data.site(f"ram{i + 1}_end").xpos[0], centres[i], atol=1e-12)
    assert np.all(data.actuator_force == 0.0), "at rest the springs are at their free length"
    assert rig.cell_springs == (1, 2, 2, 1)


def test_load_cells_are_the_force_on_each_ram_along_its_extension():
    """Cell i = the generalised force of the object on ram i's joint (MuJoCo's own qfrc_actuator)."""
    rig = config.rig_description(config.compose(["rig=chain", "rig.n_rams=4", "task=sine"]))
    model = build_batched_model(rig.spec, 1)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        data.qpos[:] = rng.uniform(0.1, 0.4, size=4)
        mujoco.mj_forward(model, data)
        for i, cell in enumerate(rig.load_cells):
            reading = sum(c * data.actuator_force[model.actuator("rig0/" + a).id] for a, c in cell.terms)
            dof = model.joint(f"rig0/ram{i + 1}_stroke").dofadr[0]
            assert_allclose(reading, data.qfrc_actuator[dof], rtol=1e-12, atol=1e-9)  # cylinders are at 0


def test_three_rams_p_only(chain3):
    """Internal force as for two rams (16.84 N rms +/- 3 %, 24.4 N peak +/- 5 %); F2 = -F1; middle cell 2x."""
    _, result = chain3
    base = result.phases["baseline"]
    assert_allclose(base["internal_rms_force_N"], 16.84, rtol=0.03)
    assert_allclose(base["internal_peak_force_N"], 24.4, rtol=0.05)
    springs = result.trace["springs"][:, 0]
    assert_allclose(springs[:, 1], -springs[:, 0], rtol=1e-9, atol=1e-9)
    cells = result.trace["force"][:, 0]
    assert_allclose(cells[:, 1], 2.0 * cells[:, 0], rtol=1e-9, atol=1e-9)
    assert_allclose(cells[:, 2], cells[:, 0], rtol=1e-9, atol=1e-9)
    assert_allclose(base["cell_rms_force_N"][0], base["internal_rms_force_N"][0] * np.array([1, 2, 1]), rtol=1e-9)
    assert_allclose(base["sharing_target"][0], [0.25, 0.5, 0.25], rtol=1e-6)


def test_two_ram_chain_is_the_paper_rig():
    """rig=chain rig.n_rams=2 is the simulation rig: the same numbers, bit for bit."""
    _, chain = _p_only(2, 2.0)
    paper = run(config.compose(["task=sine", "learn=false", "task.baseline_s=2"]), progress=False)
    assert_array_equal(chain.trace["force"], paper.trace["force"])
    assert_array_equal(chain.trace["position"], paper.trace["position"])


def test_contract_keys_with_learning(tmp_path):
    """``python -m hydromj.train rig=chain rig.n_rams=3 ...``: the N-ram keys in every phase, per trial."""
    out = tmp_path / "chain"
    cmd = [
        sys.executable,
        "-m",
        "hydromj.train",
        "rig=chain",
        "rig.n_rams=3",
        "task=sine",
        "comm=true",
        "trials=2",
        "task.baseline_s=1",
        "task.learn_s=2",
        "task.exploit_s=1",
        "record.rate_hz=50",
        f"outdir={out}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for name, phase in metrics["phases"].items():
        for key in ("internal_rms_force_N", "internal_peak_force_N", "cell_rms_force_N", "rms_force_N"):
            assert len(phase[key]) == 2, (name, key)
        assert all(len(row) == 3 for row in phase["cell_rms_force_N"])
        if name != "baseline":
            assert all(len(row) == 3 for row in phase["sharing"]) and len(phase["sharing_ok"]) == 2
            assert all(abs(sum(row) - 1.0) < 1e-9 for row in phase["sharing"])
            assert phase["c1"] == [row[0] for row in phase["sharing"]]
    from hydromj.recording import read_topics

    topics = read_topics(out / "recording.mcap")
    expected = {f"/trial0/{n}" for n in ("object", "ram1", "ram2", "ram3")}  # record.trials=1
    expected |= {f"/trial0/cylinder/ram{i}_cylinder" for i in (1, 2, 3)}
    assert set(topics) == expected
    assert (out / "run.png").stat().st_size > 20_000


def test_pettingzoo_and_gymnasium_take_n_from_the_rig():
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import parallel_api_test

    from hydromj.envs.gym_env import DualRamEnv
    from hydromj.envs.pettingzoo_env import DualRamParallelEnv

    short = ["rig=chain", "rig.n_rams=3", "task.baseline_s=0.5", "task.learn_s=0.5", "task.exploit_s=0.2", "comm=true"]
    env = DualRamParallelEnv(short)
    assert env.possible_agents == ["ram1", "ram2", "ram3"]
    parallel_api_test(env, num_cycles=100)
    obs, _ = env.reset(seed=0)
    assert obs["ram2"].shape == (4,)  # F, F', and one message from each of the two others
    gym_env = DualRamEnv(short)
    check_env(gym_env, skip_render_check=True)
    assert gym_env.observation_space.shape == (3 * 2 + 3 * 2,) and gym_env.action_space.shape == (3,)


@pytest.mark.slow
def test_three_rams_learn_to_share_with_communication():
    """100 trials, paper protocol: median internal rms <= 1.0 N, >= 90 % sharing well, no runaways... (README)."""
    cfg = config.compose(["rig=chain", "rig.n_rams=3", "task=sine", "comm=true", "trials=100", "record.mcap=false"])
    result = run(cfg, progress=False)
    exploit = result.phases["exploit"]
    assert np.median(exploit["internal_rms_force_N"]) <= 1.0
    assert np.mean(exploit["sharing_ok"]) >= 0.9
    assert np.median(exploit["internal_rms_force_N"]) < 0.1 * np.median(
        result.phases["baseline"]["internal_rms_force_N"]
    )


def test_inner_rams_carry_two_springs_worth_of_allowable_force():
    """F_max per ram = reward.max_force x springs it carries: the reward and the thresholds follow."""
    from hydromj.learning import LearningLoop

    cfg = config.compose(["rig=chain", "rig.n_rams=4", "task=sine", "comm=false"])
    rig = config.rig_description(cfg)
    assert_allclose(rig.allowable_force(100.0), [100.0, 200.0, 200.0, 100.0])
    loop = LearningLoop(cfg, 1, 4, max_force=rig.allowable_force(100.0))
    r, terms = loop.coordination.reinforcement(np.full((1, 4), 50.0), np.zeros((1, 4)), np.zeros((1, 4)))
    assert_allclose(terms["force_reward"][0], [1 - np.sqrt(0.5), 0.5, 0.5, 1 - np.sqrt(0.5)], rtol=1e-12)
    loop.start(np.full((1, 4), 20.0))
    assert_allclose(loop.safety.trigger_force, [50.0, 100.0, 100.0, 50.0])
