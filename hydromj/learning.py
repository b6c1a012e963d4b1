"""The learning side of a run, split at the environment/agent seam.

At every learning instant of the learning and exploit phases, for B trials:

1. :class:`Coordination` (the environment's side): each ram reads its load
   cell F(t) and, with communication on, exchanges its actuator position
   error; it is told the reinforcement r = r(|F|) (Fig. 4) minus its penalty
   (Eqs. 16-17) for the action it took one period earlier.
2. :class:`GuardedAgent` (the agent's side): any agent of
   :mod:`hydromj.agents.registry` (``agent=srv`` by default) learns from that
   (learning phase only, if it learns), the safety rule may restore or
   re-initialise it (if it can, :class:`hydromj.agents.base.Recoverable`), and
   it chooses a new correction dx, held until the next instant.

:class:`LearningLoop` joins the two for the native trainer; the RL environments
(``hydromj.envs``) use :class:`Coordination` and leave the agent to the user.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig

from hydromj import config as config_mod
from hydromj import faults
from hydromj.agents import get_spec
from hydromj.agents.base import Agent, AgentContext, Observation, Recoverable, Respond
from hydromj.agents.comm import CommChannel
from hydromj.agents.reward import reward
from hydromj.agents.safety import SafetyRule
from hydromj.protocol import first_correction_s

if TYPE_CHECKING:
    from hydromj.rig import RigDescription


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

    def __init__(
        self,
        cfg: DictConfig,
        n_trials: int,
        n_rams: int = 2,
        *,
        trial_offset: int = 0,
        max_force: np.ndarray | None = None,
    ) -> None:
        self.reward_shape = str(cfg.reward.shape)
        self.max_force = (
            np.full(n_rams, float(cfg.reward.max_force))
            if max_force is None
            else np.asarray(max_force, dtype=np.float64)
        )
        rate_hz = float(cfg.learn.rate_hz)
        self.period_s = 1.0 / rate_hz
        self.first_instant_s = first_correction_s(config_mod.protocol(cfg))
        self.comm: CommChannel | None = None
        if cfg.comm.enabled:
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
                timeout_instants=int(round(float(cfg.comm.timeout_s) * rate_hz)),
                faults=faults.CommFaults(
                    faults.schedule(cfg),
                    n_trials,
                    n_rams,
                    trial_offset=trial_offset,
                    seed=int(cfg.seed),
                    period_s=self.period_s,
                ),
            )
        self.instant = 0

    @property
    def time_s(self) -> float:
        """The run's time at the next learning instant [s] (corrections start after the baseline)."""
        return self.first_instant_s + self.instant * self.period_s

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
            self.comm.exchange(self.instant, actuator_error_mm, self.time_s)
            penalty = self.comm.penalties(actuator_error_mm, to_mm * correction)
        self.instant += 1
        return r - penalty, {"force_reward": r, "penalty": penalty}

    def last_message_mm(self) -> np.ndarray:
        """``(B, N, N - 1)`` the other rams' actuator errors [mm] each ram last received (0 before any)."""
        if self.comm is None:
            raise ValueError("no communication: comm.enabled is false")
        return self.comm.from_others()


def make_agent(
    cfg: DictConfig,
    n_trials: int,
    n_rams: int,
    *,
    rig: RigDescription | None = None,
    trial_offset: int = 0,
    max_force: np.ndarray | None = None,
    respond: Respond | None = None,
) -> Agent:
    """The agent ``cfg.agent`` for B = ``n_trials`` trials x ``n_rams`` rams, from its typed settings.

    Args:
      rig: the rig description (agents that identify the plant use ``respond`` on it).
      respond: how the rig's load cells answer held corrections (:data:`hydromj.agents.base.Respond`);
        the run loop gives :func:`hydromj.runner.cell_response`.
    """
    forces = (
        np.full(n_rams, float(cfg.reward.max_force)) if max_force is None else np.asarray(max_force, dtype=np.float64)
    )
    spec = get_spec(str(cfg.agent))
    context = AgentContext(
        rig=rig,
        n_trials=n_trials,
        n_rams=n_rams,
        trial_offset=trial_offset,
        max_force=forces,
        period_s=config_mod.learning_period(cfg),
        seed=int(cfg.seed),
        name=str(cfg.agent),
        init_from=None if cfg.init_from is None else str(cfg.init_from),
        settings=config_mod.agent_settings(cfg, spec),
        respond=respond,
    )
    return spec.factory(context)


class GuardedAgent:
    """An agent with its safety rule (the agent's side of the seam).

    Args:
      agent: any :class:`hydromj.agents.base.Agent`; the safety rule
        (``learn.safety``) guards it if it is :class:`~hydromj.agents.base.Recoverable`.
      cfg: run config (``learn.*``).
      max_force: ``(N,)`` each ram's F_max [N] (default ``reward.max_force`` for all).
    """

    def __init__(self, agent: Agent, cfg: DictConfig, max_force: np.ndarray | None = None) -> None:
        self.agent = agent
        self.cfg = cfg
        self.max_force = (
            np.full(agent.n_rams, float(cfg.reward.max_force))
            if max_force is None
            else np.asarray(max_force, dtype=np.float64)
        )
        self.exploit_noise = bool(cfg.learn.exploit_noise)
        self.safety: SafetyRule | None = None
        self.started = False
        shape = (agent.n_trials, agent.n_rams)
        self.nonfinite_resets = np.zeros(shape, dtype=np.int64)
        """``(B, N)`` times a ram's correction came out non-finite (its networks re-drawn if the agent can)."""
        self._nonfinite = np.zeros(shape, dtype=bool)

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Called when corrections begin, with each ram's P-only peak |F| [N] ``(B, N)`` (or ``(B,)``)."""
        self.started = True
        if not isinstance(self.agent, Recoverable):
            return
        rate_hz = float(self.cfg.learn.rate_hz)
        self.safety = SafetyRule(
            str(self.cfg.learn.safety),
            self.agent,
            max_force=self.max_force,
            save_threshold=baseline_peak_force,
            window_instants=max(1, int(round(float(self.cfg.learn.rollback_window_s) * rate_hz))),
            trigger_fraction=float(self.cfg.learn.rollback_trigger),
        )

    def step(
        self, *, update: bool, observation: Observation, reinforcement: np.ndarray, corrupt: np.ndarray | None = None
    ) -> np.ndarray:
        """Learn from ``reinforcement`` (if ``update``), apply the safety rule, act.

        A ram whose last correction was non-finite (its weights, say) neither
        learns nor counts towards a good window this instant, gets fresh
        networks (a :class:`Recoverable` agent) and meanwhile holds dx = 0.

        Args:
          update: learn from the last action (false while exploiting).
          observation: what each ram measures now.
          reinforcement: ``(B, N)`` for the last action.
          corrupt: ``(B, N)`` rams whose weights a fault turns non-finite now (``faults.weights_nonfinite``).

        Returns:
          ``(B, N)`` new corrections [m], finite.
        """
        assert self.started, "start() first"
        force = observation.force
        trigger = self.safety.triggered(force) if self.safety is not None else None
        bad = self._nonfinite
        if update:
            keep = None if trigger is None else ~trigger
            if bad.any():
                keep = ~bad if keep is None else keep & ~bad
            self.agent.learn(reinforcement, mask=keep)
            if self.safety is not None:
                assert trigger is not None  # computed above whenever there is a safety rule
                self.safety.after_update(np.where(bad, np.inf, np.where(trigger, 0.0, force)))
        if self.safety is not None:
            assert trigger is not None
            self.safety.intervene(trigger)
        if bad.any():
            self.nonfinite_resets += bad
            if isinstance(self.agent, Recoverable):
                self.agent.reinitialize(bad)
        if corrupt is not None and corrupt.any():
            faults.LearnerFaults.corrupt(self.agent, corrupt)
        dx = self.agent.act(observation, explore=update or self.exploit_noise)
        finite = np.isfinite(dx)
        self._nonfinite = ~finite
        return dx if finite.all() else np.where(finite, dx, 0.0)

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial (restores or re-inits, all rams)."""
        return self.per_ram_interventions().sum(axis=1)

    def per_ram_interventions(self) -> np.ndarray:
        """``(B, N)`` safety interventions of each ram."""
        if self.safety is None:
            return np.zeros((self.agent.n_trials, self.agent.n_rams), dtype=np.int64)
        return self.safety.interventions


class LearningLoop:
    """The native trainer's learners: :class:`Coordination` + the configured agent with its safety rule.

    Args:
      cfg: run config (``agent``: which agent, default ``srv``).
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial (chunked studies).
      max_force: ``(N,)`` each ram's F_max [N] (default ``reward.max_force`` for all).
      rig: the rig description.
      agent: use this agent instead of building ``cfg.agent``.
      respond: how the rig's load cells answer held corrections (for agents that identify the plant).
    """

    def __init__(
        self,
        cfg: DictConfig,
        n_trials: int,
        n_rams: int,
        *,
        trial_offset: int = 0,
        max_force: np.ndarray | None = None,
        rig: RigDescription | None = None,
        agent: Agent | None = None,
        respond: Respond | None = None,
    ) -> None:
        self.coordination = Coordination(cfg, n_trials, n_rams, trial_offset=trial_offset, max_force=max_force)
        if agent is None:
            agent = make_agent(
                cfg, n_trials, n_rams, rig=rig, trial_offset=trial_offset, max_force=max_force, respond=respond
            )
        self.agent = agent
        self.guard = GuardedAgent(agent, cfg, max_force)
        self.signals: dict[str, np.ndarray] = {}
        self.faults = faults.LearnerFaults(faults.schedule(cfg), n_trials, n_rams, trial_offset=trial_offset)

    @property
    def started(self) -> bool:
        """Whether :meth:`start` was called."""
        return self.guard.started

    @property
    def safety(self) -> SafetyRule | None:
        """The safety rule (None for an agent it cannot guard)."""
        return self.guard.safety

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Called when corrections begin, with each trial's P-only peak |F| [N]."""
        self.guard.start(baseline_peak_force)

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
        corrupt = self.faults.due(self.coordination.time_s) if self.faults.pending else None
        reinforcement, terms = self.coordination.reinforcement(force, trajectory_error, correction)
        messages = self.coordination.last_message_mm() if self.coordination.comm is not None else None
        observation = Observation(
            force=force,
            previous_force=previous_force,
            trajectory_error=trajectory_error,
            correction=correction,
            messages_mm=messages,
        )
        dx = self.guard.step(update=update, observation=observation, reinforcement=reinforcement, corrupt=corrupt)
        self.signals = {"reward": reinforcement, "penalty": terms["penalty"], **self.agent.signals}
        return dx

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial."""
        return self.guard.interventions

    def weights(self) -> dict | None:
        """The agent's final parameters (``checkpoint.pt``), or None if it has none."""
        return self.agent.state() or None

    def fault_counts(self) -> dict[str, np.ndarray]:
        """Per-trial ``(B,)`` counts of what the learners met: non-finite corrections, message timeouts."""
        comm = self.coordination.comm
        return {
            "nonfinite_resets": self.guard.nonfinite_resets.sum(axis=1),
            "comm_timeouts": comm.timeouts.copy() if comm is not None else np.zeros(self.agent.n_trials, np.int64),
        }
