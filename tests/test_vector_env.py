"""The vectorised RL interface: same physics, same rewards, Gymnasium's and SB3's conventions.

* ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` builds
  :class:`DualRamVectorEnv`; its sub-env 0 equals the single env bit for bit
  under the same seed and actions, and sub-env b gets trial b's streams.
* Same-step autoreset: the last observation is in ``final_obs``, the returned
  one starts the next episode (seed + 1).
* Physics shards in threads change nothing.
* Finite observation bounds, no checker warnings.
* The SB3 adapter hands terminal observations over and PPO runs on it; a
  saved policy evaluated through ``agent=ppo`` acts as on the env.
"""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hydromj.envs
from hydromj import config
from hydromj.envs.vector_env import DualRamVectorEnv
from hydromj.runner import Episode

SHORT = ["task.baseline_s=0.3", "task.learn_s=0.5", "task.exploit_s=0.2"]
NOISY = [*SHORT, "comm=true", "comm.drop_prob=0.3", "sensors.load_cell_noise=0.2"]


def _actions(steps, b, seed=0):
    return np.random.default_rng(seed).uniform(-1e-3, 1e-3, size=(steps, b, 2))


def test_make_vec_builds_the_batched_env_and_matches_the_single_env():
    vec = gymnasium.make_vec(hydromj.envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", overrides=NOISY)
    assert isinstance(vec, DualRamVectorEnv)
    single = gymnasium.make(hydromj.envs.ENV_ID, overrides=NOISY)
    obs, _ = vec.reset(seed=4)
    one, _ = single.reset(seed=4)
    assert np.array_equal(obs[0], one)
    assert not np.array_equal(obs[1], one)  # another trial's noise
    for a in _actions(40, 3):
        obs, reward, _, _, info = vec.step(a)
        one, r, _, _, one_info = single.step(a[0])
        assert np.array_equal(obs[0], one) and reward[0] == r
        assert np.array_equal(info["penalty"][0], one_info["penalty"])


def test_sub_env_b_is_trial_b_of_the_seed():
    vec = DualRamVectorEnv(3, NOISY)
    obs, _ = vec.reset(seed=4)
    episode = Episode(config.compose(["trials=1", "record.mcap=false", *NOISY, "seed=4"]), trial_offset=2)
    while not episode.phase.corrections:
        episode.advance(np.zeros((1, 2)))
    assert obs[2, 0] == episode.instant.force[0, 0]


def test_same_step_autoreset():
    vec = DualRamVectorEnv(2, NOISY)
    vec.reset(seed=1)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = vec.step(np.zeros((2, 2)))
        steps += 1
        if truncated.any():
            break
    assert steps == 70  # learning 0.5 s + exploit 0.2 s at 100 Hz
    assert truncated.all() and not terminated.any()
    assert "final_obs" in info and info["_final_obs"].all()
    fresh = DualRamVectorEnv(2, NOISY)
    first, _ = fresh.reset(seed=2)  # the next episode's seed: new noise
    assert np.array_equal(obs, first)
    again, _ = fresh.reset(seed=1)
    assert not np.array_equal(obs, again)
    assert not np.array_equal(info["final_obs"], first)


def test_physics_shards_change_nothing():
    a = DualRamVectorEnv(5, NOISY, threads=1)
    b = DualRamVectorEnv(5, NOISY, threads=2)
    oa, _ = a.reset(seed=0)
    ob, _ = b.reset(seed=0)
    assert np.array_equal(oa, ob)
    for act in _actions(30, 5):
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
    assert np.array_equal(oa, ob) and np.array_equal(ra, rb)
    assert np.array_equal(
        a.metrics()["phases"]["learning"]["rms_force_N"], b.metrics()["phases"]["learning"]["rms_force_N"]
    )


@pytest.mark.parametrize("overrides", [SHORT, [*SHORT, "comm=true"], [*SHORT, "rig=chain", "rig.n_rams=3"]])
def test_observation_bounds_are_finite_and_hold(overrides):
    env = gymnasium.make(hydromj.envs.ENV_ID, overrides=overrides)
    space = env.observation_space
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    # Forces within twice the stall force of the rams together: 2 x 2 x A1 P_s for the paper's rig.
    assert space.high[0] == pytest.approx(2 * 2 * 1.14e-3 * 6.9e6) if "rig=chain" not in overrides else True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_sb3_vec_env_hands_over_terminal_observations_and_trains():
    sb3 = pytest.importorskip("stable_baselines3")
    from hydromj.envs.sb3_vec_env import PolicyUnits, make_sb3_vec_env

    units = PolicyUnits(np.full(4, 10.0), 0.002)
    env = make_sb3_vec_env(2, SHORT, units=units)
    obs = env.reset()
    assert obs.dtype == np.float32 and obs.shape == (2, 4)
    for step in range(70):
        env.step_async(np.full((2, 2), 3.0))  # 1 policy unit = 2 mm, clipped to +/- 1
        obs, rewards, dones, infos = env.step_wait()
        if step == 68:
            assert np.array_equal(env.env.core.correction, np.full((2, 2), 0.002))
            assert not dones.any()
    assert dones.all() and "terminal_observation" in infos[0] and infos[0]["TimeLimit.truncated"]
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)


def test_policy_agent_acts_as_on_the_env(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    from hydromj.agents.policy import units_path
    from hydromj.envs.sb3_vec_env import PolicyUnits, make_sb3_vec_env
    from hydromj.runner import run

    units = PolicyUnits(np.full(4, 10.0), 0.002)
    env = make_sb3_vec_env(1, SHORT, units=units)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    path = tmp_path / "policy.zip"
    model.save(path)
    units.save(units_path(path))
    # The env driven by the policy, and the native loop with agent=ppo: the same corrections.
    obs = env.reset()
    expected = []
    for _ in range(20):
        action, _ = model.predict(obs, deterministic=True)
        expected.append(units.action(action)[0])
        obs, *_ = env.step(action)
    result = run(
        config.compose(["trials=1", "record.mcap=false", *SHORT, "agent=ppo", f"init_from={path}"]), progress=False
    )
    corrections = result.trace["correction"][:, 0, :]
    t = result.trace["t"]
    start = int(np.searchsorted(t, 0.3 - 1e-9))
    got = corrections[start::10][:20]
    np.testing.assert_allclose(got, np.array(expected), rtol=1e-6, atol=1e-9)


# ------------------------------------------------------------------ independent PPO (one learner per ram)


def _tiny_ippo(tmp_path, comm: bool):
    from hydromj.compare.ippo import SETTINGS, train_ippo
    from hydromj.compare.training import units

    path = tmp_path / "actors.pt"
    info = train_ippo(
        [*SHORT, f"comm={'true' if comm else 'false'}"],
        seed=3,
        steps=SETTINGS["num_steps"],
        path=path,
        make_units=units,
    )
    return path, info


@pytest.mark.parametrize("comm", [False, True])
def test_ippo_actors_act_on_the_native_loop_as_on_the_pettingzoo_env(tmp_path, comm):
    """Trained through the PettingZoo env, frozen as ``agent=ippo``: the same corrections, ram by ram."""
    import torch

    from hydromj.agents.ippo import load_actors
    from hydromj.envs.pettingzoo_env import DualRamParallelEnv
    from hydromj.runner import run

    path, info = _tiny_ippo(tmp_path, comm)
    assert info["steps"] == 2048 and info["updates"] == 320 and path.is_file()
    actors, units, _ = load_actors(path)
    flag = "true" if comm else "false"
    env = DualRamParallelEnv([*SHORT, f"comm={flag}"])
    obs, _ = env.reset()
    expected = []
    for _ in range(20):
        with torch.no_grad():
            means = [
                float(a.mean(torch.from_numpy(units.observation(obs[name]).astype(np.float64)))[0])
                for a, name in zip(actors, env.possible_agents)
            ]
        correction = units.action(np.array(means))
        expected.append(correction)
        obs, *_ = env.step({name: correction[i : i + 1] for i, name in enumerate(env.possible_agents)})
    cfg = config.compose(["trials=1", "record.mcap=false", *SHORT, f"comm={flag}", "agent=ippo", f"init_from={path}"])
    result = run(cfg, progress=False)
    t = result.trace["t"]
    got = result.trace["correction"][int(np.searchsorted(t, 0.3 - 1e-9)) :: 10, 0, :][:20]
    np.testing.assert_allclose(got, np.array(expected), rtol=1e-9, atol=1e-12)


def test_each_ipp_learner_learns_only_from_its_own_ram():
    """The stacked update is N independent learners: changing ram 2's rollout leaves ram 1's update unchanged."""
    import torch

    from hydromj.compare.ippo import _ppo_update, _Team

    def updated(rewards_ram2: float) -> _Team:
        torch.manual_seed(0)
        team = _Team(2, 2)
        optimizer = torch.optim.Adam(team.parameters(), lr=3e-4, eps=1e-5)
        gen = torch.Generator().manual_seed(1)
        obs = torch.randn((2, 256, 2), generator=gen, dtype=torch.float64)
        actions = torch.randn((2, 256), generator=gen, dtype=torch.float64)
        with torch.no_grad():
            logp = team.distribution(obs).log_prob(actions[..., None])[..., 0]
            values = team.value(obs)
        returns = torch.randn((2, 256), generator=gen, dtype=torch.float64)
        returns[1] *= rewards_ram2
        advantages = returns - values
        torch.manual_seed(2)  # the same minibatch order in both
        _ppo_update(team, optimizer, obs, actions, logp, advantages, returns, values)
        return team

    a, b = updated(1.0), updated(-7.0)
    for pa, pb in zip(a.parameters(), b.parameters()):
        torch.testing.assert_close(pa[0], pb[0], rtol=0, atol=0)  # ram 1: bit for bit
    assert any(not torch.equal(pa[1], pb[1]) for pa, pb in zip(a.parameters(), b.parameters()))  # ram 2 differs


def test_each_ippo_learner_is_trained_on_its_own_rams_reward(monkeypatch, tmp_path):
    """The rollout's returns and advantages (generalised advantage estimation over the stored values) unroll to
    the rewards the env gave each ram, ram by ram: on a chain of 3 the middle ram's reward is not the ends'."""
    import hydromj.compare.ippo as ippo
    from hydromj.compare.training import units

    given: list[tuple[list[float], bool]] = []
    rollouts: list[tuple] = []

    class Recorded(ippo.DualRamParallelEnv):
        def step(self, actions):
            out = super().step(actions)
            given.append(([float(out[1][a]) for a in self.possible_agents], any(out[3].values())))
            return out

    def recorded_update(team, optimizer, obs, actions, logp, advantages, returns, values):  # noqa: ARG001
        rollouts.append((advantages.clone(), values.clone()))
        return 0

    monkeypatch.setattr(ippo, "DualRamParallelEnv", Recorded)
    monkeypatch.setattr(ippo, "_ppo_update", recorded_update)
    monkeypatch.setitem(ippo.SETTINGS, "num_steps", 256)  # one short rollout (a few episodes) is enough
    steps = 256
    ippo.train_ippo(
        ["rig=chain", "rig.n_rams=3", *SHORT], seed=3, steps=steps, path=tmp_path / "a.pt", make_units=units
    )
    (advantages, values), gamma, lam = rollouts[0], ippo.SETTINGS["gamma"], ippo.SETTINGS["gae_lambda"]
    rewards = np.array([r for r, _ in given[:steps]]).T  # (N, T)
    done = np.array([d for _, d in given[:steps]])
    a, v = advantages.numpy(), values.numpy()
    t = np.flatnonzero(~done[:-1])  # within an episode: A_t = r_t + gamma V_t+1 - V_t + gamma lambda A_t+1
    unrolled = a[:, t] - gamma * lam * a[:, t + 1] - gamma * v[:, t + 1] + v[:, t]
    assert len(t) > steps // 2 and np.abs(rewards[1] - rewards[0]).max() > 0.01  # the rams' rewards differ
    np.testing.assert_allclose(unrolled, rewards[:, t], rtol=1e-9, atol=1e-9)
