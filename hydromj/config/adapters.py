"""Adapters: a run config -> the typed objects of the layers below (never the other way round).

The physics, the agents and the task pieces take these typed objects; only the
run loop, the front ends and the apps read a config, and they read it here.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar, cast

from omegaconf import DictConfig, OmegaConf

from hydromj import paths
from hydromj.agents.settings import AdmittanceSettings, SRVSettings
from hydromj.agents.spec import AgentSpec
from hydromj.errors import ConfigError
from hydromj.hydraulics.parameters import CylinderParameters, SupplyParameters
from hydromj.machines import BuildInputs, MachineKind, get_kind
from hydromj.machines import names as machine_names
from hydromj.machines.rams import reference_offsets as reference_offsets  # its name in hydromj.config
from hydromj.protocol import Phase, phases

SettingsT = TypeVar("SettingsT")


def machine(cfg: DictConfig) -> MachineKind:
    """The kind of machine ``rig.kind`` names (:mod:`hydromj.machines`); an unknown one: one-line ConfigError."""
    try:
        return get_kind(str(cfg.rig.kind))
    except ValueError as exc:
        raise ConfigError(str(exc)) from None


def n_agents(cfg: DictConfig) -> int:
    """Agents of the configured machine, its decision: a ram rig's rams, the arms (or with ``rig.agents=cylinders``
    their six cylinders)."""
    return machine(cfg).n_agents(cfg)


RIG_KINDS = machine_names()
"""The built-in machine kinds (``hydromj.machines.names()`` holds those registered later too)."""


def cylinder_names(cfg: DictConfig) -> list[str]:
    """Actuator names of the machine's cylinders, agent 1's first."""
    return machine(cfg).cylinder_names(cfg)


def shared_parameters(cfg: DictConfig) -> CylinderParameters:
    """The parameters every cylinder starts from: ``hydraulics.*`` and ``control.kp``."""
    values = cast(dict[str, Any], OmegaConf.to_container(cfg.hydraulics))  # a mapping node: a dict
    return CylinderParameters(**values, proportional_gain=float(cfg.control.kp))


def ram_parameters(cfg: DictConfig) -> list[CylinderParameters]:
    """Per-cylinder hydraulic parameters: :func:`shared_parameters`, then ``rig.cylinders.<actuator>``."""
    shared = shared_parameters(cfg)
    names = cylinder_names(cfg)
    overrides = dict(cast(dict[str, Any], OmegaConf.to_container(cfg.rig.cylinders)) or {})
    unknown = [key for key in overrides if not any(n == key or n.endswith("_" + key) for n in names)]
    if unknown:
        raise ConfigError(f"rig.cylinders.{sorted(unknown)[0]}: no such cylinder; allowed: {', '.join(names)}")
    known = {f.name for f in dataclasses.fields(CylinderParameters)}
    for key, extra in overrides.items():
        bad = set(extra or {}) - known
        if bad:
            raise ConfigError(f"rig.cylinders.{key}.{sorted(bad)[0]}: unknown; allowed: {', '.join(sorted(known))}")
    out = []
    for name in names:
        values: dict = {}
        for key in sorted((k for k in overrides if name.endswith("_" + k)), key=len):  # kinds first
            values.update(overrides[key] or {})
        values.update(overrides.get(name) or {})
        out.append(
            dataclasses.replace(shared, **{k: _number(parameter_key(cfg, name, k), v) for k, v in values.items()})
        )
    return out


def _number(key: str, value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key}={value}: not a valid float") from None


def parameter_key(cfg: DictConfig, cylinder: str, field_name: str) -> str:
    """The key that sets ``field_name`` of cylinder ``cylinder``: its most specific ``rig.cylinders`` entry,
    else ``control.kp`` (the loop gain) or ``hydraulics.<field>``."""
    overrides = cast(dict[str, Any], OmegaConf.to_container(cfg.rig.cylinders)) or {}
    entries = [
        k for k in overrides if (k == cylinder or cylinder.endswith("_" + k)) and field_name in (overrides[k] or {})
    ]
    if entries:
        return f"rig.cylinders.{max(entries, key=lambda k: (k == cylinder, len(k)))}.{field_name}"
    return "control.kp" if field_name == "proportional_gain" else f"hydraulics.{field_name}"


def set_by(cfg: DictConfig, cylinder: str, fields: tuple[str, ...], prm: CylinderParameters) -> str:
    """The keys (with values) among ``fields`` that differ from Table 1 for ``cylinder``, else all of them."""
    table1 = CylinderParameters()
    changed = [f for f in fields if getattr(prm, f) != getattr(table1, f)]
    return ", ".join(f"{parameter_key(cfg, cylinder, f)}={getattr(prm, f):g}" for f in (changed or fields))


def supply_parameters(cfg: DictConfig) -> SupplyParameters:
    """The rig's power unit (``supply.*``)."""
    values = cast(dict[str, Any], OmegaConf.to_container(cfg.supply))
    return SupplyParameters(**{k: float(v) for k, v in values.items()})


def rig_xml(cfg: DictConfig):
    """Path of the rig's base MJCF (``rig.xml`` in ``assets/``)."""
    path = paths.assets_dir() / str(cfg.rig.xml)
    if not path.is_file():
        raise ConfigError(f"rig.xml={cfg.rig.xml}: no such model in {paths.assets_dir()}")
    return path


def rig_description(cfg: DictConfig):
    """The typed rig of a run config (:class:`hydromj.rig.RigDescription`), built once at the edge by its
    machine kind."""
    from hydromj.rig import SpringObject  # start-up: MuJoCo only once the config is valid

    spring = SpringObject(
        stiffness=float(cfg.object.stiffness),
        free_length=float(cfg.object.free_length),
        tension_stiffness=None if cfg.object.tension_stiffness is None else float(cfg.object.tension_stiffness),
    )
    kind = machine(cfg)
    try:
        rig = kind.build(cfg, BuildInputs(parameters=ram_parameters(cfg), spring=spring, xml_path=rig_xml(cfg)))
        return dataclasses.replace(rig, supply=supply_parameters(cfg))
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None


def per_cylinder(cfg: DictConfig, key: str, rig) -> list[float]:
    """``imperfections.<key>`` as one value per cylinder (an empty list: zeros)."""
    values = [float(v) for v in cfg.imperfections[key]]
    return values or [0.0] * rig.n_cylinders


def profile_arguments(cfg: DictConfig, rig) -> dict:
    """Keyword arguments of the task's reference profile, with the rig's rest pose where the task leaves it open.

    A ram rig's plan centres on each ram's rest position (``task.offsets``); an
    arm rig's on the object's rest pose (``task.centre``).
    """
    args = cast(dict[str, Any], OmegaConf.to_container(cfg.task))
    return get_kind(rig.kind).centre_plan(args, rig, cfg)


def learning_period(cfg: DictConfig) -> float:
    """Control/learning period [s]."""
    return 1.0 / float(cfg.learn.rate_hz)


def substeps(cfg: DictConfig) -> int:
    """Physics steps per control period (checked to be an integer)."""
    return int(round(learning_period(cfg) / float(cfg.sim.dt)))


def protocol(cfg: DictConfig) -> list[Phase]:
    """The phases of a run config (``task.*_s``, ``task.phase_order``; only the baseline with ``learn=false``)."""
    return phases(
        float(cfg.task.baseline_s),
        float(cfg.task.learn_s),
        float(cfg.task.exploit_s),
        list(cfg.task.phase_order),
        learning=bool(cfg.learn.enabled),
    )


def _default_type(f: dataclasses.Field) -> type:
    """The type of a settings field's default (every field of the settings dataclasses has one)."""
    assert f.default is not dataclasses.MISSING, f.name
    return type(f.default)


def _settings(cfg: DictConfig, kind: type[SettingsT], section: str) -> SettingsT:
    """The settings dataclass ``kind`` from the config section ``section`` whose keys mirror its fields."""
    node = cfg.get(section)
    if node is None:
        raise ConfigError(f"{section}: no such config section (the settings of {kind.__name__})")
    fields = dataclasses.fields(kind)  # type: ignore[arg-type]  # a dataclass type, checked by AgentSpec
    return kind(**{f.name: _default_type(f)(node[f.name]) for f in fields})


def srv_settings(cfg: DictConfig) -> SRVSettings:
    """SRV constants of a run config (``learn.*`` mirrors :class:`SRVSettings`)."""
    return _settings(cfg, SRVSettings, "learn")


def admittance_settings(cfg: DictConfig) -> AdmittanceSettings:
    """The admittance comparator's settings (``admittance.*``)."""
    return _settings(cfg, AdmittanceSettings, "admittance")


def agent_settings(cfg: DictConfig, spec: AgentSpec) -> Any:
    """The settings object of the agent ``spec`` (its ``settings`` read from its ``config_section``), or None."""
    if spec.settings is None or spec.config_section is None:
        return None
    return _settings(cfg, spec.settings, spec.config_section)
