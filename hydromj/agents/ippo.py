"""Independent PPO policies, one per ram (no parameter sharing), frozen as an agent on the native run loop.

``agent=ippo init_from=policy.pt`` (``comm=true`` for the policies trained
with messages) evaluates the per-ram actors trained by ``python -m hydromj.compare``
(``hydromj.compare.ippo``) through the PettingZoo env: each ram's actor sees
only its own observation (its load cell F(t), F(t - dt) and, with
communication, the other rams' last messages; the layout of
:func:`hydromj.agents.observation.per_ram_observation`), in the units it was
trained in, and acts deterministically (the mean of its Gaussian).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from hydromj.agents.base import AgentContext, FixedAgent, Observation
from hydromj.agents.observation import PolicyUnits, per_ram_observation

HIDDEN = 64
"""Units of each of the two tanh hidden layers (cleanrl's and SB3's default for continuous control)."""


def mlp(n_in: int, n_out: int, out_std: float) -> nn.Sequential:
    """Two tanh hidden layers, orthogonal initialisation (as cleanrl's PPO), output scaled by ``out_std``."""

    def layer(a: int, b: int, std: float) -> nn.Linear:
        lin = nn.Linear(a, b, dtype=torch.float64)
        nn.init.orthogonal_(lin.weight, std)
        nn.init.zeros_(lin.bias)
        return lin

    return nn.Sequential(
        layer(n_in, HIDDEN, 2**0.5), nn.Tanh(), layer(HIDDEN, HIDDEN, 2**0.5), nn.Tanh(), layer(HIDDEN, n_out, out_std)
    )


class Actor(nn.Module):
    """One ram's Gaussian policy: mean = MLP(observation), state-independent log standard deviation."""

    def __init__(self, n_obs: int) -> None:
        super().__init__()
        self.n_obs = n_obs
        self.mean = mlp(n_obs, 1, 0.01)
        self.log_std = nn.Parameter(torch.zeros(1, dtype=torch.float64))

    def linear_layers(self) -> list[nn.Linear]:
        """The mean network's three linear layers, input first."""
        return [m for m in self.mean if isinstance(m, nn.Linear)]

    def distribution(self, obs: torch.Tensor) -> torch.distributions.Normal:
        """The action distribution [policy units] for observations ``(..., n_obs)``."""
        mean = self.mean(obs)
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))


def save_actors(path: str | Path, actors: list[Actor], units: PolicyUnits, info: dict[str, Any]) -> None:
    """One file: every ram's actor, the units they were trained in, and what trained them."""
    torch.save(
        {
            "actors": [a.state_dict() for a in actors],
            "n_obs": actors[0].n_obs,
            "observation_unit": units.observation_unit.tolist(),
            "action_unit_m": units.action_unit_m,
            "action_limit_m": units.action_limit_m,
            "info": info,
        },
        Path(path),
    )


def load_actors(path: str | Path) -> tuple[list[Actor], PolicyUnits, dict[str, Any]]:
    """The actors, units and training info saved by :func:`save_actors`."""
    state = torch.load(Path(path), map_location="cpu", weights_only=False)
    actors = []
    for weights in state["actors"]:
        actor = Actor(int(state["n_obs"]))
        actor.load_state_dict(weights)
        actors.append(actor.eval())
    units = PolicyUnits(np.asarray(state["observation_unit"]), state["action_unit_m"], state["action_limit_m"])
    return actors, units, state["info"]


class IPPOAgent(FixedAgent):
    """Frozen independent PPO actors: ram i's correction from ram i's observation only.

    Args:
      context: the run (``init_from``: the actors saved by :func:`save_actors`).
    """

    def __init__(self, context: AgentContext) -> None:
        super().__init__(context)
        if not context.init_from:
            raise ValueError("agent=ippo: give the trained actors with init_from=PATH.pt")
        self.actors, self.units, _ = load_actors(context.init_from)
        if len(self.actors) != context.n_rams:
            raise ValueError(f"init_from={context.init_from}: {len(self.actors)} actors for {context.n_rams} rams")

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:  # noqa: ARG002
        """``(B, N)`` corrections [m]: each actor's mean action on its own ram's observation."""
        obs = per_ram_observation(observation.force, observation.previous_force, observation.messages_mm)
        scaled = torch.from_numpy(self.units.observation(obs).astype(np.float64))
        with torch.no_grad():
            means = [actor.mean(scaled[:, i]) for i, actor in enumerate(self.actors)]
        return self.units.action(torch.cat(means, dim=1).numpy())
