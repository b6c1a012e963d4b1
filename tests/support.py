"""Shared helpers of the tests: the paper's rig built directly, without the config layer."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from hydromj.hydraulics.parameters import RamParameters
from hydromj.rig import RigDescription, SpringObject, build_ram_rig
from hydromj.simulator import RigSimulator

X0_RAM2 = 0.60
"""Ram 2's base [m] on the paper's rig (ram 1's is at 0)."""


def paper_rig(
    k: float = 3000.0,
    l: float = 0.12,
    parameters: Sequence[RamParameters] | None = None,
    directions: Sequence[int] | None = None,
    n_rams: int = 2,
    tension_k: float | None = None,
) -> RigDescription:
    """The paper's rig (Sec. 4.1) with the given object, parameters and mountings."""
    parameters = list(parameters) if parameters is not None else [RamParameters()] * n_rams
    return build_ram_rig(
        parameters=parameters,
        spring=SpringObject(k, l, tension_k),
        first_node_x=0.24,
        node_stroke=[0.24],
        directions=directions,
    )


def paper_simulator(n_rigs: int = 1, *, dt: float = 1e-3, **rig_kwargs) -> RigSimulator:
    """A RigSimulator of B paper rigs."""
    return RigSimulator(paper_rig(**rig_kwargs), n_rigs, timestep=dt)


def reset_at(sim: RigSimulator, x_abs) -> None:
    """Reset at absolute rod-end positions ``(N,)`` or ``(B, N)`` [m]."""
    sim.reset(sim.rig.initial_qpos(np.asarray(x_abs, dtype=np.float64)))


def shipped_stroke(x_abs):
    """Absolute rod ends -> own strokes for the paper's mirrored mounting (x1 = y1, x2 = 0.60 - y2)."""
    x_abs = np.asarray(x_abs, dtype=np.float64)
    return np.stack([x_abs[..., 0], X0_RAM2 - x_abs[..., 1]], axis=-1)


def tendon_slide_spec() -> mujoco.MjSpec:
    """A 10 kg rod on a slide (damping 350 N s/m) pulled along x by a spatial tendon from the origin, its actuator
    ``cyl`` a plain motor on the tendon: a cylinder mounted on a tendon."""
    return mujoco.MjSpec.from_string("""
    <mujoco><option timestep="0.001"/><worldbody>
      <site name="a" pos="0 0 0"/>
      <body name="rod" pos="0.3 0 0"><joint name="s" type="slide" axis="1 0 0" damping="350"/>
        <geom size="0.02" mass="10"/><site name="b"/></body>
    </worldbody>
    <tendon><spatial name="line"><site site="a"/><site site="b"/></spatial></tendon>
    <actuator><motor name="cyl" tendon="line"/></actuator></mujoco>""")
