"""The learning side of a run: rewards, communication, safety, SRV agents.

At every learning instant of the learning and exploit phases, for B trials:

1. each ram reads its load cell F(t) and, with communication on, exchanges its
   actuator position error;
2. it receives reinforcement r = r(|F|) (Fig. 4) minus its penalty (Eqs. 16-17)
   for the action it took one period earlier, and learns from it (learning
   phase only);
3. the safety rule may restore or re-initialise its networks;
4. it chooses a new correction dx, held until the next instant.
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


class LearningLoop:
    """Learners of B trials x N rams and everything around them.

    Args:
      cfg: run config.
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial (chunked studies).
    """

    def __init__(self, cfg: DictConfig, n_trials: int, n_rams: int, *, trial_offset: int = 0) -> None:
        self.cfg = cfg
        self.team = SRVTeam(n_trials, n_rams, srv_settings(cfg), seed=int(cfg.seed), trial_offset=trial_offset)
        if cfg.init_from:
            self.team.load_state_dict(load_checkpoint(cfg.init_from)["weights"])
        self.rate_hz = float(cfg.learn.rate_hz)
        self.max_force = float(cfg.reward.max_force)
        self.comm = None
        if cfg.comm.enabled:
            period = 1 if cfg.comm.period_s is None else int(round(cfg.comm.period_s * self.rate_hz))
            self.comm = CommChannel(
                n_trials,
                period_instants=period,
                drop_prob=float(cfg.comm.drop_prob),
                seed=int(cfg.seed),
                trial_offset=trial_offset,
                gamma=float(cfg.comm.gamma),
                cap=float(cfg.comm.penalty_cap),
            )
        self.reward_shape = str(cfg.reward.shape)
        self.exploit_noise = bool(cfg.learn.exploit_noise)
        self.safety: SafetyRule | None = None
        self.instant = 0
        self.runaway = np.zeros(n_trials, dtype=bool)
        self.runaway_time_s = np.full(n_trials, np.nan)
        self.signals: dict[str, np.ndarray] = {}

    def start(self, baseline_peak_force: np.ndarray) -> None:
        """Called when learning begins, with each trial's P-only peak |F| [N]."""
        self.safety = SafetyRule(
            str(self.cfg.learn.safety),
            self.team,
            max_force=self.max_force,
            save_threshold=baseline_peak_force,
            window_instants=max(1, int(round(float(self.cfg.learn.rollback_window_s) * self.rate_hz))),
            trigger_fraction=float(self.cfg.learn.rollback_trigger),
        )

    def step(
        self,
        *,
        update: bool,
        force: np.ndarray,
        previous_force: np.ndarray,
        trajectory_error: np.ndarray,
        correction: np.ndarray,
    ) -> np.ndarray:
        """One learning instant.

        Args:
          update: learn from the last action (false while exploiting).
          force: ``(B, N)`` F(t) each ram reads [N].
          previous_force: ``(B, N)`` F(t - dt) [N].
          trajectory_error: ``(B, N)`` x^d - x [m].
          correction: ``(B, N)`` dx held since the last instant [m].

        Returns:
          ``(B, N)`` new corrections [m].
        """
        assert self.safety is not None, "start() first"
        to_mm = 1e3
        r = reward(force, shape=self.reward_shape, max_force=self.max_force)
        penalty = np.zeros_like(r)
        if self.comm is not None:
            actuator_error_mm = to_mm * (trajectory_error + correction)
            self.comm.exchange(self.instant, actuator_error_mm)
            penalty = self.comm.penalties(actuator_error_mm, to_mm * correction)
        reinforcement = r - penalty
        trigger = self.safety.triggered(force)
        if update:
            self.team.learn(reinforcement, mask=~trigger)
            self.safety.after_update(np.where(trigger, 0.0, force))
        self.safety.intervene(trigger)
        explore = update or self.exploit_noise
        dx = self.team.act(force, previous_force, explore=explore)
        self.instant += 1
        self.signals = {"reward": reinforcement, "penalty": penalty, **self.team.signals}
        return dx

    def observe(self, t0: float, dt: float, force: np.ndarray) -> None:
        """Flag trials whose |F| reached F_max in this period's samples ``(n, B)``."""
        hit = np.abs(force) >= self.max_force
        new = hit.any(axis=0) & ~self.runaway
        if new.any():
            first = hit.argmax(axis=0)
            self.runaway_time_s[new] = t0 + first[new] * dt
            self.runaway |= new

    @property
    def interventions(self) -> np.ndarray:
        """``(B,)`` safety interventions per trial (restores or re-inits, all rams)."""
        if self.safety is None:
            return np.zeros(self.team.n_trials, dtype=np.int64)
        return self.safety.interventions.sum(axis=1)
