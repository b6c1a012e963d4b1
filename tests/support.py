"""Shared helpers of the tests: the paper's rig built without the config layer; a scan of the package's code."""

from __future__ import annotations

import ast
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.rig import RigDescription, SpringObject, build_ram_rig
from hydromj.simulator import RigSimulator

X0_RAM2 = 0.60
"""Ram 2's base [m] on the paper's rig (ram 1's is at 0)."""


def paper_rig(
    k: float = 3000.0,
    l: float = 0.12,
    parameters: Sequence[CylinderParameters] | None = None,
    directions: Sequence[int] | None = None,
    n_rams: int = 2,
    tension_k: float | None = None,
) -> RigDescription:
    """The paper's rig (Sec. 4.1) with the given object, parameters and mountings."""
    parameters = list(parameters) if parameters is not None else [CylinderParameters()] * n_rams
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


def names_in_code(tree: ast.AST, names: set[str], *, listed: bool) -> list[tuple[int, str]]:
    """``(line, name)`` of each string of ``names`` compared with (``==``, ``!=``, ``in``: alone or in a
    tuple, list or set) in ``tree``; with ``listed``, also those written as a tuple, list, set or dict keys of
    two or more such names (a list of names standing in for a capability)."""
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            for side in [node.left, *node.comparators]:
                values = side.elts if isinstance(side, (ast.Tuple, ast.List, ast.Set)) else [side]
                hits += [(node.lineno, v.value) for v in values if isinstance(v, ast.Constant) and v.value in names]
        elif listed and isinstance(node, (ast.Tuple, ast.List, ast.Set, ast.Dict)):
            values = node.keys if isinstance(node, ast.Dict) else node.elts
            found = [v.value for v in values if isinstance(v, ast.Constant) and v.value in names]
            hits += [(node.lineno, v) for v in found] if len(found) >= 2 else []
    return hits


def scan_package(names: set[str], skip: str, *, listed: bool) -> list[str]:
    """``path:line: name`` of :func:`names_in_code` hits in every module of ``hydromj`` outside ``hydromj/skip``."""
    root = Path(__file__).resolve().parents[1] / "hydromj"
    found = []
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] == skip:
            continue
        tree = ast.parse(path.read_text())
        found += [f"{path.relative_to(root.parent)}:{n}: {k}" for n, k in names_in_code(tree, names, listed=listed)]
    return found
