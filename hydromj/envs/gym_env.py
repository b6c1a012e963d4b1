"""Gymnasium environment: one centralised agent chooses both rams' corrections."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hydromj.envs.core import MAX_CORRECTION_M, RigCore, check_seed, compose_env_config, flat_observation
from hydromj.envs.rendering import RenderMixin


class DualRamEnv(RenderMixin, gym.Env):
    """Hydraulic rams holding a spring-like object, controlled centrally.

    Registered as ``hydromj/DualRam-v0``: the paper's two rams by default, N
    rams with ``overrides=["rig=chain", "rig.n_rams=N"]``. One step = one
    control period (1 / ``learn.rate_hz``). ``reset`` first runs the P-only
    baseline; the episode then lasts the learning and exploit phases and ends
    by truncation.

    ## Action space
    | index | action | min | max | unit |
    |---|---|---|---|---|
    | i | correction dx_{i+1} of ram i+1's reference, along world x | -0.05 | 0.05 | m |

    ## Observation space
    | index | observation | unit |
    |---|---|---|
    | 2i, 2i+1 | ram i+1's own load-cell reading F(t), F(t - dt) (force on it along its extension) | N |
    | 2N + ... | (``comm=true`` only) each ram's last received messages, ram 1's first (N - 1 per ram: the others' actuator errors) | mm |
    | ... | (``observe_pressures=True`` only) after each ram's messages: its cylinder's chamber pressures P1, P2 (an arm: its three cylinders') | MPa |

    For two rams: [F1, F1', F2, F2'] and with communication [..., msg to ram 1, msg to ram 2].
    The bounds are finite and physical (``RigCore._bounds``): forces within twice
    the stall force of all cylinders together, messages within twice the longest
    stroke, pressures within twice the rod side's intensified pressure;
    observations are clipped to them (a normal run stays far inside).

    ## Reward
    The mean over the rams of r(|F|) (Fig. 4) minus each ram's communication
    penalty (Eqs. 16-17); ``info`` carries the terms: ``force_reward`` and
    ``penalty`` per ram, ``force_N``, ``phase``, ``time_s``.

    ## Episode end
    Truncation when the protocol's last phase ends; no termination.

    ## Arguments
    ``overrides``: config overrides as for ``python -m hydromj.train``;
    ``render_mode``: ``None`` or ``"rgb_array"``; ``observe_pressures``: add the
    chamber pressures to the observation.

    ## Version history
    v0: first release.
    """  # noqa: E501 (markdown table rows above: a row cannot be wrapped)

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self, overrides: Sequence[str] = (), render_mode: str | None = None, observe_pressures: bool = False
    ) -> None:
        self.cfg, rig = compose_env_config(overrides)
        self.core = RigCore(self.cfg, observe_pressures=observe_pressures, rig=rig)
        n = self.core.n_rams
        self.observation_space = spaces.Box(*self.core.flat_bounds(), dtype=np.float64)
        self.action_space = spaces.Box(-MAX_CORRECTION_M, MAX_CORRECTION_M, shape=(n,), dtype=np.float64)
        self.render_mode = render_mode

    @staticmethod
    def _flatten(obs: np.ndarray) -> np.ndarray:
        return flat_observation(obs[None])[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        check_seed(seed)
        super().reset(seed=seed)
        obs, info = self.core.reset(seed)
        return self._flatten(obs), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, truncated, info = self.core.step(np.asarray(action, dtype=np.float64))
        return self._flatten(obs), float(np.mean(reward)), False, truncated, info
