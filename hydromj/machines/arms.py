"""``rig.kind=arms``: two hydraulic arms carrying a bar (boom, stick and wrist cylinders each).

One agent an arm, correcting its grasp along the bar, or (``rig.agents=cylinders``) one a cylinder; the
builder is :func:`hydromj.arms.build_two_arms`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hydromj.errors import ConfigError
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.machines import BuildInputs, KeyOf, MachineKind

AGENTS = ("arms", "cylinders")
"""``rig.agents``: one learner per arm | one per cylinder."""


def cylinder_names(cfg: DictConfig) -> list[str]:  # noqa: ARG001  # the same six on every two-arm rig
    """Arm 1's boom, stick, wrist cylinders, then arm 2's."""
    from hydromj.arms import cylinder_names as arm_cylinders  # start-up: MuJoCo only once the config is valid

    return arm_cylinders()


def n_agents(cfg: DictConfig) -> int:
    """Two (one an arm), or six with ``rig.agents=cylinders``."""
    if cfg.rig.agents == "cylinders":
        return len(cylinder_names(cfg))
    return int(cfg.rig.n_rams)


def check_keys(cfg: DictConfig) -> None:
    """``rig.agents`` one of :data:`AGENTS`; ``rig.base_distance``, ``rig.grasp_height`` > 0."""
    if cfg.rig.agents not in AGENTS:
        raise ConfigError(f"rig.agents={cfg.rig.agents}: allowed: {', '.join(AGENTS)}")
    for key in ("rig.base_distance", "rig.grasp_height"):
        value = OmegaConf.select(cfg, key)
        if value is None or not math.isfinite(value) or value <= 0:
            raise ConfigError(f"{key}={value}: must be a number > 0")


def check(cfg: DictConfig) -> None:
    """Two arms; no per-ram encoder imperfections (not modelled on the arms)."""
    if int(cfg.rig.n_rams) != 2:
        raise ConfigError(f"rig.n_rams={cfg.rig.n_rams}: must be 2 for rig.kind=arms (two arms)")
    for key in ("start_skew_s", "encoder_bias", "encoder_drift", "encoder_slip"):
        values = list(cfg.imperfections[key])
        if values:
            raise ConfigError(f"imperfections.{key}={values}: not modelled for rig.kind=arms; leave it empty")


def check_cylinders(cfg: DictConfig, cylinders: Sequence[CylinderParameters], key_of: KeyOf) -> None:  # noqa: ARG001
    """Nothing more: the builder places the cylinders by inverse kinematics and refuses a pose they cannot reach."""


def build(cfg: DictConfig, inputs: BuildInputs) -> Any:
    """:func:`hydromj.arms.build_two_arms` of the config (per-cylinder agents with ``rig.agents=cylinders``)."""
    from hydromj.arms import build_two_arms, per_cylinder_agents  # start-up: MuJoCo only once the config is valid

    rig = build_two_arms(
        parameters=list(inputs.parameters),
        spring=inputs.spring,
        base_distance=float(cfg.rig.base_distance),
        grasp_height=float(cfg.rig.grasp_height),
        name=str(cfg.rig.name),
        xml_path=inputs.xml_path,
    )
    return per_cylinder_agents(rig) if cfg.rig.agents == "cylinders" else rig


def centre_plan(args: dict[str, Any], rig: Any, cfg: DictConfig) -> dict[str, Any]:  # noqa: ARG001
    """The plan about the bar's rest pose where ``task.centre`` is left open."""
    if args.get("centre") is None:
        return {**args, "centre": [float(rig.home[0]), float(rig.home[1])]}
    return args


KIND = MachineKind(
    name="arms",
    summary="two hydraulic arms carrying a bar (boom, stick and wrist cylinders each)",
    build=build,
    cylinder_names=cylinder_names,
    n_agents=n_agents,
    check_keys=check_keys,
    check=check,
    check_cylinders=check_cylinders,
    centre_plan=centre_plan,
    actuator_label=lambda index, actuator: actuator,
    plan_keys="task.centre / task.lift / task.tilt",
    figure_cylinders=True,
    position_label="grasp along the bar",
    replayable=False,
    default_overrides=("rig=two_arms", "task=carry"),
    gym_id="hydromj/TwoArms-v0",
)
