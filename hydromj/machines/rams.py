"""``rig.kind=rams``: N rams on a chain of N - 1 springs along x (the paper's rig and its chains).

One agent a ram; ram i grips node i (``rig.first_node_x``, ``rig.node_stroke``: its own stroke at rest);
the builder is :func:`hydromj.rig.build_ram_rig`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig

from hydromj.errors import ConfigError
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.machines import BuildInputs, KeyOf, MachineKind


def cylinder_names(cfg: DictConfig) -> list[str]:
    """``ram1_cylinder`` ... ``ramN_cylinder``."""
    return [f"ram{i + 1}_cylinder" for i in range(int(cfg.rig.n_rams))]


def n_agents(cfg: DictConfig) -> int:
    """One agent a ram."""
    return int(cfg.rig.n_rams)


def check_keys(cfg: DictConfig) -> None:
    """``rig.first_node_x`` finite."""
    if not math.isfinite(cfg.rig.first_node_x):
        raise ConfigError(f"rig.first_node_x={cfg.rig.first_node_x}: must be a finite number")


def check(cfg: DictConfig) -> None:
    """Nothing beyond the generic checks: every ram has its own encoder imperfections."""


def check_cylinders(cfg: DictConfig, cylinders: Sequence[CylinderParameters], key_of: KeyOf) -> None:
    """``rig.node_stroke``: one value or one per ram, each inside its ram's stroke."""
    n = n_agents(cfg)
    strokes = [float(v) for v in cfg.rig.node_stroke]
    if len(strokes) not in (1, n):
        raise ConfigError(f"rig.node_stroke={strokes}: give 1 or {n} strokes at rest [m]")
    for name, s, prm in zip(cylinder_names(cfg), strokes * n if len(strokes) == 1 else strokes, cylinders):
        if not (math.isfinite(s) and 0 <= s <= prm.stroke):
            raise ConfigError(
                f"rig.node_stroke={strokes}: {name} rests at {s:g} m, outside its stroke "
                f"[0, {key_of(name, 'stroke')}={prm.stroke:g}] m"
            )


def build(cfg: DictConfig, inputs: BuildInputs) -> Any:
    """:func:`hydromj.rig.build_ram_rig` of the config."""
    from hydromj.rig import build_ram_rig  # start-up: MuJoCo only once the config is valid

    return build_ram_rig(
        parameters=list(inputs.parameters),
        spring=inputs.spring,
        first_node_x=float(cfg.rig.first_node_x),
        node_stroke=[float(v) for v in cfg.rig.node_stroke],
        name=str(cfg.rig.name),
        xml_path=inputs.xml_path,
    )


def reference_offsets(cfg: DictConfig, home: Any) -> list[float]:
    """Each ram's reference centre [m]: ``task.offsets``, or the rig's rest positions ``home``."""
    return [float(v) for v in (cfg.task.offsets if cfg.task.offsets is not None else home)]


def centre_plan(args: dict[str, Any], rig: Any, cfg: DictConfig) -> dict[str, Any]:
    """The plan about each ram's rest position, or ``task.offsets``."""
    return {**args, "offsets": reference_offsets(cfg, rig.home)}


KIND = MachineKind(
    name="rams",
    summary="N rams holding a chain of N - 1 springs along x (the paper's rig)",
    build=build,
    cylinder_names=cylinder_names,
    n_agents=n_agents,
    check_keys=check_keys,
    check=check,
    check_cylinders=check_cylinders,
    centre_plan=centre_plan,
    actuator_label=lambda index, actuator: f"ram {index + 1}",
    plan_keys="task.offsets / rig.node_stroke",
    figure_cylinders=False,
    position_label="position",
    replayable=True,
    default_overrides=("rig=simulation", "task=sine"),
    gym_id="hydromj/Rams-v0",
)
