"""Ram rigs: N servovalve-controlled rams holding an object of N - 1 springs in series.

Every ram rig is built from ``assets/rig.xml`` (the paper's two-ram rig, itself
two copies of ``assets/ram.xml``) by MjSpec edits, so all rigid-body numbers
live in one place:

* ram ``i`` (1-based) grips node ``i`` of the object; mountings alternate by
  default (ram 1 extends towards +x, ram 2 towards -x, ram 3 towards +x, ...);
* node ``i`` rests at ``c_i = first_node_x + (i - 1) l`` (l: the springs' free
  length) and ram ``i``'s base sits where its own stroke reads ``node_stroke[i]``
  there: ``base_i = c_i - direction_i * node_stroke[i]``;
* spring ``j`` joins nodes ``j`` and ``j + 1``: a fixed tendon of length
  ``L_j = direction_j y_j - direction_{j+1} y_{j+1}`` (linear in the strokes, so
  of the right sign even if nodes crossed) carrying two bias-only actuators, one
  bank per sign of the force (Sec. 5.1's fixture), so that
  ``F_j = k (x_{j+1} - x_j - l)``, tension positive;
* ram ``i``'s load cell reads the force the object exerts on it along its own
  extension, ``sum_j (dL_j / dy_i) F_j``: for two rams both read F (Eq. 10); in
  a chain an inner ram reads the difference of its two springs.

With N = 2 and the paper's numbers the built model is ``rig.xml`` itself (the
regression fixture holds it to the bit). Naming inside one rig: ``ram<i>_stroke``
(joint), ``ram<i>_cylinder`` (the actuator the hydraulics drive), ``ram<i>_end``
(rod-end site), ``spring<j>_length`` (tendon), ``spring<j>_compression_bank`` /
``spring<j>_tension_bank`` (actuators), ``spring<j>`` (the visual band). Rig
``b`` of a batched model carries the prefix ``rig<b>/``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import mujoco
import numpy as np

from hydromj import paths
from hydromj.hydraulics.cylinder import Cylinder, ForceProbe
from hydromj.hydraulics.parameters import CylinderParameters, SupplyParameters

RIG_SPACING_M = 0.3
"""Lateral distance between the rigs of a batch [m] (for rendering; they share nothing)."""
RAM_LATERAL_STEP_M = 0.08
"""Lateral offset between rams beyond the first two of a chain [m] (visual only)."""
_BANK_FORCE_LIMIT_N = 1e6


def rig_prefix(rig: int) -> str:
    """Name prefix of rig ``rig`` inside a batched model."""
    return f"rig{rig}/"


@dataclasses.dataclass(frozen=True)
class SpringObject:
    """The held object: springs of one stiffness per sign of the force (Eq. 10).

    Attributes:
      stiffness: k [N/m] of the bank that resists compression (and of both, by default).
      free_length: l [m] of each spring.
      tension_stiffness: [N/m] of the bank that resists tension; None: ``stiffness``.
    """

    stiffness: float
    free_length: float
    tension_stiffness: float | None = None


def tile_rigs(values: np.ndarray, n_rigs: int) -> np.ndarray:
    """Per-ram values ``(..., N)`` repeated for ``n_rigs`` rigs: ``(..., B, N)``, contiguous.

    Arithmetic between contiguous ``(..., B, N)`` arrays runs as one loop over
    all B N elements; broadcasting the ``(..., N)`` original against them makes
    numpy loop over the N (two or three) trailing elements B times over, which
    costs several times the arithmetic. The same numbers either way.
    """
    return np.repeat(np.asarray(values, dtype=np.float64)[..., None, :], n_rigs, axis=-2)


class Kinematics(Protocol):
    """What the run loop asks of a machine's kinematics: the plan and the agents' corrections against its
    cylinders' strokes (:class:`LinearKinematics` for rams along x, ``hydromj.arms.ArmKinematics`` for arms;
    arrays in SI, ``n`` samples, ``B`` rigs, ``N`` agents, ``C`` cylinders)."""

    @property
    def nq(self) -> int:
        """The model's ``nq`` (one rig's)."""
        ...

    def agent_references(self, plan: np.ndarray) -> np.ndarray:
        """``(n, N)`` each agent's planned coordinate."""
        ...

    def cylinder_references(self, plan: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """``(n, B, C)`` stroke references of the plan with the agents' corrections ``(B, N)``."""
        ...

    def agent_positions(self, strokes: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """``(n, B, N)`` each agent's coordinate from the cylinders' strokes ``(n, B, C)`` (what it reads)."""
        ...

    def measure(self, plan: np.ndarray, strokes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(positions, distances)``: each agent's position ``(n, B, N)`` from the strokes and its distance from
        the plan (the tracking error the metrics report)."""
        ...

    def initial_qpos(self, plan_sample: np.ndarray) -> np.ndarray:
        """One rig's ``qpos`` at rest at the plan's first sample."""
        ...


@dataclasses.dataclass(frozen=True)
class LinearKinematics:
    """Each ram's task coordinate, the absolute rod-end x [m], against its stroke y [m].

    ``x = base_x + direction * y``: the references, corrections, tracking errors
    and messages of the paper are along world x; the P loops act on y. The plan
    of a ram rig is each ram's absolute reference ``(n, N)``.

    Attributes:
      base_x: ``(N,)`` x of each rod end at y = 0 [m].
      direction: ``(N,)`` +1 if the ram extends towards +x, -1 otherwise.
      qpos_index: qpos address of each ram joint in one rig.
      nq: length of one rig's qpos.
    """

    base_x: np.ndarray
    direction: np.ndarray
    qpos_index: tuple[int, ...] = ()
    nq: int = 0
    _per_rig: dict[int, tuple[np.ndarray, np.ndarray]] = dataclasses.field(
        default_factory=dict, init=False, repr=False, compare=False
    )  # n_rigs -> base_x, direction tiled (B, N) (:func:`tile_rigs`)

    def _tiled(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """base_x and direction shaped to broadcast against ``values`` ``(..., N)`` in one loop."""
        if values.ndim < 2:
            return self.base_x, self.direction
        n_rigs = values.shape[-2]
        if n_rigs not in self._per_rig:
            if len(self._per_rig) >= 4:  # a run uses one or two batch sizes; other callers pass other shapes
                self._per_rig.clear()
            self._per_rig[n_rigs] = (tile_rigs(self.base_x, n_rigs), tile_rigs(self.direction, n_rigs))
        return self._per_rig[n_rigs]

    @property
    def n_agents(self) -> int:
        """One agent per ram."""
        return len(self.base_x)

    def to_cylinder(self, x: np.ndarray) -> np.ndarray:
        """Absolute rod-end positions ``(..., N)`` [m] -> strokes [m]."""
        x = np.asarray(x, dtype=np.float64)
        base_x, direction = self._tiled(x)
        return (x - base_x) * direction

    def to_task(self, y: np.ndarray) -> np.ndarray:
        """Strokes ``(..., N)`` [m] -> absolute rod-end positions [m]."""
        y = np.asarray(y, dtype=np.float64)
        base_x, direction = self._tiled(y)
        return base_x + direction * y

    # The kinematics interface the run loop uses (``hydromj.arms.ArmKinematics`` has the same).
    def agent_references(self, plan: np.ndarray) -> np.ndarray:
        """``(n, N)`` each agent's planned coordinate [m]: the plan itself."""
        return plan

    def cylinder_references(self, plan: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """``(n, B, N)`` stroke references [m] of the plan ``(n, N)`` with corrections ``(B, N)`` [m] along x."""
        x = tile_rigs(plan, correction.shape[0])
        x += correction
        return self.to_cylinder(x)

    def agent_positions(self, strokes: np.ndarray, plan: np.ndarray) -> np.ndarray:  # noqa: ARG002
        """``(n, B, N)`` rod-end positions [m] of strokes ``(n, B, N)``."""
        return self.to_task(strokes)

    def measure(self, plan: np.ndarray, strokes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rod-end positions ``(n, B, N)`` [m] of strokes ``(n, B, N)`` and their distance from the plan."""
        position = self.to_task(strokes)
        return position, np.abs(tile_rigs(plan, position.shape[1]) - position)

    def initial_qpos(self, plan_sample: np.ndarray) -> np.ndarray:
        """``(nq,)`` joint positions of one rig with each rod end at ``plan_sample`` ``(N,)`` [m]."""
        qpos = np.zeros(self.nq)
        qpos[list(self.qpos_index)] = self.to_cylinder(np.asarray(plan_sample, dtype=np.float64))
        return qpos


@dataclasses.dataclass(frozen=True)
class RigDescription:
    """Everything the physics core needs to know about one rig, built once from the config.

    Attributes:
      name: the rig's name.
      spec: MjSpec of one rig (with a ``home`` keyframe).
      cylinders: the hydraulic cylinders, one per ram.
      load_cells: what each ram's controller measures (one per ram), before any filter.
      springs: the force in each element of the object (its internal force).
      spring_tendons: the visual tendon of each spring (coloured by its force when rendered).
      kinematics: the plan and corrections against cylinder strokes
        (:class:`LinearKinematics`, ``hydromj.arms.ArmKinematics``).
      home: the plan at rest: ``(N,)`` rod-end positions of a ram rig [m], ``(3,)``
        the object's pose of an arm rig; the default centre of the task's plan.
      cell_springs: ``(N,)`` how many of the object's springs each load cell
        carries (1 at the ends of a chain, 2 inside): an inner ram's cell reads
        the sum of two springs' pulls, so its allowable force (F_max) and the
        thresholds tied to it scale by this.
    """

    name: str
    spec: mujoco.MjSpec
    cylinders: tuple[Cylinder, ...]
    load_cells: tuple[ForceProbe, ...]
    springs: tuple[ForceProbe, ...]
    spring_tendons: tuple[str, ...]
    kinematics: Kinematics
    home: np.ndarray
    cell_springs: tuple[int, ...]
    agent_prefix: str = "ram"
    kind: str = "rams"
    supply: SupplyParameters = SupplyParameters()
    """The power unit shared by the rig's cylinders (default: the paper's ideal supply)."""

    @property
    def n_rams(self) -> int:
        """Agents (and load cells) per rig N: one per ram, or one per arm."""
        return len(self.load_cells)

    @property
    def n_cylinders(self) -> int:
        """Hydraulic cylinders per rig."""
        return len(self.cylinders)

    @property
    def nq(self) -> int:
        """Length of one rig's qpos."""
        return self.kinematics.nq

    @property
    def agent_names(self) -> tuple[str, ...]:
        """``ram1`` ... ``ramN`` (or ``arm1``, ``arm2``)."""
        return tuple(f"{self.agent_prefix}{i + 1}" for i in range(self.n_rams))

    def allowable_force(self, max_force: float) -> np.ndarray:
        """``(N,)`` each ram's allowable load-cell force [N]: ``max_force`` per spring it carries."""
        return float(max_force) * np.asarray(self.cell_springs, dtype=np.float64)

    def at_rest(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """One rig compiled, with its data at rest at ``home`` (positions and derived quantities computed)."""
        model = self.spec.copy().compile()
        data = mujoco.MjData(model)
        data.qpos[:] = self.initial_qpos(self.home)
        mujoco.mj_forward(model, data)
        return model, data

    def initial_qpos(self, plan_sample: np.ndarray) -> np.ndarray:
        """``(nq,)`` (or ``(B, nq)``) joint positions of one rig at rest at the plan ``plan_sample``."""
        plan = np.asarray(plan_sample, dtype=np.float64)
        if plan.ndim > np.asarray(self.home).ndim:
            return np.stack([self.kinematics.initial_qpos(p) for p in plan])
        return self.kinematics.initial_qpos(plan)


def alternating_directions(n_rams: int) -> tuple[int, ...]:
    """+1, -1, +1, ...: ram 1 extends towards +x, ram 2 towards -x, ..."""
    return tuple(1 if i % 2 == 0 else -1 for i in range(n_rams))


def build_ram_rig(
    *,
    parameters: Sequence[CylinderParameters],
    spring: SpringObject,
    first_node_x: float,
    node_stroke: Sequence[float],
    directions: Sequence[int] | None = None,
    name: str = "rams",
    xml_path: Path | None = None,
) -> RigDescription:
    """Build a rig of ``len(parameters)`` rams on a chain of springs (see the module docstring).

    Args:
      parameters: one parameter set per ram (their strokes set the joint ranges).
      spring: the object's springs.
      first_node_x: x of node 1 at rest [m].
      node_stroke: each ram's stroke y at rest [m] (one value for all, or one per ram).
      directions: +1 / -1 per ram (default alternating, as in the paper).
      name: the rig's name.
      xml_path: base model (default ``assets/rig.xml``).

    Returns:
      The rig description, with a ``home`` keyframe at rest at the nodes.
    """
    n = len(parameters)
    if n < 2:
        raise ValueError(f"rig.n_rams={n}: a held object needs at least 2 rams")
    dirs = np.asarray(directions if directions is not None else alternating_directions(n), dtype=np.float64)
    strokes_at_rest = (
        np.broadcast_to(np.asarray(node_stroke, dtype=np.float64), (n,)) if len(node_stroke) in (1, n) else None
    )
    if strokes_at_rest is None:
        raise ValueError(f"rig.node_stroke: give 1 value or {n} (one per ram), got {len(node_stroke)}")
    if dirs.shape != (n,) or not np.all(np.abs(dirs) == 1.0):
        raise ValueError(f"directions: {n} values of +1 or -1")
    length = float(spring.free_length)
    centres = float(first_node_x) + length * np.arange(n)
    base = centres - dirs * strokes_at_rest
    spec = mujoco.MjSpec.from_file(str(xml_path or paths.rig_xml()))
    _place_rams(spec, base, dirs, [p.stroke for p in parameters])
    _replace_springs(spec, n, base, dirs, spring)
    _frame_cameras(spec, centres)
    for key in list(spec.keys):
        spec.delete(key)
    strokes = (centres - base) * dirs
    spec.add_key(name="home", qpos=strokes.tolist())

    cylinders = tuple(Cylinder(f"ram{i + 1}_cylinder", prm, 0.0) for i, prm in enumerate(parameters))
    banks = lambda j: (f"spring{j}_compression_bank", f"spring{j}_tension_bank")  # noqa: E731
    springs = tuple(ForceProbe(f"spring{j}", tuple((a, 1.0) for a in banks(j))) for j in range(1, n))
    cells, cell_springs = [], []
    for i in range(1, n + 1):
        terms = []
        adjacent = [j for j in (i - 1, i) if 1 <= j <= n - 1]  # the springs on either side of node i
        cell_springs.append(len(adjacent))
        for j in adjacent:
            # dL_j / dy_i: +direction_j for the spring's first node, -direction_{j+1} for its second.
            coef = dirs[j - 1] if i == j else -dirs[j]
            terms += [(a, float(coef)) for a in banks(j)]
        cells.append(ForceProbe(f"ram{i}_load_cell", tuple(terms)))
    model = spec.copy().compile()
    qpos_index = tuple(int(model.jnt_qposadr[model.joint(f"ram{i}_stroke").id]) for i in range(1, n + 1))
    kinematics = LinearKinematics(base_x=base, direction=dirs, qpos_index=qpos_index, nq=int(model.nq))
    return RigDescription(
        name=name,
        spec=spec,
        cylinders=cylinders,
        load_cells=tuple(cells),
        springs=springs,
        spring_tendons=tuple(f"spring{j}" for j in range(1, n)),
        kinematics=kinematics,
        home=centres,
        cell_springs=tuple(cell_springs),
    )


def _place_rams(spec: mujoco.MjSpec, base: np.ndarray, dirs: np.ndarray, strokes: Sequence[float]) -> None:
    """Put ram i's frame at its base, facing its direction; rams beyond rig.xml's are attached from ram.xml."""
    for i, (x, d, stroke) in enumerate(zip(base, dirs, strokes), start=1):
        frame = spec.frame(f"ram{i}_frame")
        if frame is None:
            frame = spec.worldbody.add_frame(name=f"ram{i}_frame")
            template = mujoco.MjSpec.from_file(str(paths.assets_dir() / "ram.xml"))  # attaching moves its body
            frame.attach_body(template.body("mount"), f"ram{i}_", "")
        side = (i - 1) // 2 * RAM_LATERAL_STEP_M * (1.0 if d > 0 else -1.0)
        frame.pos = [float(x), side, 0.0]
        frame.quat = [1.0, 0.0, 0.0, 0.0] if d > 0 else [0.0, 0.0, 0.0, 1.0]  # half a turn about z, exactly
        spec.joint(f"ram{i}_stroke").range = [0.0, float(stroke)]
        # The visual barrel and rod follow the stroke (both massless).
        half = 0.5 * stroke + 0.045
        barrel = spec.geom(f"ram{i}_barrel")
        barrel.size = [barrel.size[0], half, 0.0]
        barrel.pos = [-half, 0.0, 0.0]
        spec.geom(f"ram{i}_rod").fromto = [-(stroke + 0.01), 0.0, 0.0, 0.0, 0.0, 0.0]


def _replace_springs(spec: mujoco.MjSpec, n: int, base: np.ndarray, dirs: np.ndarray, spring: SpringObject) -> None:
    """Remove rig.xml's object and add N - 1 springs between consecutive rod ends."""
    width, rgba = float(spec.tendon("spring1").width), list(spec.tendon("spring1").rgba)
    for sensor in [s for s in spec.sensors if s.name.startswith("spring")]:
        spec.delete(sensor)
    for actuator in [a for a in spec.actuators if a.name.startswith("spring")]:
        spec.delete(actuator)
    for tendon in [t for t in spec.tendons if t.name.startswith("spring")]:
        spec.delete(tendon)
    bank_class = spec.find_default("spring_bank")
    k_comp = float(spring.stiffness)
    k_tens = float(spring.tension_stiffness if spring.tension_stiffness is not None else spring.stiffness)
    for j in range(1, n):
        # L_j = d_j y_j - d_{j+1} y_{j+1} = D_j - (x_{j+1} - x_j), D_j = base_{j+1} - base_j.
        tendon = spec.add_tendon(name=f"spring{j}_length")
        tendon.wrap_joint(f"ram{j}_stroke", float(dirs[j - 1]))
        tendon.wrap_joint(f"ram{j + 1}_stroke", -float(dirs[j]))
        visual = spec.add_tendon(name=f"spring{j}", width=width, rgba=rgba)
        visual.wrap_site(f"ram{j}_end")
        visual.wrap_site(f"ram{j + 1}_end")
    for j in range(1, n):
        gap = float(base[j] - base[j - 1])
        for bank, k, limits in (
            ("compression", k_comp, [-_BANK_FORCE_LIMIT_N, 0.0]),
            ("tension", k_tens, [0.0, _BANK_FORCE_LIMIT_N]),
        ):
            act = spec.add_actuator(
                default=bank_class,
                name=f"spring{j}_{bank}_bank",
                trntype=mujoco.mjtTrn.mjTRN_TENDON,
                target=f"spring{j}_length",
            )
            # force = b0 + b1 * L_j = k (D_j - l) - k L_j = k (x_{j+1} - x_j - l).
            act.biasprm[:3] = [k * (gap - spring.free_length), -k, 0.0]
            act.forcerange = limits
    for j in range(1, n):
        for bank in ("compression", "tension"):
            spec.add_sensor(
                name=f"spring{j}_{bank}_force",
                type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
                objname=f"spring{j}_{bank}_bank",
            )


def _frame_cameras(spec: mujoco.MjSpec, centres: np.ndarray) -> None:
    """Centre the cameras and the floor on the object; step back for long chains."""
    mid = 0.5 * float(centres[0] + centres[-1])
    extent = float(centres[-1] - centres[0])
    scale = max(1.0, (extent + 1.0) / 1.12)
    front, top = spec.camera("front"), spec.camera("top")
    front.pos = [mid, -0.75 * scale, 0.55 * scale]
    top.pos = [mid, 0.0, 1.8 * scale]
    floor = spec.geom("floor")
    floor.pos = [mid, floor.pos[1], floor.pos[2]]
    floor.size = [max(1.2, 1.2 * scale), max(0.6, 0.6 * scale), floor.size[2]]


def _world_like(rig_spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """An empty spec with the rig's global options, so attaching the rig raises no conflict."""
    world = mujoco.MjSpec()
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
    return world


_PLACEMENT_FRAME = "placement"
"""Each rig's own frame in a batched spec (``rig<b>/placement``): where its copy sits."""


def _aligned_decimal_blocks(n_rigs: int) -> list[tuple[int, int]]:
    """``[0, n_rigs)`` as ``(start, k)`` blocks of 10**k rigs whose names share the digits of ``start // 10**k``.

    A block starts at a multiple of its size and, but for rigs 0-9, at a
    number with more digits than its size has zeros, so ``rig<start // 10**k>``
    followed by every k-digit suffix names exactly its rigs (``rig12`` + ``0``-``9``
    are rigs 120-129). At most 9 blocks per decimal digit of ``n_rigs``.
    """
    blocks, start = [], 0
    while start < n_rigs:
        k = 0
        while start % 10 ** (k + 1) == 0 and start + 10 ** (k + 1) <= n_rigs and (start > 0 or k == 0):
            k += 1
        blocks.append((start, k))
        start += 10**k
    return blocks


def batched_spec(rig_spec: mujoco.MjSpec, n_rigs: int) -> mujoco.MjSpec:
    """The spec of ``n_rigs`` independent copies of one rig, rig ``b`` prefixed ``rig_prefix(b)``.

    Built in O(B log B), not the O(B^2) of attaching B copies one after
    another into one spec (MjSpec's attach cost grows with the spec it
    attaches into): a spec of 10**k copies is ten attaches of the one of
    10**(k-1), and ``[0, B)`` is a few such blocks (:func:`_aligned_decimal_blocks`),
    their prefixes composing into each rig's ``rig<b>/``. Each copy sits in its
    own frame at ``(0, b RIG_SPACING_M, 0)``; every frame around it is at the
    origin, so the compiled model is bit-identical to one rig attached B times.
    Keyframes are dropped (their qpos would be one rig's).
    """
    if n_rigs < 1:
        raise ValueError(f"trials={n_rigs}: must be >= 1")
    rig_spec = rig_spec.copy()
    for key in list(rig_spec.keys):
        rig_spec.delete(key)
    one = _world_like(rig_spec)
    one.attach(rig_spec, prefix="/", frame=one.worldbody.add_frame(name="/" + _PLACEMENT_FRAME))
    powers = [one]  # powers[k]: 10**k copies named "<k digits>/..."
    world = _world_like(rig_spec)
    world.modelname = f"{rig_spec.modelname}_x{n_rigs}"
    for start, k in _aligned_decimal_blocks(n_rigs):
        while len(powers) <= k:
            tens = _world_like(rig_spec)
            for digit in range(10):
                tens.attach(powers[-1], prefix=str(digit), frame=tens.worldbody.add_frame())
            powers.append(tens)
        head = str(start // 10**k) if start > 0 or k == 0 else ""
        world.attach(powers[k], prefix="rig" + head, frame=world.worldbody.add_frame())
    for b in range(n_rigs):
        world.frame(rig_prefix(b) + _PLACEMENT_FRAME).pos = [0.0, RIG_SPACING_M * b, 0.0]
    return world


def build_batched_model(rig_spec: mujoco.MjSpec, n_rigs: int) -> mujoco.MjModel:
    """Compile ``n_rigs`` independent copies of one rig into one MjModel (:func:`batched_spec`).

    B = 1 goes through the same path (one prefixed copy). The copies share
    nothing: no contacts, no tendons or equalities between rigs. 1000 copies
    of the paper's rig build in well under a second.
    """
    return batched_spec(rig_spec, n_rigs).compile()


_QPOS_WIDTH = {
    int(mujoco.mjtJoint.mjJNT_FREE): 7,
    int(mujoco.mjtJoint.mjJNT_BALL): 4,
    int(mujoco.mjtJoint.mjJNT_SLIDE): 1,
    int(mujoco.mjtJoint.mjJNT_HINGE): 1,
}


def prefixed_qpos_addresses(model: mujoco.MjModel, prefix: str) -> np.ndarray:
    """qpos addresses of every joint whose name starts with ``prefix``, in joint order.

    For rig ``b`` of a batched model (``prefix = rig_prefix(b)``) that is the
    rig's whole qpos, in the order of a lone rig's.
    """
    out: list[int] = []
    for j in range(model.njnt):
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or "").startswith(prefix):
            start = int(model.jnt_qposadr[j])
            out.extend(range(start, start + _QPOS_WIDTH[int(model.jnt_type[j])]))
    return np.asarray(out, dtype=np.int64)


def rig_qpos_addresses(model: mujoco.MjModel, n_rigs: int) -> np.ndarray:
    """``(B, nq)``: where each entry of one rig's qpos lives in a batched model (one pass over the joints)."""
    per_rig: list[list[int]] = [[] for _ in range(n_rigs)]
    for j in range(model.njnt):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or ""
        head, slash, _ = name.partition("/")
        if slash and head.startswith("rig") and head[3:].isdigit() and int(head[3:]) < n_rigs:
            start = int(model.jnt_qposadr[j])
            per_rig[int(head[3:])].extend(range(start, start + _QPOS_WIDTH[int(model.jnt_type[j])]))
    return np.asarray(per_rig, dtype=np.int64)


def spring_force(model: mujoco.MjModel, data: mujoco.MjData, spring: ForceProbe, prefix: str = "") -> float:
    """The force [N] of one spring (or any probe) in ``data``, from its actuators' forces."""
    return float(sum(coef * data.actuator_force[model.actuator(prefix + name).id] for name, coef in spring.terms))


def spring_timestep_limit(
    rig: RigDescription, at_rest: tuple[mujoco.MjModel, mujoco.MjData] | None = None
) -> tuple[float, str]:
    """Largest physics step [s] for which the object's springs stay stable, and which spring sets it.

    The springs are explicit forces (bias actuators on tendons, force = b0 -
    k L), integrated by MuJoCo's semi-implicit Euler: an undamped spring of
    stiffness k on the effective mass m = 1 / (J M^-1 J^T) of its tendon is
    stable for dt < 2 / omega, omega = sqrt(k / m). Evaluated at rest
    (``at_rest``: :meth:`RigDescription.at_rest`, if already built).
    """
    model, data = at_rest if at_rest is not None else rig.at_rest()
    limit, which = math.inf, ""
    names = {name for probe in rig.springs for name, _ in probe.terms}
    for name in sorted(names):
        aid = model.actuator(name).id
        k = -float(model.actuator_biasprm[aid, 1])
        if model.actuator_trntype[aid] != mujoco.mjtTrn.mjTRN_TENDON or k <= 0:
            continue
        tendon = int(model.actuator_trnid[aid, 0])
        jac = _tendon_jacobian(model, data, tendon)
        solved = np.zeros(model.nv)
        mujoco.mj_solveM(model, data, solved[None, :], jac[None, :])
        inverse_mass = float(jac @ solved)
        if inverse_mass <= 0:
            continue
        omega = math.sqrt(k * inverse_mass)
        if 2.0 / omega < limit:
            limit, which = 2.0 / omega, f"{name}: k = {k:g} N/m on an effective mass of {1.0 / inverse_mass:.3g} kg"
    return limit, which


def _tendon_jacobian(model: mujoco.MjModel, data: mujoco.MjData, tendon: int) -> np.ndarray:
    """``(nv,)`` dL/dq of one tendon (dense, whatever MuJoCo's storage)."""
    ten_j = np.asarray(data.ten_J).reshape(-1)
    if not hasattr(model, "ten_J_rowadr"):  # older MuJoCo: dense (ntendon, nv)
        return ten_j.reshape(model.ntendon, model.nv)[tendon].copy()
    jac = np.zeros(model.nv)
    start, count = model.ten_J_rowadr[tendon], model.ten_J_rownnz[tendon]  # sparse rows (MuJoCo >= 3.3)
    jac[model.ten_J_colind[start : start + count]] = ten_j[start : start + count]
    return jac
