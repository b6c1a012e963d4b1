"""Machine kinds (``rig.kind=NAME``), as dm_control's suite holds its domains: one module a kind, one registry.

A kind (:class:`MachineKind`) owns what differs between machines: how its rig is
built from a run config, its cylinders' names, how many agents it has (the
machine's decision: per ram, per arm, per cylinder), the checks of its own keys,
where a task's plan is centred on it, how its figures label it, whether a
recording of it can be replayed, its default task and its Gymnasium id. Nothing
outside a kind's module branches on a kind's name (``tests/test_machines.py``
scans for it); the run loop, checks and results ask the kind.

    from hydromj.machines import get_kind
    get_kind("arms").n_agents(cfg)

Built in: ``rams`` (:mod:`hydromj.machines.rams`: N rams on a chain of springs, the
paper's rig) and ``arms`` (:mod:`hydromj.machines.arms`: two hydraulic arms carrying
a bar). :func:`register_kind` adds one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from hydromj.hydraulics.parameters import CylinderParameters

KeyOf = Callable[[str, str], str]
"""``key_of(actuator, field)``: the config key that set ``field`` of cylinder ``actuator`` (for messages)."""


@dataclasses.dataclass(frozen=True)
class BuildInputs:
    """What every kind's builder gets from the generic part of the run config.

    Attributes:
      parameters: each cylinder's hydraulic parameters, in :attr:`MachineKind.cylinder_names` order.
      spring: the object's spring (``hydromj.rig.SpringObject``).
      xml_path: the base MJCF (``rig.xml`` in ``assets/``).
    """

    parameters: Sequence[CylinderParameters]
    spring: Any
    xml_path: Path


@dataclasses.dataclass(frozen=True)
class MachineKind:
    """One kind of machine: its builder and everything the rest of hydromj asks of it.

    Attributes:
      name: ``rig.kind=NAME``.
      summary: one line for the docs.
      build: ``(cfg, inputs) -> RigDescription``: the rig (MuJoCo imported inside: naming a kind is free).
      cylinder_names: ``cfg -> [actuator, ...]``: its cylinders, agent 1's first.
      n_agents: ``cfg -> N``: how many agents the machine has (per ram, per arm, per cylinder: its decision).
      check_keys: ``cfg -> None``: its own ``rig.*`` keys' values, one-line ``ConfigError`` (called for every
        kind: the keys are all in the config).
      check: ``cfg -> None``: what the chosen machine needs of the rest of the config (checked early, before
        the cylinders' parameters).
      check_cylinders: ``(cfg, cylinders, key_of) -> None``: what it needs of its cylinders once their parameters
        are valid (``cylinders``: in ``cylinder_names`` order; ``key_of``: :data:`KeyOf`).
      centre_plan: ``(task arguments, rig, cfg) -> task arguments`` with the machine's rest pose where the task
        leaves its centre open.
      actuator_label: ``(index, actuator) -> str``: how a message names cylinder ``index``.
      plan_keys: the keys that place the plan on the machine (named when a reference leaves a stroke).
      figure_cylinders: whether ``run.png`` names each cylinder (a machine whose agents are not its cylinders).
      position_label: what ``run.png`` calls an agent's position.
      replayable: whether ``hydromj.identify`` can replay a recording of it.
      default_overrides: the ``key=value`` overrides of its default machine and its default task (``rig=...``,
        ``task=...``: what its Gymnasium id runs).
      gym_id: its Gymnasium environment id (``gymnasium.make(gym_id, overrides=[...])`` adds to the defaults).
    """

    name: str
    summary: str
    build: Callable[[DictConfig, BuildInputs], Any]
    cylinder_names: Callable[[DictConfig], list[str]]
    n_agents: Callable[[DictConfig], int]
    check_keys: Callable[[DictConfig], None]
    check: Callable[[DictConfig], None]
    check_cylinders: Callable[[DictConfig, Sequence[CylinderParameters], KeyOf], None]
    centre_plan: Callable[[dict[str, Any], Any, DictConfig], dict[str, Any]]
    actuator_label: Callable[[int, str], str]
    plan_keys: str
    figure_cylinders: bool
    position_label: str
    replayable: bool
    default_overrides: tuple[str, ...]
    gym_id: str


_KINDS: dict[str, MachineKind] = {}


def register_kind(kind: MachineKind) -> None:
    """Make ``rig.kind=kind.name`` build this machine (in this process)."""
    _built_in()
    _KINDS[kind.name] = kind


def _built_in() -> None:
    """The built-in kinds, first (their modules import nothing heavy: MuJoCo only when a rig is built)."""
    if "rams" not in _KINDS:
        from hydromj.machines import arms, rams

        _KINDS.update({rams.KIND.name: rams.KIND, arms.KIND.name: arms.KIND, **_KINDS})


def kinds() -> tuple[MachineKind, ...]:
    """Every registered kind, the built-in ones first."""
    _built_in()
    return tuple(_KINDS.values())


def names() -> tuple[str, ...]:
    """Every registered kind's name."""
    return tuple(k.name for k in kinds())


def get_kind(name: str) -> MachineKind:
    """The kind ``name``.

    Raises:
      ValueError: an unknown name (``rig.kind=NAME: allowed: ...``).
    """
    _built_in()
    if name not in _KINDS:
        raise ValueError(f"rig.kind={name}: allowed: {', '.join(_KINDS)}")
    return _KINDS[name]


__all__ = ["BuildInputs", "KeyOf", "MachineKind", "get_kind", "kinds", "names", "register_kind"]
