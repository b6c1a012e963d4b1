"""Stable-Baselines3 ``VecEnv`` over :class:`hydromj.envs.vector_env.DualRamVectorEnv` (needs stable_baselines3).

SB3's convention: ``step_wait`` resets finished sub-envs itself and puts the
last observation in ``infos[i]["terminal_observation"]``; a truncation by the
protocol's end is marked ``infos[i]["TimeLimit.truncated"] = True`` so that the
algorithms bootstrap from it (the episode is cut, not failed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from hydromj.agents.observation import PolicyUnits as PolicyUnits  # re-exported: the units a policy trains in
from hydromj.envs.vector_env import DualRamVectorEnv


class SB3VecEnv(VecEnv):
    """B batched rigs as one SB3 ``VecEnv``, in the policy's units.

    Args:
      env: the Gymnasium vector env to adapt.
      units: observation and action units (default: identity).
    """

    render_mode = None
    observation_space: spaces.Box  # what __init__ passes to VecEnv

    def __init__(self, env: DualRamVectorEnv, units: PolicyUnits | None = None) -> None:
        self.env = env
        size = env.single_observation_space.shape[0]
        self.units = units or PolicyUnits(np.ones(size), 1.0)
        self._actions: np.ndarray | None = None
        high = env.single_observation_space.high / self.units.observation_unit
        obs_space = spaces.Box((-high).astype(np.float32), high.astype(np.float32), dtype=np.float32)
        n = env.single_action_space.shape[0]
        bound = self.units.action_bound
        super().__init__(env.num_envs, obs_space, spaces.Box(-bound, bound, shape=(n,), dtype=np.float32))

    def reset(self) -> np.ndarray:
        """Reset every rig; the seed set by :meth:`seed` (if any) is used once."""
        seed = self._seeds[0]
        obs, _ = self.env.reset(seed=seed)
        self._seeds = [None] * self.num_envs
        return self.units.observation(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = self.units.action(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        assert self._actions is not None  # step_async first
        obs, rewards, terminated, truncated, info = self.env.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            final = self.units.observation(info["final_obs"])
            for i in np.flatnonzero(dones):
                infos[i] = {
                    "terminal_observation": final[i],
                    "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                }
        return self.units.observation(obs), rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [
            getattr(self, attr_name) if attr_name == "render_mode" else getattr(self.env, attr_name)
            for _ in self._indices(indices)
        ]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.env, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)


def make_sb3_vec_env(
    num_envs: int,
    overrides: Sequence[str] = (),
    observe_pressures: bool = False,
    units=None,
    threads: int | None = None,
) -> SB3VecEnv:
    """B rigs (:class:`~hydromj.envs.vector_env.DualRamVectorEnv`) as a Stable-Baselines3 ``VecEnv``.

    ``units``: a :class:`~hydromj.agents.observation.PolicyUnits` (default identity); ``threads``: physics shards.
    """
    return SB3VecEnv(DualRamVectorEnv(num_envs, overrides, observe_pressures, threads=threads), units)
