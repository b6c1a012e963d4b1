"""The agent seam: what any controller of the rams' trajectory corrections provides.

An agent controls B trials x N rams at once (every array ``(B, N)``). At each
learning instant of the correction phases the run loop
(:class:`hydromj.learning.LearningLoop`) gives it what each ram's computer
measures (:class:`Observation`), lets it learn from the reinforcement of its
last action (learning phase only), and asks it for new corrections [m] along
each agent's task coordinate, held until the next instant.

* :class:`Agent`: ``act``, ``learn``, ``state`` / ``load_state``.
* :class:`Recoverable`: an agent the safety rules can guard (``snapshot``,
  ``restore``, ``keep_snapshot``, ``reinitialize``); the SRV team is one.

Agents are built by name through :mod:`hydromj.agents.registry`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

Respond = Callable[[np.ndarray, float], np.ndarray]
"""``respond(corrections, seconds)``: the rig's load cells ``(K, N)`` [N] after K copies of it have held
``corrections`` ``(K, N)`` [m] for ``seconds`` of the task's P-only start (how an agent may identify the plant)."""


@dataclasses.dataclass(frozen=True)
class AgentContext:
    """What an agent may know about the run when it is built: typed settings and callables, never the config.

    Attributes:
      rig: the rig description (``hydromj.rig.RigDescription``).
      n_trials: B.
      n_rams: N (agents per rig).
      trial_offset: global index of the first trial (its random streams).
      max_force: ``(N,)`` each ram's allowable load-cell force F_max [N].
      period_s: the learning period [s] (1 / ``learn.rate_hz``).
      seed: the run's root seed; trial b's streams derive from ``(seed, trial_offset + b)``.
      name: the agent's registered name (``agent=``).
      init_from: a checkpoint or saved policy to start from (``init_from=``), or None.
      settings: the agent's own settings (an instance of its :class:`hydromj.agents.AgentSpec`'s ``settings``,
        read from its ``config_section``), or None for an agent without any.
      respond: how the rig's load cells answer held corrections (see :data:`Respond`), or None.
    """

    rig: Any
    n_trials: int
    n_rams: int
    trial_offset: int
    max_force: np.ndarray
    period_s: float
    seed: int = 0
    name: str = "srv"
    init_from: str | None = None
    settings: Any = None
    respond: Respond | None = None


SettingsT = TypeVar("SettingsT")


def settings_of(context: AgentContext, kind: type[SettingsT]) -> SettingsT:
    """``context.settings`` as the agent's settings dataclass ``kind``: its defaults when there are none.

    Raises:
      TypeError: settings of another kind (another agent's).
    """
    if context.settings is None:
        return kind()
    if not isinstance(context.settings, kind):
        raise TypeError(
            f"agent={context.name}: its settings are a {kind.__name__}, not a {type(context.settings).__name__}"
        )
    return context.settings


@dataclasses.dataclass(frozen=True)
class Observation:
    """What each ram's computer holds at a learning instant, ``(B, N)`` each.

    Attributes:
      force: F(t), each ram's load cell as it reads it [N].
      previous_force: F(t - dt) [N].
      trajectory_error: x^d - x of each ram's reading [m] (x^d: the plan without corrections).
      correction: the correction held since the last instant [m].
      messages_mm: ``(B, N, N - 1)`` the other rams' actuator errors each ram last received [mm]
        (``None`` without communication).
    """

    force: np.ndarray
    previous_force: np.ndarray
    trajectory_error: np.ndarray
    correction: np.ndarray
    messages_mm: np.ndarray | None = None

    @property
    def actuator_error(self) -> np.ndarray:
        """``(B, N)`` each servo loop's own tracking error x^d + dx - x [m] (what communication sends)."""
        return self.trajectory_error + self.correction


@runtime_checkable
class Agent(Protocol):
    """A controller of B trials x N rams' trajectory corrections."""

    n_trials: int
    n_rams: int

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Per-instant ``(B, N)`` internals to record (may be empty); read only (an attribute or a property)."""
        ...

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:
        """``(B, N)`` new corrections [m]; ``explore``: the learning phase (or exploring while exploiting)."""
        ...

    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Learn from ``(B, N)`` reinforcement of the last action; rams where ``mask`` is false do not."""
        ...

    def state(self) -> dict[str, Any]:
        """What a checkpoint keeps (empty for an agent with nothing learned)."""
        ...

    def load_state(self, state: dict[str, Any]) -> None:
        """Start from a :meth:`state` of an earlier run."""
        ...


@runtime_checkable
class Recoverable(Protocol):
    """An agent whose parameters the safety rules can save, restore and re-draw, per ram."""

    n_trials: int
    n_rams: int

    def snapshot(self) -> Any:
        """A copy of every ram's parameters."""
        ...

    def restore(self, saved: Any, mask: np.ndarray) -> None:
        """Put ``saved`` back for the rams in ``mask`` ``(B, N)``."""
        ...

    def keep_snapshot(self, saved: Any, mask: np.ndarray) -> None:
        """Overwrite ``saved`` with the current parameters where ``mask``."""
        ...

    def reinitialize(self, mask: np.ndarray) -> None:
        """Fresh initial parameters for the rams in ``mask``."""
        ...


class FixedAgent:
    """Base of agents that do not learn online (``learn`` does nothing, no state)."""

    def __init__(self, context: AgentContext) -> None:
        self.n_trials = context.n_trials
        self.n_rams = context.n_rams
        self.signals: dict[str, np.ndarray] = {}

    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:  # noqa: ARG002
        """Nothing to learn."""

    def state(self) -> dict[str, Any]:
        """Nothing learned."""
        return {}

    def load_state(self, state: dict[str, Any]) -> None:  # noqa: ARG002
        """Nothing to load."""
