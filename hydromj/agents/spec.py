"""What an agent is, on one record: :class:`AgentSpec`, and the registry of them by name.

Every question the rest of hydromj asks about an agent (does it need torch,
does it learn online, what file does it load, can it run in a deployment's
learner processes, how does the comparison train it) is answered by its spec,
never by its name, as Stable-Baselines3 keeps what an algorithm is on its
class. Built-in agents are registered here; a distribution adds one through
the entry-point group ``hydromj.agents`` whose object is an :class:`AgentSpec`
(read once, the first time a name is looked up)::

    # pyproject.toml of the distribution
    [project.entry-points."hydromj.agents"]
    mine = "my_package.agent:SPEC"

and ``agent=mine`` then works in every command. From Python,
:func:`register` does the same for one process.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from importlib import metadata
from typing import Any, Literal

from hydromj.agents.base import Agent, AgentContext
from hydromj.agents.settings import AdmittanceSettings, SRVSettings

Compared = Literal["fixed", "online", "central", "independent"]
"""How ``hydromj.compare`` runs an agent: ``fixed`` evaluated as built; ``online`` learning in the run's learning
phase; ``central`` one Stable-Baselines3 policy over every actuator, trained through the Gymnasium vector env;
``independent`` one policy per agent, trained through the PettingZoo env."""
ENTRY_POINT_GROUP = "hydromj.agents"


@dataclasses.dataclass(frozen=True)
class AgentSpec:
    """An agent's name, how it is built and what it can do.

    Attributes:
      name: ``agent=NAME``.
      factory: builds the agent for a run (``context.settings`` holds its settings); imports what it needs
        inside, so that naming an agent costs nothing until it is built.
      summary: one line for ``--help`` and the docs.
      settings: the dataclass of its own settings (``context.settings`` is one), or None.
      config_section: the run config's section whose keys mirror ``settings``' fields (``learn``), or None.
      needs_torch: its factory imports torch.
      learns_online: it updates its parameters in the learning phase (the weight faults apply to it, and the
        safety rules guard it when it is also :class:`hydromj.agents.base.Recoverable`).
      loads_checkpoint: ``init_from=`` may give it a hydromj checkpoint of its weights.
      policy_suffix: it evaluates a saved policy, ``init_from=PATH`` ending so (required), or None.
      deployable: it runs in ``hydromj.deploy``'s learner processes (one agent a process, its own sensors only).
      compared: how ``hydromj.compare`` runs it (:data:`Compared`), or None: not compared.
      compared_with_messages: the comparison also runs it with ``comm=true``, as method ``NAME_comm``.
    """

    name: str
    factory: Callable[[AgentContext], Agent]
    summary: str = ""
    settings: type | None = None
    config_section: str | None = None
    needs_torch: bool = False
    learns_online: bool = False
    loads_checkpoint: bool = False
    policy_suffix: str | None = None
    deployable: bool = False
    compared: Compared | None = "fixed"
    compared_with_messages: bool = False

    def __post_init__(self) -> None:
        name: Any = self.name  # any object a distribution's entry point may give
        if not (isinstance(name, str) and name.isidentifier()):
            raise ValueError(f"AgentSpec.name={self.name!r}: allowed: a Python identifier")
        if not callable(self.factory):
            raise ValueError(f"AgentSpec({self.name}).factory: must be callable (context -> Agent)")
        if (self.settings is None) != (self.config_section is None):
            raise ValueError(f"AgentSpec({self.name}): settings and config_section go together")
        if self.settings is not None and not dataclasses.is_dataclass(self.settings):
            raise ValueError(f"AgentSpec({self.name}).settings: must be a dataclass type")
        if self.policy_suffix is not None and not self.policy_suffix.startswith("."):
            raise ValueError(f"AgentSpec({self.name}).policy_suffix={self.policy_suffix!r}: must start with '.'")
        if self.compared not in (None, "fixed", "online", "central", "independent"):
            raise ValueError(f"AgentSpec({self.name}).compared={self.compared!r}: allowed: {Compared}")

    @property
    def methods(self) -> tuple[str, ...]:
        """Its methods in ``hydromj.compare``: ``NAME``, and ``NAME_comm`` when compared with messages."""
        if self.compared is None:
            return ()
        return (self.name, f"{self.name}_comm") if self.compared_with_messages else (self.name,)


def _built(module: str, name: str) -> Callable[[AgentContext], Agent]:
    """A factory building ``module.name(context)``, importing ``module`` only then (start-up: torch and
    Stable-Baselines3 only for the agents built on them)."""

    def build(context: AgentContext) -> Agent:
        return getattr(importlib.import_module(module), name)(context)

    build.__qualname__ = f"{module}.{name}"
    return build


_srv = _built("hydromj.agents.srv", "SRVAgent")
_p_only = _built("hydromj.agents.classical", "POnlyAgent")
_admittance = _built("hydromj.agents.classical", "AdmittanceAgent")
_oracle = _built("hydromj.agents.classical", "OracleAgent")
_ippo = _built("hydromj.agents.ippo", "IPPOAgent")
_policy = _built("hydromj.agents.policy", "PolicyAgent")

BUILT_IN: tuple[AgentSpec, ...] = (
    AgentSpec("p_only", _p_only, "no correction: the position loops alone (the paper's benchmark)"),
    AgentSpec(
        "admittance",
        _admittance,
        "a classical force-feedback admittance law on each actuator (identified on the rig)",
        settings=AdmittanceSettings,
        config_section="admittance",
    ),
    AgentSpec("oracle", _oracle, "the corrections that remove the trajectory errors' disagreement (knows the plan)"),
    AgentSpec(
        "srv",
        _srv,
        "the paper's stochastic real-valued learners, one per agent, learning online",
        settings=SRVSettings,
        config_section="learn",
        needs_torch=True,
        learns_online=True,
        loads_checkpoint=True,
        deployable=True,
        compared="online",
        compared_with_messages=True,
    ),
    AgentSpec(
        "ppo",
        _policy,
        "a trained Stable-Baselines3 PPO policy",
        needs_torch=True,
        policy_suffix=".zip",
        compared="central",
    ),
    AgentSpec(
        "sac",
        _policy,
        "a trained Stable-Baselines3 SAC policy",
        needs_torch=True,
        policy_suffix=".zip",
        compared="central",
    ),
    AgentSpec(
        "ippo",
        _ippo,
        "trained independent PPO policies, one per agent",
        needs_torch=True,
        policy_suffix=".pt",
        compared="independent",
        compared_with_messages=True,
    ),
)
"""hydromj's own agents, in the order the comparison reports them."""

_REGISTRY: dict[str, AgentSpec] = {spec.name: spec for spec in BUILT_IN}
_entry_points_read = False


def _read_entry_points() -> None:
    """Add the specs of the installed distributions' ``hydromj.agents`` entry points (once a process)."""
    global _entry_points_read
    if _entry_points_read:
        return
    for entry in metadata.entry_points(group=ENTRY_POINT_GROUP):
        where = f"entry point {entry.name} = {entry.value} (group {ENTRY_POINT_GROUP})"
        try:
            spec = entry.load()
        except Exception as exc:  # a distribution's import may fail in any way: named, in one line
            raise ValueError(f"{where}: cannot be loaded ({type(exc).__name__}: {exc})") from None
        if not isinstance(spec, AgentSpec):
            raise ValueError(f"{where}: must be a hydromj.agents.AgentSpec, not a {type(spec).__name__}")
        if spec.name != entry.name:
            raise ValueError(f"{where}: its spec is named {spec.name}, not {entry.name}")
        _REGISTRY.setdefault(spec.name, spec)  # a built-in name keeps its built-in agent
    _entry_points_read = True  # a broken entry point is reported again at every look-up


def register(
    spec: AgentSpec | str, factory: Callable[[AgentContext], Agent] | None = None, **capabilities: Any
) -> None:
    """Make ``agent=NAME`` build this agent in this process: ``register(AgentSpec(...))``, or
    ``register(name, factory, **capabilities)`` (the other :class:`AgentSpec` fields)."""
    if isinstance(spec, str):
        if factory is None:
            raise ValueError(f"register({spec!r}): needs a factory (context -> Agent)")
        spec = AgentSpec(spec, factory, **capabilities)
    elif factory is not None or capabilities:
        raise ValueError("register(spec): a spec carries its factory and capabilities itself")
    _REGISTRY[spec.name] = spec


def names() -> tuple[str, ...]:
    """Every registered agent name: the built-in ones, then the others in the order they were added."""
    _read_entry_points()
    return tuple(_REGISTRY)


def specs() -> tuple[AgentSpec, ...]:
    """Every registered :class:`AgentSpec`, in the order of :func:`names`."""
    _read_entry_points()
    return tuple(_REGISTRY.values())


def get_spec(name: str) -> AgentSpec:
    """The spec registered as ``name``.

    Raises:
      ValueError: an unknown name (the message lists the registered ones).
    """
    _read_entry_points()
    if name not in _REGISTRY:
        raise ValueError(f"agent={name}: allowed: {', '.join(_REGISTRY)}")
    return _REGISTRY[name]


def load(name: str, context: AgentContext) -> Agent:
    """The agent ``name`` built for the run of ``context``.

    Raises:
      ValueError: an unknown name (the message lists the registered ones).
    """
    return get_spec(name).factory(context)
