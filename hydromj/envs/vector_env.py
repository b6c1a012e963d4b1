"""B rigs as one Gymnasium ``VectorEnv``: one Episode, one MuJoCo model, one numba loop per step.

    env = gymnasium.make_vec("hydromj/DualRam-v0", num_envs=256, vectorization_mode="vector_entry_point")

Sub-environment b is rig b of one batched :class:`hydromj.envs.core.RigCore`;
its observation, action and reward are those of ``hydromj/DualRam-v0`` (the
same code computes them). All rigs run the protocol in lockstep, so every
episode ends at the same step; the env then resets all of them in that same
step (``AutoresetMode.SAME_STEP``): the returned observation is the new
episode's first, the last one is in ``info["final_obs"]`` and
``info["final_info"]``. Seeds: ``reset(seed=s)`` gives sub-env b the random
streams of trial b of seed s (as ``python -m hydromj.train seed=s trials=B``);
after an autoreset the next seed is s + 1 (each episode new noise and losses).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from hydromj.envs.core import MAX_CORRECTION_M, RigCore, compose_env_config, flat_observation


class DualRamVectorEnv(VectorEnv):
    """``num_envs`` rigs of ``hydromj/DualRam-v0`` stepped together.

    Args:
      num_envs: B.
      overrides: config overrides as for ``python -m hydromj.train`` (shared by every rig).
      observe_pressures: add the chamber pressures to the observation.
      max_episode_steps: accepted for ``make_vec``; episodes end with the protocol.
      threads: physics shards stepped in parallel (default: one per core, at most one per 64 rigs).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        overrides: Sequence[str] = (),
        observe_pressures: bool = False,
        max_episode_steps: int | None = None,
        threads: int | None = None,
    ) -> None:  # noqa: ARG002
        if int(num_envs) < 1:
            raise ValueError(f"num_envs={num_envs}: must be >= 1")
        self.num_envs = int(num_envs)
        self.cfg, rig = compose_env_config(overrides, n_rigs=self.num_envs)
        if threads is None:
            threads = max(1, min(os.cpu_count() or 1, self.num_envs // 64))
        self.core = RigCore(self.cfg, observe_pressures=observe_pressures, threads=threads, rig=rig)
        n = self.core.n_rams
        self.single_observation_space: spaces.Box = spaces.Box(*self.core.flat_bounds(), dtype=np.float64)
        self.single_action_space: spaces.Box = spaces.Box(
            -MAX_CORRECTION_M, MAX_CORRECTION_M, shape=(n,), dtype=np.float64
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seed = int(self.cfg.seed)
        self._started = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Reset every rig (runs their P-only baselines); ``seed``: one int (a list uses its first)."""
        if isinstance(seed, (list, tuple)):
            seed = seed[0]
        if seed is not None:
            self._seed = int(seed)
        obs, info = self.core.reset_all(self._seed)
        self._started = True
        return flat_observation(obs), self._vector_info(info)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """Hold ``actions`` ``(B, N)`` [m] for one control period; autoreset when the protocol ends."""
        if not self._started:
            raise RuntimeError("reset() first")
        obs, reinforcement, truncated, info = self.core.step_all(np.asarray(actions, dtype=np.float64))
        rewards = reinforcement.mean(axis=1)
        terminations = np.zeros(self.num_envs, dtype=bool)
        truncations = np.full(self.num_envs, bool(truncated))
        flat, vector_info = flat_observation(obs), self._vector_info(info)
        if truncated:
            final_obs, final_info = flat, vector_info
            self._seed += 1
            flat, vector_info = self.reset()
            vector_info = {
                **vector_info,
                "final_obs": final_obs,
                "final_info": final_info,
                "_final_obs": np.ones(self.num_envs, dtype=bool),
                "_final_info": np.ones(self.num_envs, dtype=bool),
            }
        return flat, rewards, terminations, truncations, vector_info

    def _vector_info(self, info: dict[str, Any]) -> dict[str, Any]:
        """Gymnasium's vector info: per-env arrays with their ``_key`` masks (shared values repeated)."""
        out: dict[str, Any] = {}
        every = np.ones(self.num_envs, dtype=bool)
        for key, value in info.items():
            out[key] = value if isinstance(value, np.ndarray) else np.full(self.num_envs, value)
            out[f"_{key}"] = every
        return out

    def metrics(self) -> dict[str, Any]:
        """Per-phase metrics of the current episodes (arrays of length B, keys as ``metrics.json``)."""
        return self.core.metrics()


def machine_vector_env(
    machine: str, num_envs: int = 1, overrides: Sequence[str] = (), **kwargs: Any
) -> DualRamVectorEnv:
    """:class:`DualRamVectorEnv` of machine kind ``machine``: its default machine and task, then ``overrides``."""
    from hydromj.machines import get_kind

    return DualRamVectorEnv(num_envs, [*get_kind(machine).default_overrides, *overrides], **kwargs)
