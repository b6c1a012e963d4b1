"""A trained deep-RL policy (Stable-Baselines3) as an agent on the native run loop.

``agent=ppo init_from=policy.zip`` (or ``sac``) evaluates a policy trained on
the Gymnasium environment (``hydromj/DualRam-v0``, one central policy over all
rams) with exactly the observation that environment gives
(:func:`hydromj.agents.observation.flat_observation`; the clip to the
observation bounds never acts in a normal run), deterministically, frozen: it
does not learn online. The units the policy was trained in (observation
divisors, action unit) are read from ``<policy>.units.json`` beside it.
Training is ``python -m hydromj.compare`` (or any SB3 script on the env).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hydromj.agents.base import AgentContext, FixedAgent, Observation
from hydromj.agents.observation import PolicyUnits, flat_observation, per_ram_observation

SB3_ALGORITHMS = ("ppo", "sac")


def load_sb3(kind: str, path: str | Path):
    """The SB3 model of algorithm ``kind`` saved at ``path`` (a ``.zip``)."""
    import stable_baselines3  # start-up: stable-baselines3 (optional) only for deep-RL policies

    if kind not in SB3_ALGORITHMS:
        raise ValueError(f"agent={kind}: allowed deep-RL agents: {', '.join(SB3_ALGORITHMS)}")
    return getattr(stable_baselines3, kind.upper()).load(str(path), device="cpu")


class PolicyAgent(FixedAgent):
    """A frozen central policy: every ram's force history (and messages) in, every ram's correction out.

    Args:
      context: the run (``name``: ``ppo`` or ``sac``; ``init_from``: the saved policy).
      model: an SB3 model (default: loaded from ``init_from``).
    """

    def __init__(self, context: AgentContext, model: Any = None) -> None:
        super().__init__(context)
        if model is None:
            if not context.init_from:
                raise ValueError(f"agent={context.name}: give the trained policy with init_from=PATH.zip")
            model = load_sb3(context.name, context.init_from)
        self.model = model
        self.units = None
        if context.init_from:
            units = units_path(context.init_from)
            self.units = PolicyUnits.load(units) if units.is_file() else None

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:  # noqa: ARG002
        """``(B, N)`` corrections [m]: the policy's deterministic action for each trial."""
        obs = flat_observation(
            per_ram_observation(observation.force, observation.previous_force, observation.messages_mm)
        )
        if self.units is not None:
            obs = self.units.observation(obs)
        action, _ = self.model.predict(obs, deterministic=True)
        if self.units is not None:
            action = self.units.action(action)
        return np.asarray(action, dtype=np.float64).reshape(self.n_trials, self.n_rams)


def units_path(policy: str | Path) -> Path:
    """Where the units a policy was trained in are saved: ``<policy>.units.json`` beside it."""
    p = Path(policy)
    return p.with_name(p.name.removesuffix(".zip") + ".units.json")
