"""Composition: ``key=value`` overrides -> a typed, locked, checked run config (Hydra's compose API).

Hydra rejects unknown keys and wrong types (described here in one line each);
:func:`hydromj.config.checks.validate` then rejects values that are typed
right but physically wrong. :func:`load` also hands back the rig the checks
built, so a run builds it once.
"""

from __future__ import annotations

import dataclasses
import re
from typing import TYPE_CHECKING, NamedTuple

from omegaconf import DictConfig, OmegaConf

from hydromj import paths
from hydromj.config.checks import validate
from hydromj.config.schema import APPS, TrainConfig
from hydromj.errors import ConfigError

if TYPE_CHECKING:
    from hydromj.rig import RigDescription

# `learn=false` and `comm=true` are shorthands for the `enabled` switch.
_SWITCHES = ("learn", "comm")
# Keys under these mappings are the user's (actuator names): an override may add one.
_OPEN_MAPPINGS = ("rig.cylinders.",)


_registered: set[str] = set()


def register(config_name: str, schema: type | None = None) -> None:
    """Put the app schema ``config_name`` and every shipped rig, task and study into Hydra's store (once per process).

    ``schema``: an app above this layer brings its own (``hydromj.compare``). ``python -m hydromj.study -m``
    (Hydra's own multirun entry point) needs the store filled before it starts.
    """
    from hydra.core.config_store import ConfigStore  # start-up: Hydra only when a config is composed

    if schema is not None:
        APPS.setdefault(config_name, schema)
    store = ConfigStore.instance()
    if config_name in APPS and config_name not in _registered:
        store.store(name=config_name, node=APPS[config_name])
        _registered.add(config_name)
    if "groups" in _registered:
        return
    # Rigs, tasks and studies may set any key (a task can change the object), so
    # they are global packages; each sets at least its own node.
    for group, folder in (("rig", paths.rigs_dir()), ("task", paths.tasks_dir()), ("study", paths.studies_dir())):
        for path in sorted(folder.glob("*.yaml")):
            store.store(group=group, name=path.stem, node=OmegaConf.load(path), package="_global_")
    _registered.add("groups")


def available_tasks() -> list[str]:
    """Names of the shipped task configs."""
    return sorted(p.stem for p in paths.tasks_dir().glob("*.yaml"))


def available_rigs() -> list[str]:
    """Names of the shipped rig configs."""
    return sorted(p.stem for p in paths.rigs_dir().glob("*.yaml"))


def available_studies() -> list[str]:
    """Names of the shipped study configs."""
    return sorted(p.stem for p in paths.studies_dir().glob("*.yaml"))


def expand_switches(overrides: list[str]) -> list[str]:
    """Hydra's spelling of the overrides: ``learn=false`` -> ``learn.enabled=false``; new ``rig.cylinders``
    keys added.
    """
    out = []
    for item in overrides:
        match = re.fullmatch(r"(\w+)=(.*)", item)
        if match and match.group(1) in _SWITCHES:
            item = f"{match.group(1)}.enabled={match.group(2)}"
        if item.startswith(_OPEN_MAPPINGS):
            item = "++" + item
        out.append(item)
    return out


def _describe(exc: BaseException) -> str:
    """Turn a Hydra/OmegaConf composition error into one line."""
    from hydra.errors import MissingConfigException  # start-up: Hydra only when a config is composed
    from omegaconf.errors import (  # start-up: only when composing fails
        ConfigAttributeError,
        ConfigKeyError,
        OmegaConfBaseException,
        ValidationError,
    )

    chain = []
    link: BaseException | None = exc
    while link is not None:
        chain.append(link)
        link = link.__cause__ or link.__context__
    for err in chain:
        if isinstance(err, MissingConfigException):
            text = str(err)
            match = re.search(r"Could not find '(\w+)/([^']*)'", text)
            if match and match.group(1) == "task":
                return f"task={match.group(2)}: unknown task; allowed: {', '.join(available_tasks())}"
            if match and match.group(1) == "rig":
                return f"rig={match.group(2)}: unknown rig; allowed: {', '.join(available_rigs())}"
            if match and match.group(1) == "study":
                return f"study={match.group(2)}: unknown study; allowed: {', '.join(available_studies())}"
            return text.splitlines()[0]
    for err in chain:
        if isinstance(err, ValidationError):
            key = str(getattr(err, "full_key", "") or "?")
            short = key[: -len(".enabled")] if key.endswith(".enabled") and key[:-8] in _SWITCHES else key
            value = getattr(err, "value", None)
            if "Boolean" in str(err) or "bool" in str(err):
                return f"{short}={value}: allowed: true, false"
            match = re.search(r"to (\w+)", str(err))
            node_type = match.group(1) if match else "the declared type"
            return f"{short}={value}: not a valid {node_type.lower()}"
        if isinstance(err, (ConfigKeyError, ConfigAttributeError)):
            key = str(getattr(err, "full_key", "") or "")
            if not key:
                match = re.search(r"Key '([^']+)'", str(err))
                key = match.group(1) if match else str(err).splitlines()[0]
            parent = getattr(err, "object_type", None)
            allowed = (
                [f.name for f in dataclasses.fields(parent) if f.name != "defaults"]
                if parent is not None and dataclasses.is_dataclass(parent)
                else []
            )
            where = f"keys of {key.rsplit('.', 1)[0]}" if "." in key else "top-level keys"
            return f"{key}: unknown key; allowed {where}: {', '.join(allowed)}"
    for err in chain:
        if isinstance(err, OmegaConfBaseException):
            return str(err).splitlines()[0]
    return str(chain[0]).splitlines()[0]


class Run(NamedTuple):
    """A composed, checked config and the rig its checks built (:class:`hydromj.rig.RigDescription`)."""

    cfg: DictConfig
    rig: RigDescription | None


def load(overrides: list[str], config_name: str = "train") -> Run:
    """The config of ``overrides`` and its rig, built once (the apps hand it on to the run).

    Args:
      overrides: ``key=value`` strings as on the command line.
      config_name: ``train`` (a run), ``study_app`` (a study) or ``deploy_app`` (a deployment).

    Raises:
      ConfigError: with a one-line message naming the key and allowed values.
    """
    from hydra import compose as hydra_compose  # start-up: Hydra only when a config is composed
    from hydra import initialize  # start-up: Hydra only when a config is composed
    from hydra.core.global_hydra import GlobalHydra  # start-up: Hydra only when a config is composed

    if config_name not in APPS:
        raise ConfigError(f"config_name={config_name}: allowed: {', '.join(APPS)}")
    register(config_name)
    GlobalHydra.instance().clear()
    try:
        with initialize(version_base=None, config_path=None):
            cfg = hydra_compose(config_name=config_name, overrides=expand_switches(list(overrides)))
    except Exception as exc:  # Hydra's errors come in many classes
        raise ConfigError(_describe(exc)) from None
    OmegaConf.set_readonly(cfg, True)
    return Run(cfg, validate(cfg) if issubclass(APPS[config_name], TrainConfig) else None)


def compose(overrides: list[str], config_name: str = "train") -> DictConfig:
    """The checked config of ``overrides`` (see :func:`load`, which also returns its rig)."""
    return load(overrides, config_name).cfg
