"""The learning side of a run, split at the environment/agent seam.

At every learning instant of the learning and exploit phases, for B trials:

1. :class:`Coordination` (the environment's side): each ram reads its load
   cell F(t) and, with communication on, exchanges its actuator position
   error; it is told the reinforcement r = r(|F|) (Fig. 4) minus its penalty
   (Eqs. 16-17) for the action it took one period earlier.
2. :class:`SRVAgent` (the agent's side): each ram learns from that (learning
   phase only), its safety rule may restore or re-initialise its networks, and
   it chooses a new correction dx, held until the next instant.

:class:`LearningLoop` joins the two for the native trainer; the RL environments
(``hydromj.envs``) use :class:`Coordination` and leave the agent to the user.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from omegaconf import DictConfig

from hydromj.agents.comm import CommChannel
from hydromj.agents.reward import reward
from hydromj.agents.safety import SafetyRule
from hydromj.agents.srv import SRVSettings, SRVTeam
from hydromj.checkpoint import load_checkpoint


def srv_settings(cfg: DictConfig) -> SRVSettings:
    """SRV constants of a run config (``learn.*`` mirrors :class:`SRVSettings`)."""
    return SRVSettings(**{f.name: type(f.default)(cfg.learn[f.name]) for f in dataclasses.fields(SRVSettings)})


class Coordination:
    """Reinforcement and communication of B trials x N rams (the task's side).

    Args:
      cfg: run config (``reward.*``, ``comm.*``, ``learn.rate_hz``, ``seed``).
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial (its message-loss stream).
      max_force: ``(N,)`` each ram's F_max [N] (default ``reward.max_force`` for all;
        see ``RigDescription.allowable_force``).
    """

    def __init__(self, cfg: DictConfig, n_trials: int, n_rams: int = 2, *, trial_offset: int = 0,
                 max_force: np.ndarray | None = None) -> None:
        self.reward_shape = str(cfg.reward.shape)
        self.max_force = np.full(n_rams, float(cfg.reward.max_force)) if max_force is None else np.asarray(max_force, dtype=np.float64)
        self.comm: CommChannel | None = None
        if cfg.comm.enabled:
            rate_hz = float(cfg.learn.rate_hz)
            period = 1 if cfg.comm.period_s is None else int(round(cfg.comm.period_s * rate_hz))
            self.comm = CommChannel(
                n_trials,
                n_rams,
                period_instants=period,
                drop_prob=float(cfg.comm.drop_prob),
                seed=int(cfg.seed),
                trial_offset=trial_offset,
                gamma=float(cfg.comm.gamma),
                cap=float(cfg.comm.penalty_cap),
                topology=str(cfg.comm.topology),
            )
        self.instant = 0

    def reinforcement(
        self, force: np.ndarray, trajectory_error: np.ndarray, correction: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Each ram's reinforcement for its last action, at this learning instant.

        Args:
          force: ``(B, N)`` F(t) each ram reads [N].
          trajectory_error: ``(B, N)`` x^d - x [m].
          correction: ``(B, N)`` dx held since the last instant [m].

        Returns:
          ``(B, N)`` r - p_i, and the terms ``{"force_reward", "penalty"}``.
        """
        to_mm = 1e3
        r = reward(force, shape=self.reward_shape, max_force=self.max_force)
        penalty = np.zeros_like(r)
        if self.comm is not None:
            actuator_error_mm = to_mm * (trajectory_error + correction)
            self.comm.exchange(self.instant, actuator_error_mm)
            penalty = self.comm.penalties(actuator_error_mm, to_mm * correction)
        self.instant += 1
        return r - penalty, {"force_reward": r, "penalty": penalty}

    def last_message_mm(self) -> np.ndarray:
        """``(B, N, N - 1)`` the other rams' actuator errors [mm] each ram last received (0 before any)."""
        if self.comm is None:
            raise ValueError("no communication: comm.enabled is false")
        return self.comm.from_others()


class SRVAgent:
    """SRV learners of B trials x N rams with their safety rule (the agent's side).

    Args:
      cfg: run config (``learn.*``, ``seed``, ``init_from``).
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial.
      max_force: ``(N,)`` each ram's F_max [N] (default ``reward.max_force`` for all).
    """

    def __init__(self, cfg: DictConfig, n_trials: int, n_rams: int, *, trial_offset: int = 0,
                 max_force: np.ndarray | None = None) -> None:
        self.cfg = cfg
        self.max_force = np.full(n_rams, float(cfg.reward.max_force)) if max_force is None else np.asarray(max_force, dtype=np.float64)
        self.team = SRVTeam(n_trials, n_rams, srv_settings(cfg), seed=int(cfg.seed), trial_offset=trial_offset)
        if cfg.init_from:
            self.team.load_state_dict(load_checkpoint(cfg.init_from)["weights"])
        self.exploit_noise = bool(cfg.learn.exploit_noise)
        self.safety: SafetyRule | None = None

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Called when corrections begin, with each ram's P-only peak |F| [N] ``(B, N)`` (or ``(B,)``)."""
        rate_hz = float(self.cfg.learn.rate_hz)
        self.safety = SafetyRule(
            str(self.cfg.learn.safety),
            self.team,
            max_force=self.max_force,
            save_threshold=baseline_peak_force,
            window_instants=max(1, int(round(float(self.cfg.learn.rollback_window_s) * rate_hz))),
            trigger_fraction=float(self.cfg.learn.rollback_trigger),
        )

    def step(self, *, update: bool, force: np.ndarray, previous_force: np.ndarray, reinforcement: np.ndarray) -> np.ndarray:
        """Learn from ``reinforcement`` (if ``update``), apply the safety rule, act.

        Args:
          update: learn from the last action (false while exploiting).
          force: ``(B, N)`` F(t) [N]; previous_force: F(t - dt) [N].
          reinforcement: ``(B, N)`` for the last action.

        Returns:
          ``(B, N)`` new corrections [m].
        """
        assert self.safety is not None, "start() first"
        trigger = self.safety.triggered(force)
        if update:
            self.team.learn(reinforcement, mask=~trigger)
            self.safety.after_update(np.where(trigger, 0.0, force))
        self.safety.intervene(trigger)
        return self.team.act(force, previous_force, explore=update or self.exploit_noise)

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial (restores or re-inits, all rams)."""
        if self.safety is None:
            return np.zeros(self.team.n_trials, dtype=np.int64)
        return self.safety.interventions.sum(axis=1)


class LearningLoop:
    """The native trainer's learners: :class:`Coordination` + :class:`SRVAgent`.

    Args:
      cfg: run config.
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial (chunked studies).
      max_force: ``(N,)`` each ram's F_max [N] (default ``reward.max_force`` for all).
    """

    def __init__(self, cfg: DictConfig, n_trials: int, n_rams: int, *, trial_offset: int = 0,
                 max_force: np.ndarray | None = None) -> None:
        self.coordination = Coordination(cfg, n_trials, n_rams, trial_offset=trial_offset, max_force=max_force)
        self.agent = SRVAgent(cfg, n_trials, n_rams, trial_offset=trial_offset, max_force=max_force)
        self.signals: dict[str, np.ndarray] = {}

    @property
    def started(self) -> bool:
        """Whether :meth:`start` was called."""
        return self.agent.safety is not None

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Called when corrections begin, with each trial's P-only peak |F| [N]."""
        self.agent.start(baseline_peak_force)

    def step(
        self,
        *,
        update: bool,
        force: np.ndarray,
        previous_force: np.ndarray,
        trajectory_error: np.ndarray,
        correction: np.ndarray,
    ) -> np.ndarray:
        """One learning instant (see the module docstring); returns ``(B, N)`` corrections [m]."""
        reinforcement, terms = self.coordination.reinforcement(force, trajectory_error, correction)
        dx = self.agent.step(update=update, force=force, previous_force=previous_force, reinforcement=reinforcement)
        self.signals = {"reward": reinforcement, "penalty": terms["penalty"], **self.agent.team.signals}
        return dx

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial."""
        return self.agent.interventions
