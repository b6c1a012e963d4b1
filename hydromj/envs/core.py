"""The rig as an RL environment: one control period per step, one rig, N rams (agents).

Shared by the Gymnasium, PettingZoo and dm_env front ends (one physics path,
one reward): :class:`hydromj.runner.Episode` runs the physics and metrics,
:class:`hydromj.learning.Coordination` computes the reinforcement and the
messages. ``reset`` runs the P-only baseline phase, then every step applies
each ram's trajectory correction for one control period and returns what each
ram measures at the next learning instant and the reinforcement of the action.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.learning import Coordination
from hydromj.runner import Episode, Observer

MAX_CORRECTION_M = 0.05
"""Nominal bound of a correction [m] in the action spaces (actions are applied as given)."""


def compose_env_config(overrides: Sequence[str] = ()) -> DictConfig:
    """A one-trial run config from ``key=value`` overrides (as on the command line)."""
    return config_mod.compose(["trials=1", "record.mcap=false", *overrides])


class RigCore:
    """One rig through the protocol, stepped by trajectory corrections.

    Args:
      cfg: run config with ``trials=1`` and learning enabled.
      observers: watchers of every control period (video, recordings).
      observe_pressures: append each agent's cylinders' chamber pressures P1, P2
        [MPa] to its observation (a ram: its one cylinder; an arm: its three).
    """

    def __init__(self, cfg: DictConfig, observers: list[Observer] | None = None, *,
                 observe_pressures: bool = False) -> None:
        if int(cfg.trials) != 1:
            raise ValueError(f"trials={cfg.trials}: an environment drives one rig")
        if not cfg.learn.enabled:
            raise ValueError("learn=false: an environment needs the correction phases (learning/exploit)")
        self.cfg = cfg
        self.comm = bool(cfg.comm.enabled)
        self.episode = Episode(cfg, observers=observers)
        self.n_rams = self.episode.n_rams
        self.seed = int(cfg.seed)
        self.correction = np.zeros((1, self.n_rams))
        self.coordination: Coordination | None = None
        self.last_terms: dict[str, np.ndarray] = {}
        self.observe_pressures = bool(observe_pressures)
        n_cylinders = self.episode.rig.n_cylinders
        if n_cylinders % self.n_rams:
            raise ValueError(f"observe_pressures: {n_cylinders} cylinders do not split evenly over {self.n_rams} agents")
        self.cylinders_per_agent = n_cylinders // self.n_rams

    @property
    def n_messages(self) -> int:
        """Messages each ram holds (one from each other ram with communication, else none)."""
        return self.n_rams - 1 if self.comm else 0

    @property
    def observation_size(self) -> int:
        """Per-ram observation length: F(t), F(t - dt) [N], with comm the last message from each other ram [mm],
        with ``observe_pressures`` its cylinders' P1, P2 [MPa]."""
        return 2 + self.n_messages + (2 * self.cylinders_per_agent if self.observe_pressures else 0)

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Run the baseline; return per-ram observations ``(N, obs)`` and info."""
        if seed is not None:
            self.seed = int(seed)
        cfg = self.cfg if self.seed == int(self.cfg.seed) else OmegaConf.merge(self.cfg, {"seed": self.seed})
        self.coordination = Coordination(cfg, 1, self.n_rams, max_force=self.episode.max_force)  # losses: (seed, 0)
        self.episode.reset(seed=self.seed)
        self.correction = np.zeros((1, self.n_rams))
        while not self.episode.phase.corrections:
            self.episode.advance(self.correction)
        # The first learning instant: messages are exchanged; there is no action to judge yet.
        reinforcement, self.last_terms = self._reinforce()
        return self.observations(), self.info(reinforcement)

    def step(self, correction: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, dict[str, Any]]:
        """Hold ``correction`` ``(N,)`` [m] for one control period.

        Returns:
          ``(observations (N, obs), reinforcement (N,), truncated, info)``.
        """
        if self.coordination is None:
            raise RuntimeError("reset() first")
        if self.episode.done:
            raise RuntimeError("the protocol is over: reset()")
        self.correction = np.asarray(correction, dtype=np.float64).reshape(1, self.n_rams)
        self.episode.advance(self.correction)
        reinforcement, self.last_terms = self._reinforce()
        return self.observations(), reinforcement[0], self.episode.done, self.info(reinforcement)

    def _reinforce(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        now = self.episode.instant
        return self.coordination.reinforcement(now.force, now.trajectory_error, self.correction)

    def observations(self) -> np.ndarray:
        """``(N, obs)``: what each ram measures now."""
        now = self.episode.instant
        columns = [now.force[0][:, None], now.previous_force[0][:, None]]
        if self.comm:
            columns.append(self.coordination.last_message_mm()[0])
        if self.observe_pressures:
            columns.append(self.chamber_pressures_mpa())
        return np.concatenate(columns, axis=1)

    def chamber_pressures_mpa(self) -> np.ndarray:
        """``(N, 2 C)``: each agent's cylinders' chamber pressures [P1, P2, ...] [MPa] now (C cylinders per agent)."""
        return self.episode.sim.hydraulics.pressures()[0].reshape(self.n_rams, -1) / 1e6

    def info(self, reinforcement: np.ndarray) -> dict[str, Any]:
        """Reward terms and state of the protocol."""
        return {
            "phase": self.episode.phase.name,
            "time_s": self.episode.period * self.episode.n_sub * self.episode.dt,
            "force_N": self.episode.instant.force[0].copy(),
            "force_reward": self.last_terms["force_reward"][0].copy(),
            "penalty": self.last_terms["penalty"][0].copy(),
            "reinforcement": reinforcement[0].copy(),
            "baseline_peak_force_N": self.episode.baseline_peak_force()[0].copy(),
        }

    def metrics(self) -> dict[str, Any]:
        """Per-phase metrics of the episode so far (same keys as ``metrics.json``)."""
        return {"phases": self.episode.summaries(), "runaway": self.episode.runaway.copy()}
