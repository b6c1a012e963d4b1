"""The SRV learners driven through the PettingZoo interface (same learner, same physics).

``run_srv(env)`` plays one episode of :class:`DualRamParallelEnv` with
:class:`hydromj.learning.GuardedAgent` (SRV agents and their safety rule) acting on the agents' observations and
learning from their rewards; its metrics equal the native trainer's
(``python -m hydromj.train ... trials=1``) for the same config and seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hydromj.agents.base import Observation
from hydromj.envs.pettingzoo_env import DualRamParallelEnv
from hydromj.learning import GuardedAgent, make_agent


def run_srv(env: DualRamParallelEnv, seed: int | None = None) -> dict[str, Any]:
    """One episode with SRV agents; returns the environment's metrics.

    The agents see only what the env gives each of them: its force readings
    (observation), its reward, the phase and the P-only baseline peak (info).
    """
    agents = env.possible_agents
    max_force = env.core.episode.max_force
    learner = GuardedAgent(make_agent(env.cfg, 1, len(agents), max_force=max_force), env.cfg, max_force)
    observations, infos = env.reset(seed=seed)
    learner.start(np.array([[infos[a]["baseline_peak_force_N"] for a in agents]]))
    rewards = {a: 0.0 for a in agents}  # nothing to learn from at the first instant
    while env.agents:
        force = np.array([[observations[a][0] for a in agents]])
        previous = np.array([[observations[a][1] for a in agents]])
        reinforcement = np.array([[rewards[a] for a in agents]])
        # Only F(t) and F(t - dt) reach the SRV networks; the other fields stay unused.
        observation = Observation(
            force=force, previous_force=previous, trajectory_error=np.zeros_like(force), correction=np.zeros_like(force)
        )
        dx = learner.step(
            update=infos[agents[0]]["phase"] == "learning", observation=observation, reinforcement=reinforcement
        )
        observations, rewards, _, _, infos = env.step({a: dx[0, i : i + 1] for i, a in enumerate(agents)})
    metrics = env.core.metrics()
    metrics["reinits"] = learner.interventions
    return metrics
