"""Hydraulic cylinders as a component of any MuJoCo model.

A cylinder binds to one named MuJoCo actuator, of any transmission MuJoCo
offers (a slide or hinge joint, a tendon such as a spatial tendon between the
barrel and rod attach points, a slider-crank). Each physics step:

1. MuJoCo's position/velocity stage (``mj_step1``) gives the actuator's length
   at t_k; the cylinder's stroke is ``y = actuator_length - stroke_offset``
   (0 = fully retracted);
2. the valve and chambers (``hydromj.hydraulics.servo``) catch up over the step
   that just ended, [t_k-1, t_k], by RK4 with the stroke at its midpoint, the
   mean velocity (y_k - y_k-1) / dt and the command held over it; the P loop then
   samples y_k for the step ahead (a continuous one acts at each step's midpoint);
3. the force ``A1 P1 - A2 P2`` at t_k goes into the actuator's control,
   which must be a plain force input (unit gain, no bias, no dynamics, no
   control limits): MuJoCo applies it through the transmission's moment arm;
4. MuJoCo's acceleration stage and integration (``mj_step2``), with the implicit
   joint damping made the trapezoid (second order; ``docs/modelling.md``).

``mj_step1`` + ``mj_step2`` is MuJoCo's own split of ``mj_step`` for
controllers that need the current state, bit-identical to ``mj_step`` with the
Euler and implicit integrators. The whole loop runs in one compiled function
(:func:`run_steps`) with no Python per step or per cylinder.

Example, on a model the user wrote (see ``examples/attach_cylinders.py``)::

    spec = mujoco.MjSpec.from_file("my_machine.xml")
    make_force_actuators(spec, ["boom_cylinder"])     # unit gain, no bias or limits
    model = spec.compile()
    cylinders = HydraulicCylinders(model, [Cylinder("boom_cylinder", CylinderParameters(stroke=0.4),
                                                    stroke_offset=0.62)])
    data = mujoco.MjData(model)
    cylinders.reset(data)                             # static balance, gravity included
    for _ in range(1000):
        cylinders.step(data, references=[0.2])        # P loop on the stroke [m], one step
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from hydromj.hydraulics import servo
from hydromj.hydraulics.binding import (
    ForceProbe,
    _actuator_id,
    check_force_actuator,
    make_force_actuators,
    resolve_probes,
)
from hydromj.hydraulics.kernel import DIVERGED_FORCE_N, FAULTS, OVERTRAVEL_M, run_steps
from hydromj.hydraulics.parameters import MAX_HYDRAULIC_SUBSTEPS, CylinderParameters, pack
from hydromj.hydraulics.supply import SupplyParameters

__all__ = [
    "DIVERGED_FORCE_N",
    "OVERTRAVEL_M",
    "Cylinder",
    "ForceProbe",
    "HydraulicCylinders",
    "SimulationDiverged",
    "make_force_actuators",
    "run_steps",
]

FRICTION_SOLREF = (0.002, 1.0)
FRICTION_SOLIMP = (0.999, 0.9999, 0.001, 0.5, 2.0)
"""Seal friction is MuJoCo's friction-loss constraint made stiff (2 ms time constant, the
smallest MuJoCo allows at a 1 ms step; impedance 0.999): below the friction level a
stuck rod creeps at v = F R / b, about 1e-7 m/s per newton for a 10 kg rod, where
MuJoCo's default soft friction (20 ms, 0.9) creeps 1000 times faster (docs/hydraulics.md)."""


_NO_DOFS = np.zeros(0, dtype=np.int64)


class SimulationDiverged(RuntimeError):
    """A state became non-finite (or blew up past any physical value).

    Attributes:
      step: index of the physics step (within the call) where it happened, if known.
      rig: index of the rig, if known.
      cylinder: the cylinder's actuator name, if known.
    """

    def __init__(
        self, message: str, *, step: int | None = None, rig: int | None = None, cylinder: str | None = None
    ) -> None:
        super().__init__(message)
        self.step = step
        self.rig = rig
        self.cylinder = cylinder


@dataclasses.dataclass(frozen=True)
class Cylinder:
    """One hydraulic cylinder bound to a MuJoCo actuator.

    Attributes:
      actuator: name of the actuator it drives (a plain force input).
      parameters: valve, chamber, oil and P-loop parameters.
      stroke_offset: actuator length [m] at full retraction: the cylinder's
        stroke is ``y = actuator_length - stroke_offset``, in [0, stroke].
        0 for a slide joint whose range is [0, L]; for a cylinder on a spatial
        tendon between its pins, the pin distance when fully retracted.
    """

    actuator: str
    parameters: CylinderParameters
    stroke_offset: float = 0.0


class HydraulicCylinders:
    """The cylinders of one model, arranged ``(B, N)``: B copies (rigs) of N cylinders each.

    For a user's own model, B = 1 and the names are used as they are; a batch
    of rigs built by :func:`hydromj.rig.build_batched_model` passes one name
    prefix per rig. One physics path for one rig and for many.

    Args:
      model: the compiled model; every bound actuator must be a plain force
        input (see :func:`make_force_actuators`).
      cylinders: the N cylinders of one rig.
      prefixes: name prefix of each of the B rigs (default one rig, no prefix).
      probes: forces to sample every step (load cells, spring forces).
      supply: each rig's power unit, shared by its cylinders (default: the
        paper's ideal supply at each cylinder's ``supply_pressure``).
      check_timestep: refuse a ``model.opt.timestep`` past the explicit
        coupling's stable limit (:meth:`max_stable_timestep`), here (at the
        model's ``qpos0``), at :meth:`reset` (at the configuration reset to)
        and whenever :meth:`step` finds the timestep changed; False skips the
        check, for users who know better (the run may then blow up, which
        :meth:`step` still reports).
      overtravel: how far past either end of its stroke [m] a rod may go
        before :meth:`step` stops with :class:`SimulationDiverged` (the give
        of the model's end stops; default :data:`OVERTRAVEL_M`).

    Raises:
      ValueError: an actuator is missing or not a plain force input, the
        supply does not fit, or the timestep is past the stable limit (names
        the cylinder, the timestep and the limit).

    Seal friction (``coulomb_friction``, ``static_friction``) is applied by
    MuJoCo as the friction loss of the cylinder's joint or tendon, and
    ``viscous_friction`` is added to its damping: the component owns those two
    values of ``model`` for joint and tendon transmissions (other transmissions
    refuse friction). Chamber pressures are written to user sensors named
    ``<actuator>_cap_pressure`` / ``<actuator>_rod_pressure`` when the model has them.

    Attributes:
      states: ``(B, N, 4)`` P1 [Pa], P2 [Pa], spool x_v [m], spool velocity [m/s].
      params: ``(B, N, P)`` packed parameter rows (``parameters.PACKED_FIELDS``).
      supply_pressure: ``(B,)`` each rig's supply pressure [Pa].
      pressure_clips: ``(B,)`` chamber pressures clipped at the cavitation floor since reset (one per chamber and step).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        cylinders: Sequence[Cylinder],
        *,
        prefixes: Sequence[str] = ("",),
        probes: Sequence[ForceProbe] = (),
        supply: SupplyParameters | None = None,
        check_timestep: bool = True,
        overtravel: float = OVERTRAVEL_M,
    ) -> None:
        if not cylinders:
            raise ValueError("no cylinders given")
        if not (math.isfinite(overtravel) and overtravel >= 0):
            raise ValueError(f"overtravel={overtravel!r}: must be a finite distance >= 0 [m]")
        self.check_timestep = bool(check_timestep)
        self.overtravel = float(overtravel)
        self.model = model
        self.cylinders = tuple(cylinders)
        self.prefixes = tuple(prefixes)
        n_rigs, n_cyl = len(self.prefixes), len(self.cylinders)
        self.actuator_id = np.array(
            [[_actuator_id(model, p + c.actuator) for c in self.cylinders] for p in self.prefixes], dtype=np.int64
        )
        for aid in np.unique(self.actuator_id):
            check_force_actuator(model, int(aid))
        self.stroke_offset = np.array([[c.stroke_offset for c in self.cylinders]] * n_rigs, dtype=np.float64)
        self.params = pack([c.parameters for c in self.cylinders], n_rigs)
        self.rig_parameters: tuple[tuple[CylinderParameters, ...], ...] = (
            tuple(c.parameters for c in self.cylinders),
        ) * n_rigs
        """Each rig's N cylinder parameters (all the same unless :meth:`use_parameters` set them)."""
        self.states = np.zeros((n_rigs, n_cyl, servo.N_STATE))
        self.probes = tuple(probes)
        self.probe_id, self.probe_coef = resolve_probes(model, self.probes, self.prefixes)
        self._no_offset = np.zeros((n_rigs, n_cyl))
        self.supply = supply or SupplyParameters()
        settings = {c.parameters.supply_pressure for c in self.cylinders}
        if not self.supply.ideal and len(settings) > 1:
            raise ValueError(
                f"supply.pump_flow={self.supply.pump_flow!r}: one power unit per rig needs one "
                f"hydraulics.supply_pressure for all its cylinders (got {sorted(settings)})"
            )
        self.supply.validate(max(settings))
        self.supply_setting = np.full(n_rigs, max(settings))
        self.supply_params = self.supply.packed(max(settings))
        self.supply_pressure = self.supply_setting.copy()
        self.pressure_clips = np.zeros(n_rigs, dtype=np.int64)
        self.wiring = np.zeros((n_rigs, n_cyl, 5), dtype=np.int64)
        self.held_command = np.zeros((n_rigs, n_cyl))
        self.previous = np.zeros((n_rigs, n_cyl, 2))
        self._timestep: float | None = None
        self.friction_wiring, self.friction_base = self._bind_friction()
        self.pressure_adr = self._pressure_sensors()
        self._checked_timestep: float | None = None
        if self.check_timestep:
            self._check_timestep(mujoco.MjData(model))

    @property
    def shape(self) -> tuple[int, int]:
        """``(B, N)``."""
        return self.actuator_id.shape

    def strokes(self, data: mujoco.MjData) -> np.ndarray:
        """``(B, N)`` stroke y [m] of every cylinder at ``data``'s last position stage."""
        return data.actuator_length[self.actuator_id] - self.stroke_offset

    def reset(self, data: mujoco.MjData) -> np.ndarray:
        """Close every spool and balance the chambers against each cylinder's static load.

        ``data`` holds the configuration (qpos) to start from; its velocities are
        zeroed. The load is what the rest of the model exerts along each
        cylinder's transmission at rest, gravity included: the cylinder forces f
        solve ``moment^T f = qfrc_inverse - (other actuators' force)`` over the
        degrees of freedom the rig's cylinders move (MuJoCo's inverse dynamics
        at zero acceleration), exactly where the system is square, in the least
        squares sense otherwise. Each chamber pair then holds f with
        ``P1 + P2 = Ps + Pr``: A1 P1 - A2 P2 = f.

        Returns:
          ``(B, N)`` the static cylinder forces f [N].
        """
        model = self.model
        data.qvel[:] = 0.0
        data.ctrl[self.actuator_id] = 0.0
        mujoco.mj_forward(model, data)
        moment = np.zeros((model.nu, model.nv))
        mujoco.mju_sparse2dense(
            moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind
        )
        other = data.qfrc_actuator.copy()  # cylinders are at 0: these are the other actuators
        data.qacc[:] = 0.0
        mujoco.mj_inverse(model, data)
        need = data.qfrc_inverse - other - data.qfrc_applied
        force = np.empty(self.shape)
        for b in range(self.shape[0]):
            rows = moment[self.actuator_id[b]]  # (N, nv)
            dofs = np.flatnonzero(np.any(rows != 0.0, axis=0))
            a = rows[:, dofs].T  # (n_dofs, N)
            if a.shape[0] == a.shape[1]:
                force[b] = np.linalg.solve(a, need[dofs])
            else:
                force[b] = np.linalg.lstsq(a, need[dofs], rcond=None)[0]
        a1 = self.params[..., servo.A1]
        a2 = self.params[..., servo.A2]
        total = self.params[..., servo.PS] + self.params[..., servo.PR]
        p1 = (a2 * total + force) / (a1 + a2)  # A1 P1 - A2 (total - P1) = f
        self.states[..., servo.P1] = p1
        self.states[..., servo.P2] = total - p1
        self.states[..., servo.XV] = 0.0
        self.states[..., servo.VV] = 0.0
        data.ctrl[self.actuator_id] = a1 * p1 - a2 * (total - p1)
        mujoco.mj_forward(model, data)
        self.supply_pressure[:] = self.supply_setting
        self.pressure_clips[:] = 0
        self.held_command[:] = 0.0
        self.wiring[..., 3] = 0
        self.wiring[..., 4] = 0  # the fluid is at the configuration's instant: nothing to catch up with
        if self.check_timestep:
            self._check_timestep(data)
        return force

    def _bind_friction(self) -> tuple[np.ndarray, np.ndarray]:
        """Wire each cylinder with seal friction to its joint's dof or its tendon; add viscous friction to damping."""
        model = self.model
        wiring, base = [], []
        for (b, c), aid in np.ndenumerate(self.actuator_id):
            prm = self.cylinders[c].parameters
            if not (prm.has_friction or prm.viscous_friction > 0):
                continue
            name = self.prefixes[b] + self.cylinders[c].actuator
            gear = abs(float(model.actuator_gear[aid, 0]))
            trn, target = int(model.actuator_trntype[aid]), int(model.actuator_trnid[aid, 0])
            if trn == mujoco.mjtTrn.mjTRN_JOINT:
                kind, index = 0, int(model.jnt_dofadr[target])
                model.dof_damping[index] += gear * gear * prm.viscous_friction
                own = float(model.dof_frictionloss[index])
                if prm.has_friction:
                    model.dof_solref[index] = FRICTION_SOLREF
                    model.dof_solimp[index] = FRICTION_SOLIMP
            elif trn == mujoco.mjtTrn.mjTRN_TENDON:
                kind, index = 1, target
                model.tendon_damping[index] += gear * gear * prm.viscous_friction
                own = float(model.tendon_frictionloss[index])
                if prm.has_friction:
                    model.tendon_solref_fri[index] = FRICTION_SOLREF
                    model.tendon_solimp_fri[index] = FRICTION_SOLIMP
            else:
                raise ValueError(
                    f"actuator {name!r}: seal friction needs a joint or tendon transmission, "
                    f"not {mujoco.mjtTrn(trn).name}"
                )
            if prm.has_friction:
                wiring.append((b, c, kind, index))
                base.append((own, gear))
        return (np.array(wiring, dtype=np.int64).reshape(-1, 4), np.array(base, dtype=np.float64).reshape(-1, 2))

    def _pressure_sensors(self) -> np.ndarray:
        """``(B, N, 2)`` sensordata addresses of user sensors ``<actuator>_cap_pressure`` / ``_rod_pressure``
        (-1: none).
        """
        adr = np.full(self.shape + (2,), -1, dtype=np.int64)
        for (b, c), _ in np.ndenumerate(self.actuator_id):
            for j, side in enumerate(("cap", "rod")):
                sid = mujoco.mj_name2id(
                    self.model,
                    mujoco.mjtObj.mjOBJ_SENSOR,
                    f"{self.prefixes[b]}{self.cylinders[c].actuator}_{side}_pressure",
                )
                if sid >= 0:
                    adr[b, c, j] = self.model.sensor_adr[sid]
        return adr

    def _configure(self, timestep: float) -> None:
        """Per-cylinder model choice, sub-steps and control-sample period for the physics step [s]."""
        if timestep == self._timestep:
            return
        for c, cyl in enumerate(self.cylinders):
            prm = cyl.parameters
            steps = 0  # a continuous P loop
            if prm.control_period > 0:
                steps = round(prm.control_period / timestep)
                if steps < 1 or abs(steps * timestep - prm.control_period) > 1e-9 * prm.control_period:
                    raise ValueError(
                        f"{cyl.actuator}.control_period={prm.control_period!r}: must be a whole number "
                        f"of physics steps of {timestep:g} s"
                    )
            for b, rig in enumerate(self.rig_parameters):
                substeps = rig[c].hydraulic_substeps(timestep)
                if substeps > MAX_HYDRAULIC_SUBSTEPS:
                    raise ValueError(
                        f"{cyl.actuator}.laminar_pressure={rig[c].laminar_pressure!r}: needs {substeps} chamber "
                        f"sub-steps per physics step of {timestep:g} s, more than {MAX_HYDRAULIC_SUBSTEPS}; "
                        f"widen the laminar region or shorten the step"
                    )
                self.wiring[b, c, 0] = int(rig[c].extended or not self.supply.ideal)
                self.wiring[b, c, 1] = substeps
            self.wiring[:, c, 2] = steps
        self._timestep = timestep

    def use_parameters(self, parameters: Sequence[Sequence[CylinderParameters]]) -> None:
        """Give each rig its own cylinder parameters from the next :meth:`reset` on (B candidate machines).

        Args:
          parameters: B sequences of N :class:`CylinderParameters`, rig by rig, cylinder by cylinder.

        Raises:
          ValueError: the shape is not ``(B, N)``, a parameter set is not physical
            (``CylinderParameters.validate``) or needs too many chamber sub-steps at the
            model's timestep, or it changes what the model was built with: seal friction
            on a cylinder built without it, its viscous friction (MuJoCo's damping), its
            control period, or one power unit's setting.
        """
        rows = tuple(tuple(rig) for rig in parameters)
        if len(rows) != self.shape[0] or any(len(rig) != self.shape[1] for rig in rows):
            raise ValueError(f"parameters: need {self.shape[0]} rigs of {self.shape[1]} cylinders")
        wired = {(int(b), int(c)) for b, c in self.friction_wiring[:, :2]}
        for b, rig in enumerate(rows):
            for c, prm in enumerate(rig):
                name = self.prefixes[b] + self.cylinders[c].actuator
                prm.validate(prefix=name)
                built = self.cylinders[c].parameters
                if prm.has_friction and (b, c) not in wired:
                    raise ValueError(f"{name}: seal friction needs the cylinder built with friction (it was not)")
                for fixed in ("viscous_friction", "control_period"):
                    if getattr(prm, fixed) != getattr(built, fixed):
                        raise ValueError(f"{name}.{fixed}: fixed when the model was built ({getattr(built, fixed)!r})")
            settings = {p.supply_pressure for p in rig}
            if not self.supply.ideal and len(settings) > 1:
                raise ValueError(f"rig {b}: one power unit needs one supply_pressure for all its cylinders")
        self.rig_parameters = rows
        self.params[:] = np.stack([np.stack([p.packed() for p in rig]) for rig in rows])
        self.supply_setting[:] = [max(p.supply_pressure for p in rig) for rig in rows]
        self._timestep = None  # re-derive the model choice and sub-steps per rig, now (a bad one raises here)
        self._checked_timestep = None
        self._configure(float(self.model.opt.timestep))

    def effective_mass(self, data: mujoco.MjData) -> np.ndarray:
        """``(B, N)`` mass [kg] each cylinder drives through its transmission at ``data``'s configuration.

        1 / (J M^-1 J^T) with J the actuator's moment row (for a slide joint
        with unit gear, the moving mass; for a cylinder on a linkage, the
        inertia of everything it moves, reflected to its own axis).
        """
        model = self.model
        mujoco.mj_forward(model, data)
        out = np.empty(self.shape)
        j = np.zeros((1, model.nv))
        x = np.zeros((1, model.nv))
        for idx, aid in np.ndenumerate(self.actuator_id):
            j[:] = 0.0  # the actuator's moment row, from MuJoCo's sparse storage
            start, count = data.moment_rowadr[aid], data.moment_rownnz[aid]
            j[0, data.moment_colind[start : start + count]] = data.actuator_moment[start : start + count]
            mujoco.mj_solveM(model, data, x, j)
            out[idx] = 1.0 / float(j[0] @ x[0])
        return out

    def stable_timesteps(self, data: mujoco.MjData) -> np.ndarray:
        """``(B, N)`` largest physics step [s] of each cylinder at ``data``'s configuration.

        The explicit coupling keeps omega_max dt <= 2 for the fastest of the
        cylinder's oil column (on its effective mass, see :meth:`effective_mass`)
        and its spool (``CylinderParameters.max_stable_timestep``).
        """
        mass = self.effective_mass(data)
        return np.array(
            [[p.max_stable_timestep(float(m)) for p, m in zip(rig, row)] for rig, row in zip(self.rig_parameters, mass)]
        )

    def max_stable_timestep(self, data: mujoco.MjData) -> float:
        """Largest physics step [s] for the explicit coupling, from each cylinder's effective mass."""
        return float(self.stable_timesteps(data).min())

    def _check_timestep(self, data: mujoco.MjData) -> None:
        """Raise ``ValueError`` naming the cylinder if ``model.opt.timestep`` is past its stable limit at ``data``."""
        dt = float(self.model.opt.timestep)
        limits = self.stable_timesteps(data)
        b, c = np.unravel_index(np.argmin(limits), limits.shape)
        if dt > limits[b, c]:
            raise ValueError(
                f"cylinder {self.prefixes[b] + self.cylinders[c].actuator!r}: timestep {dt:g} s is past its stable "
                f"limit {limits[b, c]:.4g} s (max_stable_timestep); shorten model.opt.timestep, or pass "
                f"check_timestep=False to HydraulicCylinders to run anyway"
            )
        self._checked_timestep = dt

    def step(
        self,
        data: mujoco.MjData,
        references: np.ndarray,
        *,
        n_steps: int | None = None,
        encoder_offset: np.ndarray | None = None,
        encoder_resolution: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance physics steps with the P loops following ``references``.

        Args:
          data: the MjData to advance.
          references: stroke references [m]: ``(N,)`` or ``(B, N)`` held for
            ``n_steps`` (default 1), or ``(n, B, N)`` one per step.
          n_steps: steps to take with a held reference.
          encoder_offset: ``(B, N)`` error of the position readings [m].
          encoder_resolution: quantisation of the readings [m].

        Returns:
          ``(stroke (n, B, N) [m], probes (n, B, M) [N])``, sampled at the start of each step.

        Raises:
          SimulationDiverged: a cylinder is no longer physical: a state or its
            force became non-finite (or absurd), a chamber volume non-positive,
            or its stroke left [0, L] by more than ``overtravel``. The message
            names the cylinder, its rig and the time; MuJoCo has not been given
            that step's force.
          ValueError: the timestep changed to one past the stable limit (see ``check_timestep``).
        """
        refs = np.asarray(references, dtype=np.float64)
        if refs.ndim < 3:
            refs = np.broadcast_to(refs, (n_steps or 1,) + self.shape)
        elif n_steps is not None and n_steps != refs.shape[0]:
            raise ValueError(f"n_steps={n_steps} but references hold {refs.shape[0]} steps")
        refs = np.ascontiguousarray(refs)
        if refs.shape[1:] != self.shape:
            raise ValueError(f"references of shape {refs.shape}: need (n, {self.shape[0]}, {self.shape[1]})")
        n = refs.shape[0]
        stroke = np.empty((n,) + self.shape)
        probe = np.empty((n, self.shape[0], len(self.probes)))
        given = None if encoder_offset is None else np.asarray(encoder_offset)  # an array stays itself
        if given is None:
            offset = self._no_offset
        elif given.shape == self.shape and given.dtype == np.float64 and given.flags.c_contiguous:
            offset = given  # as the loop reads it already
        else:
            offset = np.ascontiguousarray(np.broadcast_to(given, self.shape), dtype=np.float64)
        timestep = float(self.model.opt.timestep)
        if self.check_timestep and timestep != self._checked_timestep:  # set or changed since the last check
            scratch = mujoco.MjData(self.model)
            scratch.qpos[:] = data.qpos
            self._check_timestep(scratch)
        self._configure(timestep)
        model = self.model
        t0 = float(data.time)
        bad_step, bad_rig, bad_cylinder, code = run_steps(
            model._address,
            data._address,
            data.actuator_length,
            data.actuator_velocity,
            data.actuator_force,
            data.ctrl,
            self.actuator_id,
            self.stroke_offset,
            refs,
            offset,
            float(encoder_resolution),
            self.states,
            self.params,
            timestep,
            self.probe_id,
            self.probe_coef,
            stroke,
            probe,
            self.wiring,
            self.held_command,
            self.previous,
            self.supply_pressure,
            self.supply_setting,
            self.supply_params,
            self.pressure_clips,
            self.friction_wiring,
            self.friction_base,
            model.dof_frictionloss,
            model.tendon_frictionloss,
            self._implicitly_damped_dofs(),
            model.dof_damping,
            self.pressure_adr,
            data.sensordata,
            self.overtravel,
        )
        if code == 4:
            probe_name = self.probes[bad_cylinder].name
            raise SimulationDiverged(
                f"probe {probe_name!r} of rig {bad_rig} at t={t0 + bad_step * timestep:.4f} s: {FAULTS[code]}",
                step=int(bad_step),
                rig=int(bad_rig),
            )
        if bad_step >= 0:
            name = self.prefixes[bad_rig] + self.cylinders[bad_cylinder].actuator
            y = float(stroke[bad_step, bad_rig, bad_cylinder])
            raise SimulationDiverged(
                f"cylinder {name!r} of rig {bad_rig} at t={t0 + bad_step * timestep:.4f} s: {FAULTS[code]} "
                f"(stroke {y:.4g} m of [0, {self.cylinders[bad_cylinder].parameters.stroke:g}] m, pressures "
                f"{self.states[bad_rig, bad_cylinder, servo.P1]:.4g} / "
                f"{self.states[bad_rig, bad_cylinder, servo.P2]:.4g} Pa)",
                step=int(bad_step),
                rig=int(bad_rig),
                cylinder=name,
            )
        return stroke, probe

    def _implicitly_damped_dofs(self) -> np.ndarray:
        """The damped degrees of freedom whose damping MuJoCo's integrator takes implicitly (the kernel's trapezoid)."""
        opt, kinds = self.model.opt, mujoco.mjtIntegrator
        if opt.integrator == kinds.mjINT_EULER:
            implicit = not opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
        else:
            implicit = opt.integrator in (kinds.mjINT_IMPLICIT, kinds.mjINT_IMPLICITFAST)
        if not implicit:
            return _NO_DOFS
        return np.flatnonzero(self.model.dof_damping > 0.0)

    def pressures(self) -> np.ndarray:
        """``(B, N, 2)`` chamber pressures (P1, P2) [Pa]."""
        return self.states[..., servo.P1 : servo.P2 + 1].copy()  # P1, P2 are the state's first two entries

    def forces(self) -> np.ndarray:
        """``(B, N)`` cylinder forces A1 P1 - A2 P2 [N] of the current states."""
        return (
            self.params[..., servo.A1] * self.states[..., servo.P1]
            - self.params[..., servo.A2] * self.states[..., servo.P2]
        )


def cylinders_from_mapping(
    parameters: Mapping[str, CylinderParameters], stroke_offsets: Mapping[str, float] | None = None
) -> list[Cylinder]:
    """``{actuator: parameters}`` (and optional ``{actuator: offset}``) -> cylinders, in the mapping's order."""
    offsets = dict(stroke_offsets or {})
    unknown = set(offsets) - set(parameters)
    if unknown:
        raise ValueError(f"stroke_offsets: {sorted(unknown)[0]!r} has no cylinder; cylinders: {', '.join(parameters)}")
    return [Cylinder(name, prm, float(offsets.get(name, 0.0))) for name, prm in parameters.items()]
