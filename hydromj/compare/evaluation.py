"""Evaluating one method on one case: the same rig, sensors, protocol and evaluation trials for all."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from hydromj.agents.base import Agent, Observation
from hydromj.agents.observation import PolicyUnits
from hydromj.compare.cases import BENCHMARK, METHOD_OVERRIDES, ONLINE, WINDOW_S, Case


class LearningCurve:
    """Per-trial rms of the object's internal force in windows of :data:`WINDOW_S` from the learning phase's start."""

    def __init__(self) -> None:
        self.sumsq: list[np.ndarray] = []
        self.count: list[int] = []
        self.start: float | None = None

    def on_period(self, record) -> None:
        if record.phase.name != "learning":
            return
        if self.start is None:
            self.start = float(record.t[0])
        k = int((float(record.t[0]) - self.start) // WINDOW_S)
        while len(self.sumsq) <= k:
            self.sumsq.append(np.zeros(record.springs.shape[1]))
            self.count.append(0)
        self.sumsq[k] += np.mean(record.springs**2, axis=2).sum(axis=0)
        self.count[k] += record.springs.shape[0]

    def time_to(self, threshold: np.ndarray) -> np.ndarray:
        """``(B,)`` simulated seconds from the learning start until a window's rms <= ``threshold`` (NaN: never)."""
        if not self.sumsq:
            return np.full(np.shape(threshold), np.nan)
        rms = np.sqrt(np.stack(self.sumsq) / np.asarray(self.count)[:, None])  # (windows, B)
        reached = rms <= threshold[None, :]
        first = np.where(reached.any(axis=0), reached.argmax(axis=0) + 1.0, np.nan)
        return first * WINDOW_S


class ThroughPolicyUnits:
    """Any agent's corrections passed through the deep-RL policies' action interface.

    Its correction dx is expressed as a policy action dx / ``action_unit_m`` and
    mapped back by :meth:`PolicyUnits.action` (the same clip to +/- ``action_limit_m``
    a trained policy's action gets): so a comparator run this way shows what
    that interface lets a perfect policy do.
    """

    def __init__(self, agent: Agent, units: PolicyUnits) -> None:
        self.agent, self.units = agent, units
        self.n_trials, self.n_rams = agent.n_trials, agent.n_rams

    @property
    def signals(self) -> dict[str, np.ndarray]:
        return self.agent.signals

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:
        return self.units.action(self.agent.act(observation, explore=explore) / self.units.action_unit_m)

    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:
        self.agent.learn(reinforcement, mask)

    def state(self) -> dict[str, Any]:
        return self.agent.state()

    def load_state(self, state: dict[str, Any]) -> None:
        self.agent.load_state(state)


class PolicyBlocks:
    """Frozen agents over consecutive blocks of one run's trials: policy s acts on its own block.

    So the policies of every training seed are evaluated in one batched run
    (trials ``s * block .. (s + 1) * block - 1`` for policy s), exactly as
    one run per policy over those trials would (each trial's streams are its own).
    """

    def __init__(self, agents: list[Agent]) -> None:
        self.agents = agents
        self.sizes = [a.n_trials for a in agents]
        self.n_trials, self.n_rams = sum(self.sizes), agents[0].n_rams
        self.signals: dict[str, np.ndarray] = {}

    def _blocks(self):
        start = 0
        for agent, size in zip(self.agents, self.sizes):
            yield agent, slice(start, start + size)
            start += size

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:
        def block(rows: slice) -> Observation:
            return Observation(
                force=observation.force[rows],
                previous_force=observation.previous_force[rows],
                trajectory_error=observation.trajectory_error[rows],
                correction=observation.correction[rows],
                messages_mm=None if observation.messages_mm is None else observation.messages_mm[rows],
            )

        return np.concatenate([agent.act(block(rows), explore=explore) for agent, rows in self._blocks()])

    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:
        for agent, rows in self._blocks():
            agent.learn(reinforcement[rows], None if mask is None else mask[rows])

    def state(self) -> dict[str, Any]:
        return {}

    def load_state(self, state: dict[str, Any]) -> None:  # noqa: ARG002
        """Frozen policies: nothing to load."""


def evaluate(
    method: str,
    case: Case,
    trials: int,
    *,
    trial_offset: int = 0,
    policy: str | list[str] | None = None,
    learn_s: float | None = None,
    through: PolicyUnits | None = None,
) -> dict[str, Any]:
    """Run one method on one case (evaluation seed 0, trials ``trial_offset`` .. + ``trials``).

    Args:
      policy: a trained policy to evaluate (deep RL: ``init_from``), or several: ``trials`` split into
        equal consecutive blocks, one per policy (:class:`PolicyBlocks`), in one run.
      learn_s: another length of the learning phase [s] (the SRV learning curve).
      through: pass the agent's corrections through this action interface (:class:`ThroughPolicyUnits`).

    Returns:
      Per-trial exploit ``rms``, ``p2p`` [N], ``sharing_ok`` (1/0, NaN where it cannot be judged),
      ``correction_peak_m`` (largest |correction| of any ram over the run), the run's ``runaways``,
      ``learning_time_s`` (online learners), the global ``trials`` it ran and ``wall_s``.
    """
    import torch  # start-up: torch (~1 s) only where a network is built
    from omegaconf import read_write  # start-up: with the config, below

    from hydromj import config  # start-up: the config's imports only when the command runs
    from hydromj.learning import LearningLoop, make_agent  # start-up: the learners (torch) only where they learn
    from hydromj.runner import cell_response, run  # start-up: the run loop (MuJoCo, numba) only once valid

    torch.set_num_threads(1)
    overrides = [*case.overrides, *METHOD_OVERRIDES[method], f"trials={trials}", "seed=0", "record.mcap=false"]
    policies = [policy] if isinstance(policy, str) else list(policy or [])
    if trials % max(1, len(policies)):
        raise ValueError(f"trials={trials}: must split evenly over {len(policies)} policies")
    if policies:
        overrides.append(f"init_from={policies[0]}")
    if learn_s is not None:
        overrides.append(f"task.learn_s={learn_s:g}")
    cfg, rig = config.load(overrides)
    assert rig is not None  # a run config's checks build its rig
    curve, peak = LearningCurve(), _PeakCorrection()

    def learners(episode):
        blocks = None
        if len(policies) > 1:
            block = episode.n_rigs // len(policies)
            agents = []
            for s, path in enumerate(policies):
                one = cfg.copy()
                with read_write(one):
                    one.init_from = path
                agents.append(
                    make_agent(
                        one,
                        block,
                        episode.n_rams,
                        rig=rig,
                        trial_offset=trial_offset + s * block,
                        max_force=episode.max_force,
                    )
                )
            blocks = PolicyBlocks(agents)
        loop = LearningLoop(
            cfg,
            episode.n_rigs,
            episode.n_rams,
            trial_offset=trial_offset,
            max_force=episode.max_force,
            rig=rig,
            agent=blocks,
            respond=cell_response(cfg, rig),
        )
        if through is not None:
            loop.agent = loop.guard.agent = ThroughPolicyUnits(loop.agent, through)
        return loop

    start = time.perf_counter()
    result = run(
        cfg,
        progress=False,
        trace_rigs=(),
        observers=[curve, peak],
        rig=rig,
        trial_offset=trial_offset,
        learners=learners,
    )
    exploit = result.phases["exploit"]
    rms = np.asarray(exploit["internal_rms_force_N"], dtype=float)
    return {
        "rms": rms.tolist(),
        "p2p": np.asarray(exploit["internal_p2p_force_N"], dtype=float).tolist(),
        "sharing_ok": _sharing(method, exploit, trials).tolist(),
        "correction_peak_m": peak.peak.tolist(),
        "runaways": int(np.sum(result.extra.get("runaway", np.zeros(trials)))),
        "learning_time_s": curve.time_to(2.0 * rms).tolist() if method in ONLINE else [],
        "trials": list(range(trial_offset, trial_offset + trials)),
        "wall_s": time.perf_counter() - start,
    }


class _PeakCorrection:
    """Observer: each trial's largest |correction| of any ram over the run [m]."""

    def __init__(self) -> None:
        self.peak = np.zeros(0)

    def on_period(self, record) -> None:
        here = np.abs(record.correction).max(axis=1)
        self.peak = here if self.peak.size == 0 else np.maximum(self.peak, here)


def _sharing(method: str, exploit: dict[str, Any], trials: int) -> np.ndarray:
    """``(B,)`` whether each trial shares well (1/0), NaN where it cannot be judged.

    No corrections (the benchmark, :data:`BENCHMARK`) share nothing; a task whose baseline is a dwell
    (stop-start) has no target c_i* to judge against.
    """
    target = np.asarray(exploit.get("sharing_target", np.full((trials, 1), np.nan)), dtype=float)
    if method == BENCHMARK or "sharing_ok" not in exploit:
        return np.full(trials, np.nan)
    ok = np.asarray(exploit["sharing_ok"], dtype=float)
    return np.where(np.isfinite(target).all(axis=-1), ok, np.nan)
