"""B rigs x N rams stepped together: MuJoCo rigid bodies + hydraulic rams.

One physics step, for every ram of every rig:

1. read the piston position y and velocity v from MuJoCo;
2. advance the spool and chamber states over the step by RK4 with y, v and the
   P-control command u = K_p (y_ref - y) held (``hydraulics.servo``)
   (saturated at the amplifier's +/- max_command);
3. write the end-of-step cylinder force A_1 P_1 - A_2 P_2 into the ram's motor;
4. ``mj_step``: MuJoCo integrates the rams and the object spring, and samples the
   load cell at the start of the step.

The whole loop over a control period runs in one numba function (no Python per
step, no Python per ram); B = 1 is the same code path.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numba
import numpy as np

from hydromj import mujoco_c
from hydromj.hydraulics import servo
from hydromj.hydraulics.parameters import RamParameters, pack
from hydromj.rig import RigLayout, build_batched_model, load_rig_spec
from hydromj.sensors import encoder_reading

_mj_step = mujoco_c.mj_step


# A cylinder force beyond this [N] means the integration has blown up (MuJoCo
# itself rejects controls beyond 1e10).
DIVERGED_FORCE_N = 1e9


class SimulationDiverged(RuntimeError):
    """A state became non-finite (or blew up past any physical value)."""


@numba.njit(nogil=True, cache=False)
def _run_steps(
    model_ptr: int,
    data_ptr: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    ctrl: np.ndarray,
    sensordata: np.ndarray,
    qpos_adr: np.ndarray,
    dof_adr: np.ndarray,
    cylinder_id: np.ndarray,
    load_cell_adr: np.ndarray,
    stroke_references: np.ndarray,
    encoder_offset: np.ndarray,
    encoder_resolution: float,
    states: np.ndarray,
    params: np.ndarray,
    dt: float,
    out_force: np.ndarray,
    out_stroke: np.ndarray,
) -> tuple:
    # Returns (-1, -1), or (step, rig) of the first non-finite or absurd
    # cylinder force, before it reaches MuJoCo (which would reset and go on).
    n_steps, n_rigs, n_rams = stroke_references.shape
    for k in range(n_steps):
        for b in range(n_rigs):
            for r in range(n_rams):
                prm = params[b, r]
                y = qpos[qpos_adr[b, r]]
                out_stroke[k, b, r] = y
                measured = encoder_reading(y, encoder_offset[b, r], encoder_resolution)
                u = servo.servo_command(stroke_references[k, b, r], measured, prm)
                servo.rk4_ram_step(states[b, r], y, qvel[dof_adr[b, r]], u, prm, dt)
                f = servo.piston_force(states[b, r], prm)
                if not abs(f) < DIVERGED_FORCE_N:  # also true for NaN
                    return k, b
                ctrl[cylinder_id[b, r]] = f
        _mj_step(model_ptr, data_ptr)
        for b in range(n_rigs):
            out_force[k, b] = sensordata[load_cell_adr[b]]
    return -1, -1


class RigSimulator:
    """B independent rigs of N rams in one MjModel, with their hydraulics.

    Args:
      n_rigs: B.
      ram_parameters: one :class:`RamParameters` per ram (shared by all rigs).
      object_stiffness: k [N/m] (the compression bank if the banks differ).
      object_free_length: l [m].
      timestep: physics step [s].
      object_tension_stiffness: [N/m] of the tension bank (default: the same).
      xml_path: MJCF of one rig (default ``rig.xml``).
      rig_spec: one-rig spec to build from instead of ``rig.xml`` (e.g. another
        mounting); the object and stroke settings above are applied to a copy.
    """

    def __init__(
        self,
        n_rigs: int,
        ram_parameters: list[RamParameters],
        *,
        object_stiffness: float,
        object_free_length: float,
        timestep: float,
        object_tension_stiffness: float | None = None,
        xml_path: Path | None = None,
        rig_spec: mujoco.MjSpec | None = None,
    ) -> None:
        spec = load_rig_spec(
            object_stiffness=object_stiffness,
            object_free_length=object_free_length,
            object_tension_stiffness=object_tension_stiffness,
            ram_parameters=ram_parameters,
            xml_path=xml_path,
            spec=rig_spec,
        )
        spec.option.timestep = timestep
        self.model = build_batched_model(spec, n_rigs)
        self.data = mujoco.MjData(self.model)
        self.layout = RigLayout.resolve(self.model, n_rigs)
        self.ram_parameters = list(ram_parameters)
        self.params = pack(ram_parameters, n_rigs)
        self.states = np.zeros((n_rigs, self.layout.n_rams, servo.N_STATE))
        self.timestep = timestep
        self.time = 0.0
        self._warnings: np.ndarray | None = None  # set by reset()
        self._no_offset = np.zeros((n_rigs, self.layout.n_rams))

    @property
    def n_rigs(self) -> int:
        """Number of rigs B."""
        return self.layout.n_rigs

    @property
    def n_rams(self) -> int:
        """Rams per rig N."""
        return self.layout.n_rams

    def reset(self, positions: np.ndarray) -> None:
        """Put every rig at rest at absolute rod-end ``positions`` [m], ``(N,)`` or ``(B, N)``.

        The spool is closed and each ram's chambers are at static balance with
        the object force at that configuration, with P_1 + P_2 = P_s + P_r.
        """
        lay = self.layout
        mujoco.mj_resetData(self.model, self.data)
        y = lay.to_stroke(np.broadcast_to(positions, (lay.n_rigs, lay.n_rams)))
        self.data.qpos[lay.qpos_adr] = y
        mujoco.mj_forward(self.model, self.data)
        # Generalised force of the object on each ram joint (motors are at 0).
        load = self.data.qfrc_actuator[lay.dof_adr]
        a1 = self.params[..., servo.A1]
        a2 = self.params[..., servo.A2]
        total = self.params[..., servo.PS] + self.params[..., servo.PR]
        # A1 P1 - A2 P2 = -load, P1 + P2 = total.
        p1 = (a2 * total - load) / (a1 + a2)
        self.states[..., servo.P1] = p1
        self.states[..., servo.P2] = total - p1
        self.states[..., servo.XV] = 0.0
        self.states[..., servo.VV] = 0.0
        self.data.ctrl[lay.cylinder_id] = a1 * p1 - a2 * (total - p1)
        self.time = 0.0
        self._warnings = self.data.warning.number.copy()

    def step(
        self,
        stroke_references: np.ndarray,
        *,
        encoder_offset: np.ndarray | None = None,
        encoder_resolution: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance ``n`` physics steps.

        Args:
          stroke_references: ``(n, B, N)`` position references in each ram's own
            stroke coordinate [m], one per physics step.
          encoder_offset: ``(B, N)`` error of each position reading [m] that the
            P loops act on (default none); see ``hydromj.sensors``.
          encoder_resolution: quantisation of the readings [m] (0: exact).

        Returns:
          ``(force, stroke)``: load-cell force [N] ``(n, B)`` and ram stroke
          positions [m] ``(n, B, N)``, both sampled at the start of each step.

        Raises:
          SimulationDiverged: a state became non-finite (names time and rig).
        """
        if self._warnings is None:
            raise RuntimeError("RigSimulator.step() before reset()")
        n = stroke_references.shape[0]
        force = np.empty((n, self.n_rigs))
        stroke = np.empty((n, self.n_rigs, self.n_rams))
        lay = self.layout
        bad_step, bad_rig = _run_steps(
            self.model._address,
            self.data._address,
            self.data.qpos,
            self.data.qvel,
            self.data.ctrl,
            self.data.sensordata,
            lay.qpos_adr,
            lay.dof_adr,
            lay.cylinder_id,
            lay.load_cell_adr,
            np.ascontiguousarray(stroke_references, dtype=np.float64),
            self._no_offset if encoder_offset is None else np.ascontiguousarray(np.broadcast_to(encoder_offset, self._no_offset.shape)),
            float(encoder_resolution),
            self.states,
            self.params,
            self.timestep,
            force,
            stroke,
        )
        t0 = self.time
        if bad_step >= 0:
            self.time += bad_step * self.timestep
            raise SimulationDiverged(
                f"state became non-finite (or |cylinder force| > {DIVERGED_FORCE_N:g} N) at t={self.time:.3f} s in rig {bad_rig}"
            )
        self.time += n * self.timestep
        self._check_finite(force, t0)
        return force, stroke

    def _check_finite(self, force: np.ndarray, t0: float) -> None:
        finite = np.isfinite(force)
        warned = self.data.warning.number != self._warnings
        if finite.all() and not warned.any():
            return
        if not finite.all():
            k, b = np.argwhere(~finite)[0]
            raise SimulationDiverged(f"state became non-finite at t={t0 + k * self.timestep:.3f} s in rig {b}")
        names = ", ".join(mujoco.mjtWarning(i).name for i in np.flatnonzero(warned))
        raise SimulationDiverged(f"MuJoCo warned {names} between t={t0:.3f} and {self.time:.3f} s")
