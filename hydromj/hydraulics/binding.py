"""How a cylinder binds to a MuJoCo model: its actuator made a plain force input, and forces read as probes.

A hydraulic cylinder drives one named actuator whose control is its force (``make_force_actuators``,
``check_force_actuator``); the forces a rig samples each step (load cells, spring forces) are weighted sums
of actuator forces (``ForceProbe``, ``resolve_probes``). ``hydromj.hydraulics.cylinder`` re-exports them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np


@dataclasses.dataclass(frozen=True)
class ForceProbe:
    """A force read from the model as a weighted sum of actuator forces [N].

    MuJoCo's ``tendonactuatorfrc`` sensor sums over every actuator of the model,
    which costs O(B^2) in a batch of B rigs; a probe names its few terms, so it
    costs O(1). Load cells and the forces in an object's springs are probes.

    Attributes:
      name: what it measures.
      terms: ``(actuator name, coefficient)`` pairs.
    """

    name: str
    terms: tuple[tuple[str, float], ...]


def make_force_actuators(spec: mujoco.MjSpec, names: Sequence[str]) -> None:
    """Turn the named actuators of ``spec`` into plain force inputs, in place.

    Gain 1, no bias, no activation dynamics, no control or force limits: the
    control is then the force along the transmission [N] (or torque [N m] for
    a hinge), which is what a hydraulic cylinder produces. The transmission
    (joint, tendon, slider-crank, ...) and its gear are left as they are.

    Raises:
      ValueError: an actuator is not in the spec (the message lists them).
    """
    for name in names:
        act = spec.actuator(name)
        if act is None:
            allowed = ", ".join(a.name for a in spec.actuators)
            raise ValueError(f"actuator {name!r}: not in the model; actuators: {allowed}")
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm = np.r_[1.0, np.zeros(len(act.gainprm) - 1)]
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.biasprm = np.zeros(len(act.biasprm))
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def check_force_actuator(model: mujoco.MjModel, actuator_id: int) -> None:
    """Raise ``ValueError`` unless the actuator passes its control through as force."""
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator_id)
    plain = (
        model.actuator_gaintype[actuator_id] == mujoco.mjtGain.mjGAIN_FIXED
        and model.actuator_gainprm[actuator_id, 0] == 1.0
        and not model.actuator_gainprm[actuator_id, 1:].any()
        and model.actuator_biastype[actuator_id] == mujoco.mjtBias.mjBIAS_NONE
        and model.actuator_dyntype[actuator_id] == mujoco.mjtDyn.mjDYN_NONE
        and not model.actuator_ctrllimited[actuator_id]
        and not model.actuator_forcelimited[actuator_id]
    )
    if not plain:
        raise ValueError(
            f"actuator {name!r}: a cylinder needs a plain force input (gain 1, no bias, no dynamics, no limits); "
            f"call hydromj.make_force_actuators(spec, [{name!r}]) before compiling"
        )


def resolve_probes(
    model: mujoco.MjModel, probes: Sequence[ForceProbe], prefixes: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Actuator ids ``(B, M, T)`` and coefficients ``(B, M, T)`` of ``probes`` in each prefixed copy.

    T is the most terms of any probe; shorter probes are padded with
    coefficient 0 on actuator 0.
    """
    n_terms = max((len(p.terms) for p in probes), default=0)
    ids = np.zeros((len(prefixes), len(probes), n_terms), dtype=np.int64)
    coefs = np.zeros((len(prefixes), len(probes), n_terms))
    for b, prefix in enumerate(prefixes):
        for m, probe in enumerate(probes):
            for t, (name, coef) in enumerate(probe.terms):
                ids[b, m, t] = _actuator_id(model, prefix + name)
                coefs[b, m, t] = coef
    return ids, coefs


def _actuator_id(model: mujoco.MjModel, name: str) -> int:
    aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    if aid < 0:
        allowed = ", ".join(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu))
        raise ValueError(f"actuator {name!r}: not in the model; actuators: {allowed}")
    return aid
