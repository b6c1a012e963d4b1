"""Typed, locked run configuration (Hydra structured configs) and its checks.

Every key a user can set on the command line is a field below; Hydra rejects
unknown keys and wrong types, and :func:`validate` rejects values that are
typed right but physically wrong. Either way the user sees one line naming the
key and what is allowed (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf

from hydromj import paths
from hydromj.hydraulics.parameters import RamParameters


class ConfigError(ValueError):
    """A configuration value that is not allowed; ``str()`` is one line."""


@dataclass
class TaskConfig:
    """Reference profile and protocol phases (a YAML file in ``tasks/``)."""

    name: str = "sine"
    profile: str = "sine"
    amplitude: float = 0.2
    """Sine amplitude [m] (Eqs. 11-12: 200 mm)."""
    frequency_hz: float = 0.25
    """Sine frequency [Hz] (0.5 pi rad/s)."""
    offsets: list[float] = field(default_factory=lambda: [0.24, 0.36])
    """Absolute centre of each ram's reference [m]."""
    baseline_s: float = 10.0
    """P control only [s]; with ``learn=false`` the whole run."""
    learn_s: float = 30.0
    """Learning [s]."""
    exploit_s: float = 10.0
    """Learned behaviour without weight updates [s]."""


@dataclass
class ObjectConfig:
    """The held object: a spring, F = k (x2 - x1 - l), tension positive (Eq. 10)."""

    stiffness: float = 3000.0
    """k [N/m] (Sec. 4.1: 3.0 kN/m)."""
    free_length: float = 0.12
    """l [m] (Sec. 4.1: 120 mm)."""


def _hydraulics_fields() -> list[tuple[str, type, Any]]:
    # One source of truth: the config node mirrors RamParameters (minus the
    # loop gain, which is control.kp).
    return [
        (f.name, float, field(default=f.default))
        for f in dataclasses.fields(RamParameters)
        if f.name != "proportional_gain"
    ]


HydraulicsConfig = dataclasses.make_dataclass("HydraulicsConfig", _hydraulics_fields())
HydraulicsConfig.__doc__ = "Valve and cylinder parameters [SI]; defaults: paper Table 1 (see RamParameters)."


@dataclass
class ControlConfig:
    """Position loop u = K_p (x_ref + dx - x) (Eq. 1g)."""

    kp: float = 250.0
    """K_p [V/m] (Table 1)."""


@dataclass
class SimConfig:
    """Integration."""

    dt: float = 0.001
    """Physics step [s] (Sec. 4.1: RK4 at 1 ms). Must divide the learning period."""


@dataclass
class LearnConfig:
    """Online learning of trajectory corrections."""

    enabled: bool = True
    """``learn=false`` runs P control only for ``task.baseline_s``."""
    rate_hz: float = 100.0
    """Learning (and control-period) rate [Hz] (Sec. 4.1: 100 Hz)."""


@dataclass
class CommConfig:
    """Periodic exchange of position errors between rams (Sec. 4.3)."""

    enabled: bool = False


@dataclass
class TrainConfig:
    """``python -m hydromj.train`` configuration."""

    defaults: list[Any] = field(default_factory=lambda: ["_self_", {"task": "sine"}])
    task: TaskConfig = field(default_factory=TaskConfig)
    object: ObjectConfig = field(default_factory=ObjectConfig)
    hydraulics: Any = field(default_factory=HydraulicsConfig)
    control: ControlConfig = field(default_factory=ControlConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    learn: LearnConfig = field(default_factory=LearnConfig)
    comm: CommConfig = field(default_factory=CommConfig)
    seed: int = 0
    """Root seed; trial i uses streams derived from (seed, i)."""
    trials: int = 1
    """Independent rigs run batched in one process."""
    outdir: Optional[str] = None
    """Results folder; ``outputs/<task>-<time>`` in the cwd by default."""


# `learn=false` and `comm=true` are shorthands for the `enabled` switch.
_SWITCHES = ("learn", "comm")


def _register() -> None:
    from hydra.core.config_store import ConfigStore

    store = ConfigStore.instance()
    store.store(name="train", node=TrainConfig)
    for path in sorted(paths.tasks_dir().glob("*.yaml")):
        node = OmegaConf.merge(OmegaConf.structured(TaskConfig), OmegaConf.load(path))
        store.store(group="task", name=path.stem, node=node)


def available_tasks() -> list[str]:
    """Names of the shipped task configs."""
    return sorted(p.stem for p in paths.tasks_dir().glob("*.yaml"))


def _expand_switches(overrides: list[str]) -> list[str]:
    out = []
    for item in overrides:
        match = re.fullmatch(r"(\w+)=(.*)", item)
        if match and match.group(1) in _SWITCHES:
            item = f"{match.group(1)}.enabled={match.group(2)}"
        out.append(item)
    return out


def _describe(exc: BaseException) -> str:
    """Turn a Hydra/OmegaConf composition error into one line."""
    from hydra.errors import MissingConfigException
    from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException, ValidationError

    chain = []
    while exc is not None:
        chain.append(exc)
        exc = exc.__cause__ or exc.__context__
    for err in chain:
        if isinstance(err, MissingConfigException):
            text = str(err)
            match = re.search(r"Could not find '(\w+)/([^']*)'", text)
            if match and match.group(1) == "task":
                return f"task={match.group(2)}: unknown task; allowed: {', '.join(available_tasks())}"
            return text.splitlines()[0]
    for err in chain:
        if isinstance(err, ValidationError):
            key = str(getattr(err, "full_key", "") or "?")
            short = key[: -len(".enabled")] if key.endswith(".enabled") and key[:-8] in _SWITCHES else key
            value = getattr(err, "value", None)
            node_type = None
            if "Boolean" in str(err) or "bool" in str(err):
                return f"{short}={value}: allowed: true, false"
            match = re.search(r"to (\w+)", str(err))
            node_type = match.group(1) if match else "the declared type"
            return f"{short}={value}: not a valid {node_type.lower()}"
        if isinstance(err, (ConfigKeyError, ConfigAttributeError)):
            match = re.search(r"Key '([^']+)' (?:is )?not in '(\w+)'", str(err))
            key = match.group(1) if match else str(err).splitlines()[0]
            return f"{key}: unknown key; allowed top-level keys: " + ", ".join(
                f.name for f in dataclasses.fields(TrainConfig) if f.name != "defaults"
            )
    for err in chain:
        if isinstance(err, OmegaConfBaseException):
            return str(err).splitlines()[0]
    return str(chain[0]).splitlines()[0]


def compose(overrides: list[str]) -> DictConfig:
    """Build the run config from command-line style ``key=value`` overrides.

    Raises:
      ConfigError: with a one-line message naming the key and allowed values.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize
    from hydra.core.global_hydra import GlobalHydra

    _register()
    GlobalHydra.instance().clear()
    try:
        with initialize(version_base=None, config_path=None):
            cfg = hydra_compose(config_name="train", overrides=_expand_switches(list(overrides)))
    except Exception as exc:  # Hydra's errors come in many classes
        raise ConfigError(_describe(exc)) from None
    OmegaConf.set_readonly(cfg, True)
    validate(cfg)
    return cfg


def ram_parameters(cfg: DictConfig) -> list[RamParameters]:
    """Per-ram hydraulic parameters of a run (both rams share them)."""
    values = OmegaConf.to_container(cfg.hydraulics)
    prm = RamParameters(**values, proportional_gain=float(cfg.control.kp))
    return [prm for _ in cfg.task.offsets]


def learning_period(cfg: DictConfig) -> float:
    """Control/learning period [s]."""
    return 1.0 / float(cfg.learn.rate_hz)


def substeps(cfg: DictConfig) -> int:
    """Physics steps per control period (checked to be an integer)."""
    return int(round(learning_period(cfg) / float(cfg.sim.dt)))


def _positive(cfg: DictConfig, key: str) -> None:
    value = OmegaConf.select(cfg, key)
    if value is None or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{key}={value}: must be a number > 0")


def validate(cfg: DictConfig) -> None:
    """Check values that are typed right but not allowed; raise ConfigError."""
    from hydromj.reference import PROFILES

    for key in ("object.stiffness", "object.free_length", "control.kp", "sim.dt", "learn.rate_hz", "task.baseline_s"):
        _positive(cfg, key)
    for key in ("task.learn_s", "task.exploit_s"):
        value = OmegaConf.select(cfg, key)
        if not math.isfinite(value) or value < 0:
            raise ConfigError(f"{key}={value}: must be a number >= 0")
    if cfg.trials < 1:
        raise ConfigError(f"trials={cfg.trials}: must be an integer >= 1")
    if cfg.task.profile not in PROFILES:
        raise ConfigError(f"task.profile={cfg.task.profile}: allowed: {', '.join(sorted(PROFILES))}")
    try:
        params = ram_parameters(cfg)
        for prm in params:
            prm.validate()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if len(cfg.task.offsets) != 2:
        raise ConfigError(f"task.offsets={list(cfg.task.offsets)}: the rig has 2 rams; give 2 offsets")

    period = learning_period(cfg)
    ratio = period / cfg.sim.dt
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        raise ConfigError(
            f"sim.dt={cfg.sim.dt}: must divide the learning period 1/learn.rate_hz = {period:g} s "
            f"(e.g. {period / max(1, math.ceil(ratio)):g})"
        )
    from hydromj.rig import rig_mounting

    mounting = rig_mounting()
    limit = min(p.max_stable_timestep(m) for p, m in zip(params, mounting.ram_mass))
    if cfg.sim.dt > limit:
        raise ConfigError(f"sim.dt={cfg.sim.dt}: past the stability limit {limit:.3g} s of the stiffest hydraulic mode")
    for phase in ("baseline_s", "learn_s", "exploit_s"):
        value = cfg.task[phase] / period
        if abs(value - round(value)) > 1e-6 * max(1.0, value):
            raise ConfigError(f"task.{phase}={cfg.task[phase]}: must be a multiple of the learning period {period:g} s")
    check_reference_in_stroke(cfg, params, mounting)


def check_reference_in_stroke(cfg: DictConfig, params: list[RamParameters], mounting: Any) -> None:
    """Reject a reference that leaves any ram's stroke [0, L]."""
    import numpy as np

    from hydromj.reference import get_profile

    profile = get_profile(cfg.task.profile)
    duration = float(cfg.task.baseline_s + cfg.task.learn_s + cfg.task.exploit_s)
    times = np.arange(0.0, duration + cfg.sim.dt, 1e-3 if duration < 600 else duration / 6e5)
    ref = profile(times, **OmegaConf.to_container(cfg.task))
    stroke = (ref - mounting.base_x) * mounting.direction
    for r, prm in enumerate(params):
        lo, hi = stroke[:, r].min(), stroke[:, r].max()
        if lo < 0 or hi > prm.stroke:
            raise ConfigError(
                f"task: ram {r + 1} reference spans stroke [{lo:.3f}, {hi:.3f}] m, outside its stroke [0, {prm.stroke:g}] m "
                f"(check task.amplitude / task.offsets)"
            )
