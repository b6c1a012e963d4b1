"""Independent PPO (IPPO): one PPO learner per ram, no parameter sharing, through the PettingZoo env.

The deep-RL analogue of the paper's decentralised SRV learners: ram i's actor
and critic see only ram i's observation (its load cell F(t), F(t - dt) and,
with ``comm=true``, the other rams' last messages) and learn from ram i's own
reward (r(|F|) less its communication penalty), each with its own networks
and optimiser (de Witt et al., "Is independent learning all you need in the
StarCraft multi-agent challenge?", 2020). The algorithm is PPO with clipped
objective as in cleanrl's ``ppo_continuous_action.py``, with its defaults
(:data:`SETTINGS`); the rollout is one env of 2048 steps, time-limit
truncation is bootstrapped from the critic.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from hydromj.agents.ippo import Actor, mlp, save_actors
from hydromj.agents.observation import PolicyUnits
from hydromj.envs.pettingzoo_env import DualRamParallelEnv

SETTINGS: dict[str, Any] = {
    "learning_rate": 3e-4,
    "anneal_lr": True,
    "num_steps": 2048,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "num_minibatches": 32,
    "update_epochs": 10,
    "norm_adv": True,
    "clip_coef": 0.2,
    "clip_vloss": True,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
}
"""cleanrl's ``ppo_continuous_action.py`` defaults (its reference settings for continuous control)."""


class _Team(nn.Module):
    """Every ram's actor and critic, their weights stacked ``(N, ...)`` so one batched product runs them all.

    The learners stay independent: no weight is shared, each ram's losses only reach its own slice, the
    gradient norm is clipped per ram, and Adam is elementwise, so this is N separate PPO learners computed
    together (:meth:`actor` unstacks ram i's into an :class:`~hydromj.agents.ippo.Actor` to save).
    """

    def __init__(self, n: int, n_obs: int) -> None:
        super().__init__()
        actors = [Actor(n_obs).linear_layers() for _ in range(n)]
        critics = [[m for m in mlp(n_obs, 1, 1.0) if isinstance(m, nn.Linear)] for _ in range(n)]
        self.n = n
        self.actor_w = nn.ParameterList([_stack([a[k].weight for a in actors]) for k in range(3)])
        self.actor_b = nn.ParameterList([_stack([a[k].bias for a in actors]) for k in range(3)])
        self.critic_w = nn.ParameterList([_stack([c[k].weight for c in critics]) for k in range(3)])
        self.critic_b = nn.ParameterList([_stack([c[k].bias for c in critics]) for k in range(3)])
        self.log_std = nn.Parameter(torch.zeros((n, 1), dtype=torch.float64))

    @staticmethod
    def _mlp(x: torch.Tensor, weights: nn.ParameterList, biases: nn.ParameterList) -> torch.Tensor:
        """``(N, batch, n_obs)`` -> ``(N, batch, 1)``: each ram's two tanh layers and linear output."""
        for k, (w, b) in enumerate(zip(weights, biases)):
            x = torch.baddbmm(b[:, None, :], x, w.transpose(1, 2))
            if k < 2:
                x = torch.tanh(x)
        return x

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        mean = self._mlp(obs, self.actor_w, self.actor_b)
        return torch.distributions.Normal(mean, self.log_std.exp()[:, None, :].expand_as(mean))

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        return self._mlp(obs, self.critic_w, self.critic_b)[..., 0]

    def actor(self, i: int) -> Actor:
        """Ram ``i``'s actor as the frozen agent loads it."""
        out = Actor(int(self.actor_w[0].shape[2]))
        with torch.no_grad():
            for j, layer in enumerate(out.linear_layers()):
                layer.weight.copy_(self.actor_w[j][i])
                layer.bias.copy_(self.actor_b[j][i])
            out.log_std.copy_(self.log_std[i])
        return out

    def clip_grad_norms(self, max_norm: float) -> None:
        """Clip each ram's gradient to ``max_norm`` on its own (as its own optimiser step would)."""
        grads = [p.grad for p in self.parameters() if p.grad is not None]
        norms = torch.sqrt(torch.stack([(g.reshape(self.n, -1) ** 2).sum(dim=1) for g in grads]).sum(dim=0))
        scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
        for g in grads:
            g.mul_(scale.reshape((self.n,) + (1,) * (g.dim() - 1)))


def _stack(tensors: list[torch.Tensor]) -> nn.Parameter:
    return nn.Parameter(torch.stack([t.detach().clone() for t in tensors]))


def train_ippo(
    overrides: Sequence[str],
    *,
    seed: int,
    steps: int,
    path: str | Path,
    make_units: Callable[[int], PolicyUnits],
    checkpoints: Sequence[float] = (1.0,),
) -> dict[str, Any]:
    """Train one PPO learner per ram for ``steps`` control periods; save the actors (:func:`save_actors`).

    Args:
      overrides: the case's config overrides (with ``comm=true`` the actors also see the messages).
      seed: the training seed (torch and the env).
      steps: the budget in control periods (env steps, every ram stepping together).
      path: where the final actors go; a checkpoint after s steps goes beside it as ``<stem>.at<s>.pt``.
      make_units: the observation and action units for an observation of this many entries (the action
        space is ``Box(-A, A)``, see :class:`PolicyUnits`).
      checkpoints: fractions of the budget at which to save the actors (1.0: the final ones).

    Returns:
      ``{"wall_s", "steps", "updates", "checkpoints": [(steps, path), ...]}``.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = DualRamParallelEnv(overrides=[*overrides, f"seed={seed}"])
    agents = list(env.possible_agents)
    n = len(agents)
    n_obs = env.observation_space(agents[0]).shape[0]
    units = make_units(n_obs)
    team = _Team(n, n_obs)
    optimizer = torch.optim.Adam(team.parameters(), lr=SETTINGS["learning_rate"], eps=1e-5)
    t_steps, gamma, lam = SETTINGS["num_steps"], SETTINGS["gamma"], SETTINGS["gae_lambda"]
    n_updates = max(1, steps // t_steps)
    obs_buf = torch.zeros((n, t_steps, n_obs), dtype=torch.float64)
    act_buf = torch.zeros((n, t_steps), dtype=torch.float64)
    logp_buf = torch.zeros((n, t_steps), dtype=torch.float64)
    rew_buf = torch.zeros((n, t_steps), dtype=torch.float64)
    val_buf = torch.zeros((n, t_steps), dtype=torch.float64)
    done_buf = torch.zeros(t_steps, dtype=torch.float64)

    def observe(obs_dict: dict[str, np.ndarray]) -> torch.Tensor:
        stacked = np.stack([obs_dict[a] for a in agents])
        return torch.from_numpy(units.observation(stacked).astype(np.float64))[:, None, :]  # (N, 1, n_obs)

    obs_dict, _ = env.reset(seed=int(rng.integers(2**31)))
    obs = observe(obs_dict)
    saved: list[tuple[int, str]] = []
    marks = sorted({max(1, round(f * n_updates)) for f in checkpoints})
    start, updates = time.perf_counter(), 0
    for update in range(1, n_updates + 1):
        if SETTINGS["anneal_lr"]:
            optimizer.param_groups[0]["lr"] = SETTINGS["learning_rate"] * (1.0 - (update - 1) / n_updates)
        for t in range(t_steps):
            with torch.no_grad():
                dist = team.distribution(obs)
                action = dist.sample()
                logp_buf[:, t] = dist.log_prob(action)[:, 0, 0]
                val_buf[:, t] = team.value(obs)[:, 0]
            obs_buf[:, t], act_buf[:, t] = obs[:, 0], action[:, 0, 0]
            correction = units.action(action[:, 0, 0].numpy())  # clipped to +/- action_limit_m, as for every policy
            next_dict, rewards, _, truncations, _ = env.step({a: correction[i : i + 1] for i, a in enumerate(agents)})
            reward = torch.tensor([rewards[a] for a in agents], dtype=torch.float64)
            done = any(truncations.values())
            if done:  # a time limit, not a failure: bootstrap from the critic's value of the last observation
                with torch.no_grad():
                    reward = reward + gamma * team.value(observe(next_dict))[:, 0]
                next_dict, _ = env.reset(seed=int(rng.integers(2**31)))
            rew_buf[:, t], done_buf[t] = reward, float(done)
            obs = observe(next_dict)
        with torch.no_grad():
            last = team.value(obs)[:, 0]
            advantages = torch.zeros_like(rew_buf)
            gae = torch.zeros(n, dtype=torch.float64)
            for t in reversed(range(t_steps)):
                following = last if t == t_steps - 1 else val_buf[:, t + 1]
                keep = 1.0 - done_buf[t]
                delta = rew_buf[:, t] + gamma * following * keep - val_buf[:, t]
                gae = delta + gamma * lam * keep * gae
                advantages[:, t] = gae
            returns = advantages + val_buf
        updates += _ppo_update(team, optimizer, obs_buf, act_buf, logp_buf, advantages, returns, val_buf)
        if update in marks:
            stem = Path(path)
            target = stem if update == n_updates else stem.with_name(f"{stem.stem}.at{update * t_steps}.pt")
            info = {"algorithm": "ippo", "steps": update * t_steps, "seed": seed, "settings": SETTINGS}
            save_actors(target, [team.actor(i) for i in range(n)], units, info)
            saved.append((update * t_steps, str(target)))
    return {
        "wall_s": time.perf_counter() - start,
        "steps": n_updates * t_steps,
        "updates": updates,
        "checkpoints": saved,
    }


def _ppo_update(
    team: _Team,
    optimizer: torch.optim.Optimizer,
    obs: torch.Tensor,
    actions: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    old_values: torch.Tensor,
) -> int:
    """cleanrl's PPO update on every ram's rollout ``(N, T, ...)`` at once; returns the gradient steps per ram.

    Each ram's losses are averaged over its own minibatch and summed over the rams (the rams' weights are
    disjoint, so each gets exactly its own gradient); advantages are normalised per ram. Actions are stored
    as sampled (their log-probability); the env applies them clipped to the limit.
    """
    size = obs.shape[1]
    batch = size // SETTINGS["num_minibatches"]
    clip = SETTINGS["clip_coef"]
    steps = 0
    for _ in range(SETTINGS["update_epochs"]):
        order = torch.randperm(size)
        for begin in range(0, size, batch):
            idx = order[begin : begin + batch]
            dist = team.distribution(obs[:, idx])
            logp = dist.log_prob(actions[:, idx, None])[..., 0]
            ratio = (logp - old_logp[:, idx]).exp()
            adv = advantages[:, idx]
            if SETTINGS["norm_adv"]:
                adv = (adv - adv.mean(dim=1, keepdim=True)) / (adv.std(dim=1, keepdim=True) + 1e-8)
            policy_loss = torch.max(-adv * ratio, -adv * ratio.clamp(1 - clip, 1 + clip)).mean(dim=1)
            value = team.value(obs[:, idx])
            if SETTINGS["clip_vloss"]:
                clipped = old_values[:, idx] + (value - old_values[:, idx]).clamp(-clip, clip)
                value_loss = 0.5 * torch.max((value - returns[:, idx]) ** 2, (clipped - returns[:, idx]) ** 2).mean(
                    dim=1
                )
            else:
                value_loss = 0.5 * ((value - returns[:, idx]) ** 2).mean(dim=1)
            entropy = dist.entropy()[..., 0].mean(dim=1)
            loss = (policy_loss - SETTINGS["ent_coef"] * entropy + SETTINGS["vf_coef"] * value_loss).sum()
            optimizer.zero_grad()
            loss.backward()
            team.clip_grad_norms(SETTINGS["max_grad_norm"])
            optimizer.step()
            steps += 1
    return steps
