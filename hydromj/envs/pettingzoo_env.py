"""PettingZoo ``ParallelEnv``: one agent per ram, each with only its local view."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from hydromj.envs.core import MAX_CORRECTION_M, RigCore, compose_env_config
from hydromj.envs.rendering import RenderMixin


class DualRamParallelEnv(RenderMixin, ParallelEnv):
    """Hydraulic rams holding a spring-like object; each ram is an agent.

    Agents ``ram1``, ``ram2`` (``ram1`` .. ``ramN`` with ``rig=chain rig.n_rams=N``).
    One step = one control period (1 / ``learn.rate_hz``).
    ``reset`` first runs the P-only baseline (``task.baseline_s``); the episode
    then lasts the protocol's learning and exploit phases (``info["phase"]``
    says which; it is the agent's business whether to learn), and ends by
    truncation. No termination.

    ## Action space (per agent)
    | index | action | min | max | unit |
    |---|---|---|---|---|
    | 0 | trajectory correction dx added to the ram's reference | -0.05 | 0.05 | m |

    The bound is nominal: actions outside it are applied as given.

    ## Observation space (per agent)
    | index | observation | unit |
    |---|---|---|
    | 0 | F(t): the ram's own load-cell reading now (force on it along its extension; two rams: the object force, tension > 0) | N |
    | 1 | F(t - dt): its reading one control period earlier | N |
    | 2 .. N | (``comm=true`` only) last messages received: the other rams' actuator position errors, in ram order | mm |
    | next 2 C | (``observe_pressures=True`` only) its cylinders' chamber pressures P1, P2 (C = 1 for a ram, 3 for an arm) | MPa |

    Finite physical bounds, as for ``hydromj/DualRam-v0`` (observations clipped to them).

    ## Rewards
    Each agent gets r(|F|) (Fig. 4, ``reward.shape``) minus its communication
    penalty (Eqs. 16-17, with ``comm=true``) for its previous action; ``infos``
    carry ``force_reward``, ``penalty``, ``force_N``, ``phase``, ``time_s`` and
    ``baseline_peak_force_N``.

    ## Units and normalisation
    As for ``hydromj/DualRam-v0``: the per-ram learners of the comparison
    (``ippo``, ``ippo_comm``: ``hydromj.compare.ippo``) see each entry divided by 10
    and act in 5 mm units clipped at +/- 50 mm (``PolicyUnits``); ``agent=ippo
    init_from=actors.pt`` evaluates them frozen on the native run loop.

    ## Arguments
    ``overrides``: config overrides as for ``python -m hydromj.train``, e.g.
    ``["task=sine", "comm=true"]``; ``render_mode``: ``None`` or ``"rgb_array"``;
    ``observe_pressures``: add the chamber pressures to each observation.

    ## Version history
    v0: first release.
    """  # noqa: E501 (markdown table rows above: a row cannot be wrapped)

    metadata = {"name": "hydromj_dual_ram_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(
        self, overrides: Sequence[str] = (), render_mode: str | None = None, observe_pressures: bool = False
    ) -> None:
        self.cfg, rig = compose_env_config(overrides)
        self.core = RigCore(self.cfg, observe_pressures=observe_pressures, rig=rig)
        self.possible_agents = list(self.core.episode.rig.agent_names)
        self.agents: list[str] = []
        n_obs = self.core.observation_size
        self._observation_space = spaces.Box(self.core.low, self.core.high, shape=(n_obs,), dtype=np.float64)
        self._action_space = spaces.Box(-MAX_CORRECTION_M, MAX_CORRECTION_M, shape=(1,), dtype=np.float64)
        self.render_mode = render_mode

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_space

    def _split(self, obs: np.ndarray, info: dict[str, Any]) -> tuple[dict, dict]:
        observations = {a: obs[i].copy() for i, a in enumerate(self.possible_agents)}
        infos = {}
        for i, a in enumerate(self.possible_agents):
            infos[a] = {k: (v[i] if isinstance(v, np.ndarray) else v) for k, v in info.items()}
        return observations, infos

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        obs, info = self.core.reset(seed)
        self.agents = list(self.possible_agents)
        return self._split(obs, info)

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        missing = [a for a in self.possible_agents if a not in actions]
        if missing:
            raise ValueError(f"actions: no action for {', '.join(missing)} (agents: {', '.join(self.possible_agents)})")
        correction = np.array([np.asarray(actions[a], dtype=np.float64).reshape(-1)[0] for a in self.possible_agents])
        obs, reward, truncated, info = self.core.step(correction)
        observations, infos = self._split(obs, info)
        rewards = {a: float(reward[i]) for i, a in enumerate(self.possible_agents)}
        terminations = {a: False for a in self.possible_agents}
        truncations = {a: truncated for a in self.possible_agents}
        if truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos
