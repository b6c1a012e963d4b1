"""dm_env environment built with dm_control's conventions (``control.Physics`` + ``control.Task``).

``load(overrides)`` returns a ``dm_control.rl.control.Environment`` whose
physics is one rig (one physics "step" = one control period) and whose task
turns its load-cell readings into observations and rewards, as in
dm_control's suite (physics accessors, a task, a small factory).
"""

from __future__ import annotations

import collections
from collections.abc import Sequence

import numpy as np
from dm_control.rl import control
from dm_env import specs

from hydromj.envs.core import MAX_CORRECTION_M, RigCore, compose_env_config


class RigPhysics(control.Physics):
    """One rig as dm_control physics, with named accessors.

    ``step`` advances one control period with the correction set by
    ``set_control``; ``reset`` runs the P-only baseline.
    """

    def __init__(self, core: RigCore) -> None:
        self.core = core
        self._correction = np.zeros(core.n_rams)
        self.reinforcement = np.zeros(core.n_rams)
        self.info: dict = {}

    def step(self, n_sub_steps: int = 1) -> None:
        for _ in range(n_sub_steps):
            _, self.reinforcement, _, self.info = self.core.step(self._correction)

    def set_control(self, control_: np.ndarray) -> None:
        self._correction = np.asarray(control_, dtype=np.float64).copy()

    def time(self) -> float:
        ep = self.core.episode
        return ep.period * ep.n_sub * ep.dt

    def timestep(self) -> float:
        return self.core.episode.n_sub * self.core.episode.dt

    def reset(self) -> None:
        _, self.info = self.core.reset()
        self.reinforcement = np.zeros(self.core.n_rams)
        self._correction = np.zeros(self.core.n_rams)

    def after_reset(self) -> None:
        pass

    def force_history(self) -> np.ndarray:
        """``(N, 2)``: each ram's load-cell readings F(t), F(t - dt) [N]."""
        return self.core.observations()[:, :2]

    def last_messages(self) -> np.ndarray:
        """``(N, N - 1)``: each ram's last received messages [mm] (communication only)."""
        return self.core.observations()[:, 2 : 2 + self.core.n_messages]

    def chamber_pressures(self) -> np.ndarray:
        """``(N, 2 C)``: each agent's cylinders' chamber pressures P1, P2 [MPa]."""
        return self.core.chamber_pressures_mpa()

    def load_cell_force(self) -> np.ndarray:
        """``(N,)`` each ram's load cell as measured [N] (two rams: the object force, tension positive)."""
        return self.core.episode.instant.force[0].copy()


class CoordinationTask(control.Task):
    """Reduce the object force; observations are each ram's own readings.

    Observation dict: ``force_history`` ``(N, 2)`` [N]; with communication also
    ``last_message`` ``(N, N - 1)`` [mm]; with ``observe_pressures`` also
    ``chamber_pressures`` ``(N, 2 C)`` [MPa]. Action: ``correction`` ``(N,)`` [m] (nominal
    bound +/- 0.05 m). Reward: mean over rams of r(|F|) minus each penalty.
    """

    def __init__(self, n_rams: int, comm: bool, pressures: int = 0) -> None:
        self.n_rams = n_rams
        self.comm = comm
        self.pressures = pressures
        """Chamber pressures per agent in the observation (0: none)."""

    def initialize_episode(self, physics: RigPhysics) -> None:
        pass  # RigPhysics.reset has run the baseline

    def before_step(self, action: np.ndarray, physics: RigPhysics) -> None:
        physics.set_control(action)

    def action_spec(self, physics: RigPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((self.n_rams,), np.float64, -MAX_CORRECTION_M, MAX_CORRECTION_M, name="correction")

    def observation_spec(self, physics: RigPhysics) -> collections.OrderedDict:
        spec = collections.OrderedDict(force_history=specs.Array((self.n_rams, 2), np.float64, name="force_history"))
        if self.comm:
            spec["last_message"] = specs.Array((self.n_rams, self.n_rams - 1), np.float64, name="last_message")
        if self.pressures:
            spec["chamber_pressures"] = specs.Array((self.n_rams, self.pressures), np.float64, name="chamber_pressures")
        return spec

    def get_observation(self, physics: RigPhysics) -> collections.OrderedDict:
        obs = collections.OrderedDict(force_history=physics.force_history())
        if self.comm:
            obs["last_message"] = physics.last_messages()
        if self.pressures:
            obs["chamber_pressures"] = physics.chamber_pressures()
        return obs

    def get_reward(self, physics: RigPhysics) -> float:
        return float(np.mean(physics.reinforcement))

    def get_termination(self, physics: RigPhysics) -> None:
        return None  # episodes end by the time limit (the protocol's end)


def load(overrides: Sequence[str] = (), observe_pressures: bool = False) -> control.Environment:
    """The dm_env environment for config ``overrides`` (as for ``python -m hydromj.train``);
    ``observe_pressures`` adds each agent's chamber pressures [MPa]."""
    cfg, rig = compose_env_config(overrides)
    core = RigCore(cfg, observe_pressures=observe_pressures, rig=rig)
    physics = RigPhysics(core)
    steps = core.episode.n_periods - _baseline_periods(core)  # the correction phases
    # Half a step of slack so that float division ends the episode after exactly `steps`.
    task = CoordinationTask(core.n_rams, core.comm, 2 * core.cylinders_per_agent if observe_pressures else 0)
    return control.Environment(physics, task, time_limit=(steps - 0.5) * physics.timestep())


def _baseline_periods(core: RigCore) -> int:
    ep = core.episode
    return int(round(float(ep.cfg.task.baseline_s) / (ep.n_sub * ep.dt)))
