"""Agents by name (``agent=NAME`` on the command line), as ``mujoco_playground``'s ``registry.load``.

from hydromj.agents import registry
agent = registry.load("oracle", context)      # an unknown name: ValueError listing the names
registry.register("mine", MyAgent)            # any callable context -> Agent
"""

from __future__ import annotations

from collections.abc import Callable

from hydromj.agents.base import Agent, AgentContext


def _srv(context: AgentContext) -> Agent:
    from hydromj.agents.srv import SRVAgent  # start-up: torch only for the agents built on it

    return SRVAgent(context)


def _classical(name: str) -> Callable[[AgentContext], Agent]:
    def make(context: AgentContext) -> Agent:
        from hydromj.agents import classical  # start-up: each agent module only when that agent is built

        return {
            "p_only": classical.POnlyAgent,
            "admittance": classical.AdmittanceAgent,
            "oracle": classical.OracleAgent,
        }[name](context)

    return make


def _ippo(context: AgentContext) -> Agent:
    from hydromj.agents.ippo import IPPOAgent  # start-up: torch only for the agents built on it

    return IPPOAgent(context)


def _policy(context: AgentContext) -> Agent:
    from hydromj.agents.policy import PolicyAgent  # start-up: stable-baselines3 only for a trained policy

    return PolicyAgent(context)


_REGISTRY: dict[str, Callable[[AgentContext], Agent]] = {
    "srv": _srv,
    "p_only": _classical("p_only"),
    "admittance": _classical("admittance"),
    "oracle": _classical("oracle"),
    "ppo": _policy,
    "sac": _policy,
    "ippo": _ippo,
}

LEARNS_ONLINE = ("srv",)
"""Agents that update their parameters during the learning phase."""


def names() -> tuple[str, ...]:
    """Every registered agent name."""
    return tuple(_REGISTRY)


def register(name: str, factory: Callable[[AgentContext], Agent]) -> None:
    """Make ``agent=name`` build ``factory(context)``."""
    _REGISTRY[name] = factory


def load(name: str, context: AgentContext) -> Agent:
    """The agent ``name`` for the run of ``context``.

    Raises:
      ValueError: an unknown name (the message lists the registered ones).
    """
    if name not in _REGISTRY:
        raise ValueError(f"agent={name}: allowed: {', '.join(_REGISTRY)}")
    return _REGISTRY[name](context)
