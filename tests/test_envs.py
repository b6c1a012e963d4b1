"""Gymnasium, PettingZoo and dm_env front ends: API conformance and one learner."""

from __future__ import annotations

import subprocess
import sys
import unittest

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from hydromj import config
from hydromj.envs.dm_control_env import load as load_dm
from hydromj.envs.pettingzoo_env import DualRamParallelEnv
from hydromj.envs.srv_pettingzoo import run_srv
from hydromj.runner import run

SHORT = ["task.baseline_s=1", "task.learn_s=1", "task.exploit_s=0.5"]


def test_import_hydromj_registers_the_ids_by_string_without_mujoco_or_torch(tmp_path):
    """Gymnasium 1.x's convention: ``import hydromj`` registers (``gymnasium.register_envs(hydromj)``), once:
    ``import hydromj.envs`` or reloading it (IPython's autoreload) registers nothing again (no warning)."""
    script = f"""
import importlib, sys, warnings
warnings.simplefilter("error")  # gymnasium warns on a second registration ("Overriding environment")
import hydromj
import gymnasium as gym
heavy = [m for m in ("mujoco", "torch") if m in sys.modules]
assert not heavy, heavy
spec = gym.spec("hydromj/DualRam-v0")
assert spec.entry_point == "hydromj.envs.gym_env:DualRamEnv", spec
assert spec.vector_entry_point == "hydromj.envs.vector_env:DualRamVectorEnv", spec
import hydromj.envs
importlib.reload(hydromj.envs)
ids = [i for i in gym.registry if i.startswith("hydromj/")]
assert ids == ["hydromj/DualRam-v0", "hydromj/Rams-v0", "hydromj/TwoArms-v0"], ids
warnings.resetwarnings()
gym.register_envs(hydromj)
env = gym.make("hydromj/DualRam-v0", overrides={SHORT!r})
obs, info = env.reset(seed=0)
print(obs.shape)
"""
    res = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split() == ["(4,)"]


@pytest.mark.parametrize(
    "machine, defaults",
    [("hydromj/Rams-v0", ["rig=simulation", "task=sine"]), ("hydromj/TwoArms-v0", ["rig=two_arms", "task=carry"])],
)
def test_each_machine_kinds_id_is_its_default_machine_and_task_with_the_overrides_added(machine, defaults):
    import gymnasium as gym

    short = ["task.baseline_s=1", "task.learn_s=0.5", "task.exploit_s=0.5"]
    own, generic = gym.make(machine, overrides=short), gym.make("hydromj/DualRam-v0", overrides=[*defaults, *short])
    assert own.unwrapped.cfg.rig.name == generic.unwrapped.cfg.rig.name == defaults[0].split("=")[1]
    (a, _), (b, _) = own.reset(seed=3), generic.reset(seed=3)
    assert_array_equal(a, b)
    action = np.full(own.action_space.shape, 1e-3)
    assert_array_equal(own.step(action)[0], generic.step(action)[0])
    vec = gym.make_vec(machine, num_envs=2, vectorization_mode="vector_entry_point", overrides=short)
    assert vec.unwrapped.cfg.rig.name == own.unwrapped.cfg.rig.name and vec.reset(seed=3)[0].shape == (2, *a.shape)


@pytest.mark.parametrize("comm", ["comm=false", "comm=true"])
def test_gymnasium_check_env(comm):
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    import hydromj.envs  # registers the id

    env = gymnasium.make(hydromj.envs.ENV_ID, overrides=[*SHORT, comm])
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert obs.shape == ((6,) if comm == "comm=true" else (4,))
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert 0.0 <= info["force_reward"].min() and info["force_reward"].max() <= 1.0
    assert not terminated and {"penalty", "phase", "force_N"} <= set(info)


@pytest.mark.parametrize("comm", ["comm=false", "comm=true"])
def test_pettingzoo_parallel_api(comm):
    from pettingzoo.test import parallel_api_test

    env = DualRamParallelEnv([*SHORT, comm])
    parallel_api_test(env, num_cycles=400)
    obs, infos = env.reset(seed=0)
    assert set(obs) == {"ram1", "ram2"}
    assert obs["ram1"].shape == ((3,) if comm == "comm=true" else (2,))


def test_episode_lengths_follow_the_protocol():
    env = DualRamParallelEnv(["task.baseline_s=1", "task.learn_s=0.5", "task.exploit_s=0.25"])
    env.reset()
    steps = 0
    while env.agents:
        env.step({a: np.zeros(1) for a in env.agents})
        steps += 1
    assert steps == 75  # 0.75 s of correction phases at 100 Hz


def _dm_conformance_suite():
    """dm_env's own conformance checks (dm_env.test_utils.EnvironmentTestMixin)."""
    from dm_env import test_utils

    return type(
        "DmEnvConformanceTest",
        (test_utils.EnvironmentTestMixin, unittest.TestCase),
        {
            "make_object_under_test": lambda self: load_dm([*SHORT, "comm=true"]),
            "make_action_sequence": lambda self: (self.make_action() for _ in range(200)),
        },
    )


DmEnvConformanceTest = _dm_conformance_suite()


@pytest.mark.parametrize("extra", [[], ["comm=true"]])
def test_srv_through_pettingzoo_equals_native(extra):
    overrides = ["task=sine", "seed=3", "task.baseline_s=2", "task.learn_s=8", "task.exploit_s=2", *extra]
    via_env = run_srv(DualRamParallelEnv(overrides))
    native = run(config.compose([*overrides, "trials=1", "record.mcap=false"]), progress=False)
    for phase, values in native.phases.items():
        for key, value in values.items():
            assert_array_equal(np.asarray(via_env["phases"][phase][key]), np.asarray(value), err_msg=f"{phase}.{key}")
    assert_array_equal(via_env["reinits"], native.extra["reinits"])
    assert_array_equal(via_env["runaway"], native.extra["runaway"])
    # ... and it really learned something.
    assert native.phases["exploit"]["rms_force_N"][0] < 0.5 * native.phases["baseline"]["rms_force_N"][0]


def test_observations_are_the_force_history_and_rewards_the_mean_reinforcement():
    """obs = [F1(t), F1(t - dt), F2(t), F2(t - dt), msg1, msg2]; reward = mean_i (r(|F|) - p_i)."""
    import gymnasium

    import hydromj.envs

    env = gymnasium.make(hydromj.envs.ENV_ID, overrides=[*SHORT, "comm=true"]).unwrapped
    obs, info = env.reset(seed=2)
    rng = np.random.default_rng(0)
    previous = obs
    for _ in range(30):
        obs, reward, _, _, info = env.step(rng.uniform(-3e-3, 3e-3, size=2))
        force = info["force_N"][0]
        assert np.all(info["force_N"] == force)  # both rams' cells read the object force
        assert obs[0] == force and obs[2] == force
        assert obs[1] == previous[0] and obs[3] == previous[2]  # F(t - dt) is the previous F(t)
        r = 1.0 - np.sqrt(min(abs(force) / 100.0, 1.0))
        assert np.allclose(info["force_reward"], r, rtol=1e-12)
        assert np.isclose(reward, np.mean(r - info["penalty"]), rtol=1e-12)
        previous = obs
    assert info["penalty"][0] != info["penalty"][1], "the two penalties differ, so the mean is a real check"


def test_reset_seed_sets_the_message_losses():
    """With lossy messages the seed passed to reset decides which are lost (and nothing else changes)."""

    def messages(seed, cfg_seed=0):
        env = DualRamParallelEnv([*SHORT, "comm=true", "comm.drop_prob=0.5", f"seed={cfg_seed}"])
        obs, _ = env.reset(seed=seed)
        seen = []
        for k in range(40):
            obs, *_ = env.step({a: np.array([1e-3 * (k % 3)]) for a in env.agents})
            seen.append([obs["ram1"][2], obs["ram2"][2], obs["ram1"][0]])
        return np.array(seen)

    a, b = messages(1), messages(2)
    assert not np.array_equal(a[:, :2], b[:, :2])
    assert_array_equal(a[:, 2], b[:, 2])  # the physics saw the same actions
    assert_array_equal(a, messages(1))
    assert_array_equal(b, messages(None, cfg_seed=2))


def test_bad_actions_and_seeds_are_value_errors_naming_them():
    import gymnasium

    import hydromj.envs
    from hydromj.envs.pettingzoo_env import DualRamParallelEnv

    # The env itself (Gymnasium's passive checker wrapper has its own handling of a first step that raises).
    env = gymnasium.make(
        hydromj.envs.ENV_ID, overrides=["task.baseline_s=0.2", "task.learn_s=0.2", "task.exploit_s=0.1"]
    ).unwrapped
    with pytest.raises(ValueError, match=r"seed=-1: must be an integer >= 0"):
        env.reset(seed=-1)
    env.reset(seed=0)
    with pytest.raises(
        ValueError, match=r"action: expected 2 corrections \[m\] per rig for 1 rig\(s\), got shape \(3,\)"
    ):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match=r"action: every correction must be a finite number"):
        env.step(np.array([0.0, np.nan]))
    env.step(np.zeros(2))  # still usable after a refused action
    par = DualRamParallelEnv(["task.baseline_s=0.2", "task.learn_s=0.2", "task.exploit_s=0.1"])
    par.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: no action for ram2 \(agents: ram1, ram2\)"):
        par.step({"ram1": np.zeros(1)})
