"""The methods, the cases and the fixed interface every deep-RL policy acts through."""

from __future__ import annotations

from dataclasses import dataclass

from hydromj.agents import AgentSpec, specs


def _methods(*compared: str) -> tuple[str, ...]:
    """The methods of the agents compared as one of ``compared`` (each agent's own and its ``_comm`` one)."""
    return tuple(m for spec in specs() if spec.compared in compared for m in spec.methods)


METHODS = _methods("fixed", "online", "central", "independent")
"""Every method: each compared agent (:attr:`hydromj.agents.AgentSpec.compared`), and ``NAME_comm`` for those
compared with messages, in the agents' registration order."""
CENTRAL_RL = _methods("central")
"""One central Stable-Baselines3 policy over every ram, through the Gymnasium vector env."""
INDEPENDENT_RL = _methods("independent")
"""One PPO policy per ram (no parameter sharing) through the PettingZoo env: the SRV learners' deep-RL analogue."""
DEEP_RL = CENTRAL_RL + INDEPENDENT_RL
ONLINE = _methods("online")
"""Learners that learn online, in the run's learning phase."""


BENCHMARK = "p_only"
"""The method every other is measured against: the position loops alone (its level is each plot's dashed line)."""
BOUND = "oracle"
"""The method that knows the plan: the level a learner can reach (each plot's dotted line)."""


def method_agent(method: str) -> tuple[AgentSpec, bool]:
    """The agent a method runs and whether with messages (``comm=true``)."""
    for spec in specs():
        if method in spec.methods:
            return spec, method != spec.name
    raise ValueError(f"method {method}: allowed: {', '.join(METHODS)}")


def method_overrides(method: str) -> list[str]:
    """The run-config overrides of a method: its agent, and ``comm=`` for an agent compared with and without."""
    spec, comm = method_agent(method)
    if not spec.compared_with_messages and spec.compared == "fixed":
        return [f"agent={spec.name}"]
    return [f"agent={spec.name}", f"comm={'true' if comm else 'false'}"]


METHOD_OVERRIDES: dict[str, list[str]] = {m: method_overrides(m) for m in METHODS}


@dataclass(frozen=True)
class Case:
    """One rig and task of the comparison."""

    name: str
    rig: str
    task: str
    overrides: tuple[str, ...]
    frozen_from: str | None = None
    """Also evaluate the deep-RL policies trained on this case, frozen (the paper's generalisation question)."""
    independent: bool = True
    """Whether the per-ram learners (``ippo``, ``ippo_comm``) are trained on it."""


CASES: dict[str, Case] = {
    "sine": Case("sine", "simulation", "sine", ("rig=simulation", "task=sine")),
    "stiffness": Case("stiffness", "simulation", "stiffness", ("rig=simulation", "task=stiffness"), "sine", False),
    "stopstart": Case(
        "stopstart",
        "simulation",
        "stopstart",
        ("rig=simulation", "task=stopstart", "task.phase_order=[baseline,learning,exploit]"),
        "sine",
        False,
    ),
    "chain3": Case("chain3", "chain", "sine", ("rig=chain", "rig.n_rams=3", "task=sine")),
    "two_arms": Case("two_arms", "two_arms", "carry", ("rig=two_arms", "task=carry")),
}

FORCE_UNIT_N = 10.0
"""The policies see every observation entry divided by this (forces [N]: tens; messages [mm]: a few)."""
ACTION_UNIT_M = 0.005
"""A policy action of 1 is a 5 mm correction: the scale a network starts at. The oracle's exploit corrections
peak at 1.2-5.6 mm over the five cases (each row of ``compare.json`` records ``correction_peak_m``)."""
ACTION_LIMIT_M = 0.05
"""Corrections are clipped to +/- 50 mm, one physical bound for every rig: the envs' nominal action bound and
the admittance law's own clip. Every comparator's unclipped corrections stay inside it (the oracle peaks at
17 mm, the first instant of a run included; the admittance law at its own 50 mm clip in a run's first instants
and at 42 mm while it oscillates on the stiffer object), so through this interface they reach their unclipped
forces (``tests/test_compare.py``); at the former 2 mm they did not."""
RL_ENVS = 16
"""Rigs per central deep-RL training vector env."""
WINDOW_S = 1.0
"""Window of the learning-time measure [s]."""
SRV_CURVE_S = (5.0, 10.0, 20.0, 30.0, 60.0)
"""Online learning lengths of the SRV learning curves [s of simulated experience]."""
CHECKPOINTS = (0.25, 0.5, 1.0)
"""Fractions of a deep-RL budget at which its policy is saved and evaluated (the learning curves)."""
