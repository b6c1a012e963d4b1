"""Hydraulic arms: planar boom-stick-gripper arms driven by cylinders pinned between links.

``assets/hydraulic_arm.xml`` is one arm; ``assets/two_arms.xml`` attaches two of
them facing each other (``arm1_`` at x = 0 extending towards +x, ``arm2_`` turned
half a turn about z at x = ``base_distance``) with a carried bar: each gripper
holds one rigid half and the halves are joined by a spring, the object's only
compliant element (no rigid loop: rigid grasps at both ends would over-constrain
the chain). The spring's force is the object's internal force, tension positive,
and both arms' load cells read it (the force sensor in the compliant element).

Geometry (:class:`ArmGeometry`) is read off the compiled model: joint positions,
link lengths, the pins of each cylinder. With it, in each arm's own x-z plane:

* inverse kinematics (:meth:`ArmGeometry.inverse`): grasp point and gripper angle
  -> shoulder, elbow (elbow down) and wrist angles, exact (so the object starts at
  its free length, with no internal force);
* each cylinder's pin-to-pin length as a function of its joint angle (a triangle:
  the two pins and the joint), and its inverse, so cylinder lengths <-> joint
  angles <-> grasp pose in closed form, vectorised over rigs and samples.

The task (:func:`hydromj.reference.carry`) plans the object's centre and axis
angle; each arm's agent corrects its grasp along the object's axis (the paper's
one-dimensional correction, now along the bar). :class:`ArmKinematics` turns the
plan and the corrections into each cylinder's stroke reference for its own P loop.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numba
import numpy as np

from hydromj import paths
from hydromj.hydraulics.cylinder import Cylinder, ForceProbe
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.rig import tile_rigs

if TYPE_CHECKING:
    from hydromj.rig import RigDescription, SpringObject

ARM_PREFIXES = ("arm1_", "arm2_")
JOINTS = ("shoulder", "elbow", "wrist")
CYLINDERS = ("boom_cylinder", "stick_cylinder", "wrist_cylinder")
_BANK_FORCE_LIMIT_N = 1e6


@dataclasses.dataclass(frozen=True)
class ArmGeometry:
    """One arm's planar geometry in its own frame (x forward, z up), read from the model [m].

    Attributes:
      shoulder: ``(2,)`` shoulder joint (x, z) in the arm's frame.
      boom, stick: link lengths (shoulder to elbow, elbow to wrist).
      grasp: wrist joint to grasp point, along the gripper.
      pins: per cylinder ``(barrel (2,), rod (2,), joint (2,))``: the barrel pin in the
        parent link's frame, the rod pin in the child link's frame and the joint's
        position in the parent link's frame.
    """

    shoulder: np.ndarray
    boom: float
    stick: float
    grasp: float
    pins: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]

    @classmethod
    def read(cls, model: mujoco.MjModel, prefix: str = "") -> ArmGeometry:
        """Read an arm (names as in ``hydraulic_arm.xml``, with ``prefix``) off a compiled model."""

        def xz(v) -> np.ndarray:
            return np.array([v[0], v[2]], dtype=np.float64)

        body = {n: model.body(prefix + n) for n in ("base", "boom", "stick", "gripper")}
        site = {
            n: model.site(prefix + n)
            for n in (
                "boom_barrel_pin",
                "boom_rod_pin",
                "stick_barrel_pin",
                "stick_rod_pin",
                "wrist_barrel_pin",
                "wrist_rod_pin",
                "grasp",
            )
        }
        for name in ("boom", "stick", "gripper"):
            if np.abs(model.body_quat[body[name].id] - [1, 0, 0, 0]).max() > 1e-12:
                raise ValueError(f"{prefix}{name}: links must not be rotated at rest (angles are joint angles)")
        pins = []
        for cyl, parent, child in (("boom", "base", "boom"), ("stick", "boom", "stick"), ("wrist", "stick", "gripper")):
            barrel, rod = site[f"{cyl}_barrel_pin"], site[f"{cyl}_rod_pin"]
            if model.site_bodyid[barrel.id] != body[parent].id or model.site_bodyid[rod.id] != body[child].id:
                raise ValueError(f"{prefix}{cyl}_cylinder: barrel pin on {parent}, rod pin on {child} expected")
            pins.append((xz(model.site_pos[barrel.id]), xz(model.site_pos[rod.id]), xz(model.body_pos[body[child].id])))
        grasp = site["grasp"]
        return cls(
            shoulder=xz(model.body_pos[body["boom"].id]),
            boom=float(model.body_pos[body["stick"].id][0]),
            stick=float(model.body_pos[body["gripper"].id][0]),
            grasp=float(model.site_pos[grasp.id][0]),
            pins=tuple(pins),
        )

    # ------------------------------------------------------------ kinematics
    def inverse(self, grasp: np.ndarray, angle: np.ndarray) -> np.ndarray:
        """Joint angles ``(..., 3)`` [rad] putting the grasp point at ``grasp`` ``(..., 2)`` with the gripper
        at ``angle``.

        Elbow down (the stick hangs below the boom-wrist line), as such cranes work.
        """
        grasp = np.asarray(grasp, dtype=np.float64)
        angle = np.asarray(angle, dtype=np.float64)
        wrist = grasp - self.grasp * np.stack([np.cos(angle), np.sin(angle)], axis=-1) - self.shoulder
        d2 = (wrist**2).sum(axis=-1)
        c2 = (d2 - self.boom**2 - self.stick**2) / (2.0 * self.boom * self.stick)
        if np.any(np.abs(c2) > 1.0):
            raise ValueError("grasp point out of the arm's reach")
        elbow = -np.arccos(c2)
        shoulder = np.arctan2(wrist[..., 1], wrist[..., 0]) - np.arctan2(
            self.stick * np.sin(elbow), self.boom + self.stick * np.cos(elbow)
        )
        return np.stack([shoulder, elbow, angle - shoulder - elbow], axis=-1)

    def forward(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grasp point ``(..., 2)`` [m] and gripper angle ``(...)`` [rad] of joint angles ``(..., 3)``."""
        q = np.asarray(joints, dtype=np.float64)
        a1 = q[..., 0]
        a2 = a1 + q[..., 1]
        a3 = a2 + q[..., 2]
        x = self.shoulder[0] + self.boom * np.cos(a1) + self.stick * np.cos(a2) + self.grasp * np.cos(a3)
        z = self.shoulder[1] + self.boom * np.sin(a1) + self.stick * np.sin(a2) + self.grasp * np.sin(a3)
        return np.stack([x, z], axis=-1), a3

    @functools.cached_property
    def _pin_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        barrel, rod, joint = (np.array([pin[k] for pin in self.pins]) for k in range(3))  # (3, 2) each
        return barrel, rod, joint

    def cylinder_lengths(self, joints: np.ndarray) -> np.ndarray:
        """Pin-to-pin length ``(..., 3)`` [m] of each cylinder at joint angles ``(..., 3)``."""
        barrel, rod, joint = self._pin_arrays
        q = np.asarray(joints, dtype=np.float64)
        c, s = np.cos(q), np.sin(q)
        px = joint[:, 0] + c * rod[:, 0] - s * rod[:, 1] - barrel[:, 0]
        pz = joint[:, 1] + s * rod[:, 0] + c * rod[:, 1] - barrel[:, 1]
        return np.hypot(px, pz)

    def joint_angles(self, lengths: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`cylinder_lengths`: the joint angles ``(..., 3)`` of pin lengths ``(..., 3)``.

        Each length fixes its joint angle up to a mirror about the pin line; the
        branch is the one of ``reference`` ``(3,)`` (the rest pose: an arm stays on
        its branch between its end stops).
        """
        barrel, rod, joint = self._pin_arrays
        d = joint - barrel
        # |d + R(q) rod|^2 = |d|^2 + |rod|^2 + 2 (A cos q + B sin q) = l^2
        a = (d * rod).sum(axis=1)
        b = d[:, 1] * rod[:, 0] - d[:, 0] * rod[:, 1]
        phase, amp = np.arctan2(b, a), np.hypot(a, b)
        reference = np.asarray(reference, dtype=np.float64)
        branch = np.where(_wrap(reference - phase) >= 0, 1.0, -1.0)
        rhs = 0.5 * (np.asarray(lengths, dtype=np.float64) ** 2 - (d * d).sum(axis=1) - (rod * rod).sum(axis=1))
        delta = np.arccos(np.clip(rhs / amp, -1.0, 1.0))
        return reference + _wrap(phase + branch * delta - reference)  # on the turn of the reference


def _wrap(angle):
    """Angle(s) [rad] wrapped into [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


@numba.njit(cache=True, nogil=True)
def _grasps_from_strokes(
    strokes, offsets, shoulder, links, barrel, rod, joint, reference, base_x, out
):  # pragma: no cover
    """Pin lengths -> joint angles -> world grasp points, for ``(m, 6)`` strokes: ``out`` ``(m, 2, 2)``.

    The compiled twin of ``ArmGeometry.joint_angles`` + ``forward`` and the
    arms' frames (checked against them in the tests).
    """
    boom, stick, grasp = links[0], links[1], links[2]
    two_pi = 2.0 * np.pi
    for m in range(strokes.shape[0]):
        for arm in range(2):
            q = np.empty(3)
            for i in range(3):
                dx, dz = joint[i, 0] - barrel[i, 0], joint[i, 1] - barrel[i, 1]
                a = dx * rod[i, 0] + dz * rod[i, 1]
                b = dz * rod[i, 0] - dx * rod[i, 1]
                phase, amp = np.arctan2(b, a), np.sqrt(a * a + b * b)
                branch = 1.0 if ((reference[i] - phase + np.pi) % two_pi - np.pi) >= 0 else -1.0
                length = strokes[m, 3 * arm + i] + offsets[3 * arm + i]
                rhs = 0.5 * (length * length - dx * dx - dz * dz - rod[i, 0] ** 2 - rod[i, 1] ** 2)
                delta = np.arccos(min(1.0, max(-1.0, rhs / amp)))
                q[i] = reference[i] + ((phase + branch * delta - reference[i] + np.pi) % two_pi - np.pi)
            a1 = q[0]
            a2 = a1 + q[1]
            a3 = a2 + q[2]
            x = shoulder[0] + boom * np.cos(a1) + stick * np.cos(a2) + grasp * np.cos(a3)
            z = shoulder[1] + boom * np.sin(a1) + stick * np.sin(a2) + grasp * np.sin(a3)
            out[m, arm, 0] = base_x[arm] + (x if arm == 0 else -x)
            out[m, arm, 1] = z


@numba.njit(cache=True, nogil=True)
def _strokes_from_targets(targets, gripper, shoulder, links, barrel, rod, joint, offsets, out):  # pragma: no cover
    """Inverse kinematics then pin lengths, for ``(n, B, 2, 2)`` local grasp targets: ``out`` ``(n, B, 6)``.

    The compiled twin of ``ArmGeometry.inverse`` + ``cylinder_lengths`` (same
    formulas, checked against them in the tests): the run loop calls it for
    every sample of every rig.
    """
    boom, stick, grasp = links[0], links[1], links[2]
    n, b = targets.shape[0], targets.shape[1]
    for k in range(n):
        for r in range(b):
            for arm in range(2):
                phi = gripper[k, r, arm]
                wx = targets[k, r, arm, 0] - grasp * np.cos(phi) - shoulder[0]
                wz = targets[k, r, arm, 1] - grasp * np.sin(phi) - shoulder[1]
                c2 = (wx * wx + wz * wz - boom * boom - stick * stick) / (2.0 * boom * stick)
                c2 = min(1.0, max(-1.0, c2))
                q1e = -np.arccos(c2)
                q0 = np.arctan2(wz, wx) - np.arctan2(stick * np.sin(q1e), boom + stick * np.cos(q1e))
                q = (q0, q1e, phi - q0 - q1e)
                for i in range(3):
                    c, s_ = np.cos(q[i]), np.sin(q[i])
                    px = joint[i, 0] + c * rod[i, 0] - s_ * rod[i, 1] - barrel[i, 0]
                    pz = joint[i, 1] + s_ * rod[i, 0] + c * rod[i, 1] - barrel[i, 1]
                    out[k, r, 3 * arm + i] = np.sqrt(px * px + pz * pz) - offsets[3 * arm + i]


@dataclasses.dataclass(frozen=True)
class ArmKinematics:
    """Plan -> cylinder strokes for two facing arms; strokes -> each arm's grasp along the object's axis.

    The plan is the object's pose ``(x_c, z_c, phi)`` [m, m, rad] in world x-z. The
    grasps sit ``half_span`` either side of the centre along the axis
    u = (cos phi, sin phi): arm 1's at c - half_span u (its gripper along +u), arm 2's
    at c + half_span u (its gripper along -u). Agent i's coordinate is its grasp
    point projected on the planned axis; its correction moves its grasp target
    along the axis.

    Attributes:
      geometry: the arm (both arms are copies).
      base_x: ``(2,)`` world x of each arm's base; arm 2 is turned half a turn about z.
      half_span: object centre to each grasp point [m].
      stroke_offset: ``(6,)`` each cylinder's pin length at y = 0 [m] (arm 1's three, then arm 2's).
      rest_joints: ``(3,)`` the home pose's joint angles (the branch of each cylinder's inverse).
      qpos_index: qpos address of each of the six joints in one rig.
      nq: length of one rig's qpos.
    """

    geometry: ArmGeometry
    base_x: np.ndarray
    half_span: float
    stroke_offset: np.ndarray
    rest_joints: np.ndarray
    qpos_index: tuple[int, ...]
    nq: int

    n_agents: int = 2

    def _grasp_targets(self, plan: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World grasp points ``(n, 2, 2)`` and axis ``(n, 2)`` of the plan ``(n, 3)``."""
        plan = np.asarray(plan, dtype=np.float64)
        axis = np.stack([np.cos(plan[:, 2]), np.sin(plan[:, 2])], axis=-1)
        centre = plan[:, :2]
        grasps = np.stack([centre - self.half_span * axis, centre + self.half_span * axis], axis=1)
        return grasps, axis

    # Arm 2's frame is arm 1's turned half a turn about z at its base: local x = -(x - base).
    _SIDE = np.array([1.0, -1.0])

    def _local(self, world: np.ndarray) -> np.ndarray:
        """World x-z points ``(..., 2 arms, 2)`` -> each arm's own frame."""
        x = self._SIDE * (world[..., 0] - self.base_x)
        return np.stack([x, world[..., 1]], axis=-1)

    def _world(self, local: np.ndarray) -> np.ndarray:
        """Each arm's own-frame points ``(..., 2 arms, 2)`` -> world x-z."""
        return np.stack([self.base_x + self._SIDE * local[..., 0], local[..., 1]], axis=-1)

    def agent_references(self, plan: np.ndarray) -> np.ndarray:
        """``(n, 2)``: each grasp's planned coordinate along the object's axis [m]."""
        grasps, axis = self._grasp_targets(plan)
        return np.einsum("nad,nd->na", grasps, axis)

    def joint_references(self, plan: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """``(n, B, 2, 3)`` joint angles [rad] for the plan with each arm's grasp moved by ``correction``
        ``(B, 2)`` [m].
        """
        grasps, axis = self._grasp_targets(plan)
        targets = grasps[:, None, :, :] + correction[None, :, :, None] * axis[:, None, None, :]  # (n, B, 2, 2)
        phi = np.asarray(plan, dtype=np.float64)[:, 2]
        # Arm 2 holds the bar pointing back along -u: in its own frame the gripper is at -phi.
        gripper = np.broadcast_to((phi[:, None] * self._SIDE)[:, None, :], targets.shape[:-1])
        return self.geometry.inverse(self._local(targets), gripper)

    def cylinder_references(self, plan: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """``(n, B, 6)`` stroke references [m] of the six cylinders (arm 1's boom, stick, wrist, then arm 2's).

        The inverse kinematics of :meth:`joint_references` and the pin lengths of
        ``ArmGeometry.cylinder_lengths``, compiled in one pass.
        """
        grasps, axis = self._grasp_targets(plan)
        targets = grasps[:, None, :, :] + correction[None, :, :, None] * axis[:, None, None, :]  # (n, B, 2, 2)
        phi = np.asarray(plan, dtype=np.float64)[:, 2]
        gripper = np.ascontiguousarray(np.broadcast_to((phi[:, None] * self._SIDE)[:, None, :], targets.shape[:-1]))
        local = self._local(targets)
        if np.any(
            np.hypot(
                local[..., 0] - self.geometry.shoulder[0] - self.geometry.grasp * np.cos(gripper),
                local[..., 1] - self.geometry.shoulder[1] - self.geometry.grasp * np.sin(gripper),
            )
            > self.geometry.boom + self.geometry.stick
        ):
            raise ValueError("grasp point out of the arm's reach")
        g = self.geometry
        barrel, rod, joint = g._pin_arrays
        out = np.empty(targets.shape[:2] + (6,))
        _strokes_from_targets(
            np.ascontiguousarray(local),
            gripper,
            g.shoulder,
            np.array([g.boom, g.stick, g.grasp]),
            barrel,
            rod,
            joint,
            self.stroke_offset,
            out,
        )
        return out

    def grasp_points(self, strokes: np.ndarray) -> np.ndarray:
        """``(..., 2, 2)`` world grasp points [m] of both arms from the six strokes ``(..., 6)``.

        ``ArmGeometry.joint_angles`` then ``forward`` in each arm's frame, compiled in one pass.
        """
        strokes = np.asarray(strokes, dtype=np.float64)
        flat = np.ascontiguousarray(strokes.reshape(-1, 6))
        g = self.geometry
        barrel, rod, joint = g._pin_arrays
        out = np.empty((flat.shape[0], 2, 2))
        _grasps_from_strokes(
            flat,
            self.stroke_offset,
            g.shoulder,
            np.array([g.boom, g.stick, g.grasp]),
            barrel,
            rod,
            joint,
            self.rest_joints,
            self.base_x,
            out,
        )
        return out.reshape(strokes.shape[:-1] + (2, 2))

    def grasp_points_reference(self, strokes: np.ndarray) -> np.ndarray:
        """:meth:`grasp_points` in plain numpy (the definition the compiled pass is checked against)."""
        strokes = np.asarray(strokes, dtype=np.float64)
        lengths = (strokes + self.stroke_offset).reshape(strokes.shape[:-1] + (2, 3))
        grasp, _ = self.geometry.forward(self.geometry.joint_angles(lengths, self.rest_joints))
        return self._world(grasp)

    def measure(self, plan: np.ndarray, strokes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each grasp's coordinate along the planned axis ``(n, B, 2)`` [m] and its distance from the plan
        ``(n, B, 2)`` [m], from strokes ``(n, B, 6)``."""
        grasps = self.grasp_points(strokes)
        planned, axis = self._grasp_targets(plan)
        return np.einsum("nbad,nd->nba", grasps, axis), np.linalg.norm(grasps - planned[:, None], axis=-1)

    def agent_positions(self, strokes: np.ndarray, plan: np.ndarray) -> np.ndarray:
        """``(n, B, 2)``: each grasp's coordinate along the planned axis [m], from strokes ``(n, B, 6)``."""
        return self.measure(plan, strokes)[0]

    def initial_qpos(self, plan_sample: np.ndarray) -> np.ndarray:
        """``(nq,)`` joint positions of one rig at the plan's pose, no corrections."""
        joints = self.joint_references(np.asarray(plan_sample, dtype=np.float64)[None], np.zeros((1, 2)))[0, 0]
        qpos = np.zeros(self.nq)
        qpos[list(self.qpos_index)] = joints.reshape(-1)
        return qpos


def build_two_arms(
    *,
    parameters: Sequence[CylinderParameters],
    spring: SpringObject,
    base_distance: float = 2.7,
    grasp_height: float = 0.3,
    name: str = "two_arms",
    xml_path: Path | None = None,
) -> RigDescription:
    """Build the two-arm rig (see the module docstring) from ``assets/two_arms.xml``.

    Args:
      parameters: the six cylinders' parameters, in :func:`cylinder_names` order.
      spring: the bar's spring (``hydromj.rig.SpringObject``): stiffness per sign
        of the force and free length (the gap between the halves at rest) [N/m, m].
      base_distance: x of arm 2's base [m] (arm 1's is at 0).
      grasp_height: height of the bar at rest [m].
      name: the rig's name.
      xml_path: base model (default ``assets/two_arms.xml``).

    Returns:
      The rig, at rest with the bar's centre midway
      between the bases, level, each cylinder mid-stroke there; joint ranges where
      each cylinder bottoms out.
    """
    from hydromj.rig import RigDescription  # start-up: MuJoCo only once the config is valid

    if len(parameters) != 6:
        raise ValueError(f"two arms have 6 cylinders, got {len(parameters)} parameter sets")
    spec = mujoco.MjSpec.from_file(str(xml_path or paths.assets_dir() / "two_arms.xml"))
    spec.frame("arm2_frame").pos = [float(base_distance), 0.0, 0.0]
    probe_model = spec.copy().compile()
    geometry = ArmGeometry.read(probe_model, ARM_PREFIXES[0])
    held = probe_model.body(ARM_PREFIXES[0] + "held_half")
    bar_half = float(
        probe_model.body_pos[held.id][0]
        + probe_model.site_pos[probe_model.site(ARM_PREFIXES[0] + "bar_end").id][0]
        - geometry.grasp
    )
    half_span = bar_half + 0.5 * float(spring.free_length)
    home = np.array([0.5 * float(base_distance), float(grasp_height), 0.0])
    reach = np.array([home[0] - half_span, home[1]])
    rest = geometry.inverse(reach, np.array(0.0))
    strokes = np.array([p.stroke for p in parameters[:3]])
    if any(abs(p.stroke - q.stroke) > 0 for p, q in zip(parameters[:3], parameters[3:])):
        raise ValueError("both arms need the same cylinder strokes (the arms are copies)")
    lengths = geometry.cylinder_lengths(rest)
    offsets = lengths - 0.5 * strokes  # each cylinder mid-stroke at rest
    ends = np.stack([geometry.joint_angles(offsets, rest), geometry.joint_angles(offsets + strokes, rest)])
    for prefix in ARM_PREFIXES:
        for i, joint in enumerate(JOINTS):
            spec.joint(prefix + joint).range = [float(ends[:, i].min()), float(ends[:, i].max())]
    k_comp = float(spring.stiffness)
    k_tens = float(spring.tension_stiffness if spring.tension_stiffness is not None else spring.stiffness)
    for bank, k in (("compression", k_comp), ("tension", k_tens)):
        # force = k (l - L): pushes the halves apart when the spring is shorter than its free length.
        spec.actuator(f"spring1_{bank}_bank").biasprm[:3] = [k * float(spring.free_length), -k, 0.0]
    for key in list(spec.keys):
        spec.delete(key)
    model = spec.copy().compile()
    qpos_index = tuple(int(model.jnt_qposadr[model.joint(p + j).id]) for p in ARM_PREFIXES for j in JOINTS)
    kinematics = ArmKinematics(
        geometry=geometry,
        base_x=np.array([0.0, float(base_distance)]),
        half_span=half_span,
        stroke_offset=np.tile(offsets, 2),
        rest_joints=rest,
        qpos_index=qpos_index,
        nq=int(model.nq),
    )
    spec.add_key(name="home", qpos=kinematics.initial_qpos(home).tolist())
    tension = ForceProbe("spring1", (("spring1_compression_bank", -1.0), ("spring1_tension_bank", -1.0)))
    cylinders = tuple(
        Cylinder(n, prm, float(off)) for n, prm, off in zip(cylinder_names(), parameters, np.tile(offsets, 2))
    )
    return RigDescription(
        name=name,
        spec=spec,
        cylinders=cylinders,
        load_cells=(ForceProbe("arm1_load_cell", tension.terms), ForceProbe("arm2_load_cell", tension.terms)),
        springs=(tension,),
        spring_tendons=("spring1",),
        kinematics=kinematics,
        home=home,
        cell_springs=(1, 1),
        agent_prefix="arm",
        kind="arms",
    )


def cylinder_names() -> list[str]:
    """The six cylinders' actuator names: arm 1's boom, stick, wrist, then arm 2's."""
    return [p + c for p in ARM_PREFIXES for c in CYLINDERS]


@dataclasses.dataclass(frozen=True)
class CylinderAgentKinematics:
    """The same two arms with one agent per cylinder (``rig.agents=cylinders``): the comparison case.

    Agent c's coordinate is cylinder c's stroke; its correction is added to the
    stroke reference the inverse kinematics gives for the plan; each reads its
    arm's load cell (the bar's spring).
    """

    arms: ArmKinematics

    n_agents: int = 6

    @property
    def nq(self) -> int:
        return self.arms.nq

    def agent_references(self, plan: np.ndarray) -> np.ndarray:
        """``(n, 6)`` the planned strokes [m]."""
        return self.arms.cylinder_references(plan, np.zeros((1, 2)))[:, 0]

    def cylinder_references(self, plan: np.ndarray, correction: np.ndarray) -> np.ndarray:
        """``(n, B, 6)`` planned strokes plus each cylinder's correction ``(B, 6)`` [m]."""
        strokes = tile_rigs(self.agent_references(plan), correction.shape[0])
        strokes += correction
        return strokes

    def agent_positions(self, strokes: np.ndarray, plan: np.ndarray) -> np.ndarray:  # noqa: ARG002
        """``(n, B, 6)`` the strokes themselves [m]."""
        return strokes

    def measure(self, plan: np.ndarray, strokes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The strokes ``(n, B, 6)`` [m] and their distance from the planned strokes."""
        return strokes, np.abs(tile_rigs(self.agent_references(plan), strokes.shape[1]) - strokes)

    def initial_qpos(self, plan_sample: np.ndarray) -> np.ndarray:
        return self.arms.initial_qpos(plan_sample)


def per_cylinder_agents(rig):
    """The two-arm rig with one learner per cylinder (each reads its arm's load cell)."""
    cells = tuple(ForceProbe(f"{name}_load_cell", rig.load_cells[0].terms) for name in cylinder_names())
    return dataclasses.replace(
        rig,
        load_cells=cells,
        kinematics=CylinderAgentKinematics(rig.kinematics),
        cell_springs=(1,) * 6,
        agent_prefix="cylinder",
    )
