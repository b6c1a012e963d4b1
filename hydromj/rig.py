"""MuJoCo model of B independent rigs, built from ``rig.xml`` with MjSpec.

Physics accessors resolve every joint, actuator and sensor by MJCF name once,
at construction (dm_control ``named`` / playground ``_post_init`` habit); the
rest of the package indexes MuJoCo arrays only through :class:`RigLayout`.

Naming convention inside one rig: ram ``k`` (1-based) has joint
``ram<k>_stroke`` (its own stroke coordinate, 0 = cap end), motor
``ram<k>_cylinder`` and rod-end site ``ram<k>_end``; the object is the fixed
tendon ``object_length`` with the spring-bank actuators
``object_compression_bank`` and ``object_tension_bank``, and the load cell is
the sensor ``load_cell`` (their summed force). Rig ``b``
of a batched model carries the prefix ``rig<b>/``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from hydromj import paths
from hydromj.hydraulics.parameters import RamParameters

RIG_SPACING_M = 0.3  # lateral distance between rigs of a batch, for rendering


def rig_prefix(rig: int) -> str:
    """Name prefix of rig ``rig`` inside a batched model."""
    return f"rig{rig}/"


def count_rams(spec: mujoco.MjSpec) -> int:
    """Number of rams (joints named ``ram<k>_stroke``) in a one-rig spec."""
    n = 0
    while spec.joint(f"ram{n + 1}_stroke") is not None:
        n += 1
    if n == 0:
        raise ValueError("rig model has no joint named ram1_stroke")
    return n


def load_rig_spec(
    *,
    object_stiffness: float,
    object_free_length: float,
    ram_parameters: Sequence[RamParameters],
    object_tension_stiffness: float | None = None,
    xml_path: Path | None = None,
    spec: mujoco.MjSpec | None = None,
) -> mujoco.MjSpec:
    """Load one rig and set the values that come from the run's configuration.

    Args:
      object_stiffness: k [N/m] of the object spring (paper Eq. 10); with
        ``object_tension_stiffness`` given, the stiffness of the bank that
        resists compression (F < 0).
      object_free_length: l [m].
      ram_parameters: per ram; their strokes set the joint ranges.
      object_tension_stiffness: [N/m] of the bank that resists tension (F > 0);
        ``object_stiffness`` by default.
      xml_path: MJCF file; ``rig.xml`` of the package by default.
      spec: start from a copy of this spec instead of a file (e.g. a rig with
        another mounting); it is not modified.

    Returns:
      An uncompiled spec of a single rig, without keyframes, whose object
      spring and deformation tendon match its mounting.
    """
    spec = spec.copy() if spec is not None else mujoco.MjSpec.from_file(str(xml_path or paths.rig_xml()))
    n_rams = count_rams(spec)
    if len(ram_parameters) != n_rams:
        raise ValueError(f"rig has {n_rams} rams, got {len(ram_parameters)} parameter sets")
    if n_rams != 2:
        raise ValueError(f"the object spring couples 2 rams; the rig has {n_rams}")
    for k, prm in enumerate(ram_parameters, start=1):
        spec.joint(f"ram{k}_stroke").range = [0.0, prm.stroke]
    _strip_keys(spec)
    base, direction = _read_mounting(spec)
    # Tendon length D - (x2 - x1) = dir1 y1 - dir2 y2 with D = base2 - base1.
    # (MjsWrap.coef is read-only: replace the tendon, same name.)
    spec.delete(spec.tendon("object_length"))
    tendon = spec.add_tendon(name="object_length")
    tendon.wrap_joint("ram1_stroke", float(direction[0]))
    tendon.wrap_joint("ram2_stroke", -float(direction[1]))
    gap = base[1] - base[0]
    banks = {"object_compression_bank": object_stiffness, "object_tension_bank": object_tension_stiffness or object_stiffness}
    for name, k in banks.items():
        # force = b0 + b1 * length = k (x2 - x1 - l).
        spec.actuator(name).biasprm[:3] = [k * (gap - object_free_length), -k, 0.0]
    return spec


def _read_mounting(spec: mujoco.MjSpec) -> tuple[np.ndarray, np.ndarray]:
    """Rod-end x at stroke 0 and extension direction of each ram of a one-rig spec."""
    model = spec.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    n = count_rams(spec)
    base = np.array([data.site(f"ram{k}_end").xpos[0] for k in range(1, n + 1)])
    axis = np.array([data.joint(f"ram{k}_stroke").xaxis for k in range(1, n + 1)])
    if np.any(np.abs(np.abs(axis[:, 0]) - 1.0) > 1e-9):
        raise ValueError("ram joints must slide along world x")
    return base, np.sign(axis[:, 0])


def build_batched_model(rig_spec: mujoco.MjSpec, n_rigs: int) -> mujoco.MjModel:
    """Compile ``n_rigs`` independent copies of one rig into one MjModel.

    B = 1 goes through the same path (one prefixed copy). The copies share
    nothing: no contacts, no tendons or equalities between rigs.
    """
    if n_rigs < 1:
        raise ValueError(f"trials={n_rigs}: must be >= 1")
    world = mujoco.MjSpec()
    world.modelname = f"dual_ram_rig_x{n_rigs}"
    # Same global options as the rig, so attaching raises no conflict.
    world.option.timestep = rig_spec.option.timestep
    world.option.integrator = rig_spec.option.integrator
    world.option.disableflags = rig_spec.option.disableflags
    world.option.gravity = rig_spec.option.gravity
    world.visual.quality.shadowsize = rig_spec.visual.quality.shadowsize
    world.visual.quality.offsamples = rig_spec.visual.quality.offsamples
    world.visual.global_.offwidth = rig_spec.visual.global_.offwidth
    world.visual.global_.offheight = rig_spec.visual.global_.offheight
    world.compiler.autolimits = rig_spec.compiler.autolimits
    world.copy_during_attach = True
    for b in range(n_rigs):
        frame = world.worldbody.add_frame(pos=[0.0, RIG_SPACING_M * b, 0.0])
        world.attach(rig_spec, prefix=rig_prefix(b), frame=frame)
    return world.compile()


@dataclasses.dataclass(frozen=True)
class RigLayout:
    """Indices of every named quantity of a batched model, resolved once.

    Attributes:
      n_rigs: B.
      n_rams: N rams per rig.
      qpos_adr: ``(B, N)`` qpos address of each ram joint.
      dof_adr: ``(B, N)`` dof address of each ram joint.
      cylinder_id: ``(B, N)`` actuator id of each ram's motor.
      load_cell_adr: ``(B,)`` sensordata address of each rig's load cell.
      base_x: ``(N,)`` absolute x [m] of each rod end at stroke 0.
      direction: ``(N,)`` +1 if the ram extends towards +x, -1 otherwise.
      ram_mass: ``(N,)`` moving mass [kg] of each ram.
      ram_damping: ``(N,)`` viscous damping [N s/m] of each ram.
    """

    n_rigs: int
    n_rams: int
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    cylinder_id: np.ndarray
    load_cell_adr: np.ndarray
    base_x: np.ndarray
    direction: np.ndarray
    ram_mass: np.ndarray
    ram_damping: np.ndarray

    @classmethod
    def resolve(cls, model: mujoco.MjModel, n_rigs: int) -> "RigLayout":
        """Look up all names of a model built by :func:`build_batched_model`."""
        n_rams = 0
        while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"rig0/ram{n_rams + 1}_stroke") >= 0:
            n_rams += 1

        def ids(kind: mujoco.mjtObj, fmt: str) -> np.ndarray:
            out = np.empty((n_rigs, n_rams), dtype=np.int64)
            for b in range(n_rigs):
                for r in range(n_rams):
                    name = rig_prefix(b) + fmt.format(r + 1)
                    out[b, r] = mujoco.mj_name2id(model, kind, name)
                    if out[b, r] < 0:
                        raise ValueError(f"model has no {kind.name} named {name!r}")
            return out

        joints = ids(mujoco.mjtObj.mjOBJ_JOINT, "ram{}_stroke")
        cylinders = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, "ram{}_cylinder")
        sites = ids(mujoco.mjtObj.mjOBJ_SITE, "ram{}_end")
        sensors = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, rig_prefix(b) + "load_cell") for b in range(n_rigs)]
        )
        if (sensors < 0).any():
            raise ValueError("model has no sensor named load_cell")

        # Mounting, read off the kinematics at stroke 0 of rig 0.
        data = mujoco.MjData(model)
        data.qpos[:] = 0.0
        mujoco.mj_kinematics(model, data)
        base = data.site_xpos[sites[0], 0].copy()
        axis = data.xaxis[joints[0], 0].copy()
        direction = np.sign(axis)
        if np.any(np.abs(np.abs(axis) - 1.0) > 1e-9):
            raise ValueError("ram joints must slide along world x")
        body = model.jnt_bodyid[joints[0]]
        return cls(
            n_rigs=n_rigs,
            n_rams=n_rams,
            qpos_adr=model.jnt_qposadr[joints],
            dof_adr=model.jnt_dofadr[joints],
            cylinder_id=cylinders,
            load_cell_adr=model.sensor_adr[sensors],
            base_x=base,
            direction=direction,
            ram_mass=model.body_subtreemass[body].copy(),
            ram_damping=model.dof_damping[model.jnt_dofadr[joints[0]]].copy(),
        )

    def to_stroke(self, x_abs: np.ndarray) -> np.ndarray:
        """Absolute rod-end position [m] -> each ram's own stroke coordinate [m]."""
        return (x_abs - self.base_x) * self.direction

    def to_absolute(self, y: np.ndarray) -> np.ndarray:
        """Own stroke coordinate [m] -> absolute rod-end position [m]."""
        return self.base_x + self.direction * y


@dataclasses.dataclass(frozen=True)
class Mounting:
    """Where the rams of the shipped rig sit (read off ``rig.xml``).

    Attributes:
      base_x: ``(N,)`` absolute x [m] of each rod end at stroke 0.
      direction: ``(N,)`` +1 extending towards +x, -1 towards -x.
      ram_mass: ``(N,)`` moving mass [kg].
    """

    base_x: np.ndarray
    direction: np.ndarray
    ram_mass: np.ndarray


def rig_mounting(xml_path: Path | None = None) -> Mounting:
    """Compile one rig and read its mounting (cheap; used before big builds)."""
    spec = mujoco.MjSpec.from_file(str(xml_path or paths.rig_xml()))
    n = count_rams(spec)
    layout = RigLayout.resolve(build_batched_model(_strip_keys(spec), 1), 1)
    assert layout.n_rams == n
    return Mounting(layout.base_x, layout.direction, layout.ram_mass)


def _strip_keys(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    for key in list(spec.keys):
        spec.delete(key)
    return spec
