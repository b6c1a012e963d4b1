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

    ## Episode
    ``reset`` runs the task's P-only baseline (``task.baseline_s``, 10 s of the
    paper's protocol) and returns the first observation; each ``step`` then holds
    the action for one control period (10 ms at ``learn.rate_hz=100``) through
    the learning and exploit phases, 4000 steps for ``task=sine``
    (``task.learn_s + task.exploit_s``). The episode ends by truncation when the
    protocol's last phase ends; there is no termination (a runaway force is not an
    end, the rig goes on). Every reset starts the same rig at rest: trial
    ``seed``'s sensor-noise streams where the rig has noise.

    ## Units and normalisation
    Observations are newtons (tens), millimetres and megapascals; actions are
    metres (millimetres matter). A network should see order-one numbers: the
    comparison (``python -m hydromj.compare``) trains every deep-RL policy through
    :class:`hydromj.agents.observation.PolicyUnits` with observations divided by
    10 and an action of 1 meaning a 5 mm correction, clipped at +/- 50 mm
    (``hydromj.compare.cases``); ``make_sb3_vec_env(..., units=...)`` applies it,
    and ``agent=ppo|sac init_from=policy.zip`` evaluates the frozen policy on the
    native run loop with the same units (read from ``policy.units.json``).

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


def machine_env(machine: str, overrides: Sequence[str] = (), **kwargs: Any) -> DualRamEnv:
    """The environment of machine kind ``machine`` (``hydromj/Rams-v0``, ``hydromj/TwoArms-v0``): its default
    machine and task (:attr:`hydromj.machines.MachineKind.default_overrides`), then ``overrides``."""
    from hydromj.machines import get_kind

    return DualRamEnv([*get_kind(machine).default_overrides, *overrides], **kwargs)
