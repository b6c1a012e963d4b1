"""The rig as an RL environment: one control period per step, B rigs of N rams (agents) in lockstep.

Shared by the Gymnasium, PettingZoo and dm_env front ends (one physics path,
one reward): :class:`hydromj.runner.Episode` runs the physics and metrics,
:class:`hydromj.learning.Coordination` computes the reinforcement and the
messages. ``reset`` runs the P-only baseline phase, then every step applies
each ram's trajectory correction for one control period and returns what each
ram measures at the next learning instant and the reinforcement of the action.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.agents.observation import flat_observation as flat_observation  # re-exported: the envs' layout
from hydromj.agents.observation import per_ram_observation
from hydromj.learning import Coordination
from hydromj.records import Observer
from hydromj.runner import Episode

if TYPE_CHECKING:
    from hydromj.rig import RigDescription

MAX_CORRECTION_M = 0.05
"""Nominal bound of a correction [m] in the action spaces (actions are applied as given)."""


def compose_env_config(overrides: Sequence[str] = (), n_rigs: int = 1) -> config_mod.Run:
    """The run config of ``n_rigs`` trials from ``key=value`` overrides (as on the command line), and its rig."""
    return config_mod.load([f"trials={n_rigs}", "record.mcap=false", *overrides])


class RigCore:
    """B rigs through the protocol in one :class:`~hydromj.runner.Episode`, stepped by trajectory corrections.

    The single-rig front ends use B = 1 and the rig-0 views (``reset``,
    ``step``, ``observations``, ``info``, ``chamber_pressures_mpa``); the vector
    environments use the batched methods (``reset_all``, ``step_all``, ...).
    All B rigs run the same protocol in lockstep, so their episodes end together.

    Args:
      cfg: run config with learning enabled; ``cfg.trials`` is B.
      observers: watchers of every control period (video, recordings).
      observe_pressures: append each agent's cylinders' chamber pressures P1, P2
        [MPa] to its observation (a ram: its one cylinder; an arm: its three).
      threads: step the rigs in this many parallel shards (same results; for large B).
      rig: the rig, if already built from ``cfg`` (:func:`compose_env_config` returns it).
    """

    def __init__(
        self,
        cfg: DictConfig,
        observers: list[Observer] | None = None,
        *,
        observe_pressures: bool = False,
        threads: int = 1,
        rig: RigDescription | None = None,
    ) -> None:
        if not cfg.learn.enabled:
            raise ValueError("learn=false: an environment needs the correction phases (learning/exploit)")
        self.cfg = cfg
        self.comm = bool(cfg.comm.enabled)
        self.episode = Episode(
            cfg, observers=observers, trace_rigs=(0,) if int(cfg.trials) == 1 else (), threads=threads, rig=rig
        )
        self.n_rigs = self.episode.n_rigs
        self.n_rams = self.episode.n_rams
        self.seed = int(cfg.seed)
        self.correction = np.zeros((self.n_rigs, self.n_rams))
        self.coordination: Coordination | None = None
        self.last_terms: dict[str, np.ndarray] = {}
        self.observe_pressures = bool(observe_pressures)
        n_cylinders = self.episode.rig.n_cylinders
        if n_cylinders % self.n_rams:
            raise ValueError(
                f"observe_pressures: {n_cylinders} cylinders do not split evenly over {self.n_rams} agents"
            )
        self.cylinders_per_agent = n_cylinders // self.n_rams
        self.low, self.high = self._bounds()

    @property
    def n_messages(self) -> int:
        """Messages each ram holds (one from each other ram with communication, else none)."""
        return self.n_rams - 1 if self.comm else 0

    @property
    def observation_size(self) -> int:
        """Per-ram observation length: F(t), F(t - dt) [N], with comm the last message from each other ram [mm],
        with ``observe_pressures`` its cylinders' P1, P2 [MPa]."""
        return 2 + self.n_messages + (2 * self.cylinders_per_agent if self.observe_pressures else 0)

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-ram observation bounds ``(obs,)``, from the rig's physics (observations are clipped to them).

        Force: no load cell can read more than every cylinder's stall force
        A P_s together, doubled for margin. Messages: an actuator error cannot
        exceed twice the longest stroke. Pressures: -P_s to (1 + A_1 / A_2) P_s
        (the rod side intensifies when the cap side is at supply), doubled.
        All are far outside anything a run reaches.
        """
        prms = [c.parameters for c in self.episode.rig.cylinders]
        force = 2.0 * sum(max(p.piston_area, p.annulus_area) * p.supply_pressure for p in prms)
        error_mm = 2e3 * max(p.stroke for p in prms)
        ps = max(p.supply_pressure for p in prms)
        ratio = max(max(p.piston_area / p.annulus_area, p.annulus_area / p.piston_area) for p in prms)
        pressure_mpa = 2.0 * (1.0 + ratio) * ps / 1e6
        high = [force, force] + [error_mm] * self.n_messages
        if self.observe_pressures:
            high += [pressure_mpa] * (2 * self.cylinders_per_agent)
        high_arr = np.asarray(high, dtype=np.float64)
        return -high_arr, high_arr

    def flat_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``(obs,)`` of the central (Gymnasium) observation, in :func:`flat_observation`'s order."""
        low = flat_observation(np.broadcast_to(self.low, (1, self.n_rams, self.observation_size)))[0]
        return low, -low

    # ------------------------------------------------------------ all B rigs
    def reset_all(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Run the baseline of every rig; return observations ``(B, N, obs)`` and info (arrays ``(B, ...)``).

        Rig b draws its random streams (load-cell noise, message losses) as
        trial b of ``seed``.
        """
        if seed is not None:
            check_seed(seed)
            self.seed = int(seed)
        cfg = (
            self.cfg
            if self.seed == int(self.cfg.seed)
            else cast(DictConfig, OmegaConf.merge(self.cfg, {"seed": self.seed}))
        )
        self.coordination = Coordination(cfg, self.n_rigs, self.n_rams, max_force=self.episode.max_force)
        self.episode.reset(seed=self.seed)
        self.correction = np.zeros((self.n_rigs, self.n_rams))
        while not self.episode.phase.corrections:
            self.episode.advance(self.correction)
        # The first learning instant: messages are exchanged; there is no action to judge yet.
        reinforcement, self.last_terms = self._reinforce()
        return self.observations_all(), self.info_all(reinforcement)

    def step_all(self, correction: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, dict[str, Any]]:
        """Hold ``correction`` ``(B, N)`` [m] for one control period on every rig.

        Returns:
          ``(observations (B, N, obs), reinforcement (B, N), truncated, info)``.
        """
        if self.coordination is None:
            raise RuntimeError("reset() first")
        if self.episode.done:
            raise RuntimeError("the protocol is over: reset()")
        self.correction = self._corrections(correction)
        self.episode.advance(self.correction)
        reinforcement, self.last_terms = self._reinforce()
        return self.observations_all(), reinforcement, self.episode.done, self.info_all(reinforcement)

    def _corrections(self, correction: Any) -> np.ndarray:
        """``(B, N)`` corrections [m] from an action, or ``ValueError`` naming what is wrong."""
        try:
            values = np.asarray(correction, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action: expected numbers (corrections [m]), got {type(correction).__name__}") from None
        if values.size != self.n_rigs * self.n_rams:
            raise ValueError(
                f"action: expected {self.n_rams} corrections [m] per rig for {self.n_rigs} rig(s), "
                f"got shape {values.shape}"
            )
        if not np.isfinite(values).all():
            raise ValueError("action: every correction must be a finite number [m]")
        return values.reshape(self.n_rigs, self.n_rams)

    def _reinforce(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        assert self.coordination is not None  # set by reset_all, before any reinforcement
        now = self.episode.instant
        return self.coordination.reinforcement(now.force, now.trajectory_error, self.correction)

    def observations_all(self) -> np.ndarray:
        """``(B, N, obs)``: what each ram of each rig measures now (clipped to the bounds)."""
        now = self.episode.instant
        messages = None
        if self.comm:
            assert self.coordination is not None  # set by reset_all
            messages = self.coordination.last_message_mm()
        obs = per_ram_observation(
            now.force,
            now.previous_force,
            messages,
            self.chamber_pressures_all() if self.observe_pressures else None,
        )
        return np.clip(obs, self.low, self.high)

    def chamber_pressures_all(self) -> np.ndarray:
        """``(B, N, 2 C)``: each agent's cylinders' chamber pressures (P1, P2, ...) [MPa] now."""
        return self.episode.sim.hydraulics.pressures().reshape(self.n_rigs, self.n_rams, -1) / 1e6

    def info_all(self, reinforcement: np.ndarray) -> dict[str, Any]:
        """Reward terms ``(B, N)`` and the protocol's state (shared by the rigs)."""
        return {
            "phase": self.episode.phase.name,
            "time_s": self.episode.period * self.episode.n_sub * self.episode.dt,
            "force_N": self.episode.instant.force.copy(),
            "force_reward": self.last_terms["force_reward"].copy(),
            "penalty": self.last_terms["penalty"].copy(),
            "reinforcement": reinforcement.copy(),
            "baseline_peak_force_N": self.episode.baseline_peak_force().copy(),
        }

    # ------------------------------------------------------- rig 0 (B = 1)
    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """:meth:`reset_all`, rig 0: observations ``(N, obs)`` and info."""
        obs, info = self.reset_all(seed)
        return obs[0], rig_info(info, 0)

    def step(self, correction: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, dict[str, Any]]:
        """:meth:`step_all` with rig 0's ``correction`` ``(N,)``: ``(observations (N, obs), reinforcement (N,),
        truncated, info)``.
        """
        obs, reinforcement, truncated, info = self.step_all(correction)
        return obs[0], reinforcement[0], truncated, rig_info(info, 0)

    def observations(self) -> np.ndarray:
        """``(N, obs)``: what each ram of rig 0 measures now."""
        return self.observations_all()[0]

    def chamber_pressures_mpa(self) -> np.ndarray:
        """``(N, 2 C)``: rig 0's chamber pressures [MPa] now."""
        return self.chamber_pressures_all()[0]

    def info(self, reinforcement: np.ndarray) -> dict[str, Any]:
        """Reward terms and state of the protocol for rig 0 (``reinforcement`` ``(N,)``)."""
        return rig_info(self.info_all(np.asarray(reinforcement).reshape(1, -1)), 0)

    def metrics(self) -> dict[str, Any]:
        """Per-phase metrics of the episode so far (same keys as ``metrics.json``)."""
        return {"phases": self.episode.summaries(), "runaway": self.episode.runaway.copy()}


def check_seed(seed: Any) -> None:
    """``ValueError`` unless ``seed`` is None or an integer >= 0."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"seed={seed!r}: must be an integer >= 0 (or None)")


def rig_info(info: dict[str, Any], rig: int) -> dict[str, Any]:
    """Rig ``rig``'s part of a batched info dict (per-rig arrays indexed, shared values kept)."""
    return {k: (v[rig].copy() if isinstance(v, np.ndarray) else v) for k, v in info.items()}
