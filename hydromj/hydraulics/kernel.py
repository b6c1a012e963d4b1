"""The compiled coupled loop: every cylinder of every rig and MuJoCo, stepped without Python.

:func:`run_steps` advances ``n`` physics steps: MuJoCo's position stage
(``mj_step1``, called by symbol name so the function caches on disk), each
cylinder's valve and chambers catching up over the step just ended
(``hydromj.hydraulics.servo``, RK4 with the midpoint stroke and mean velocity
held), the shared supply, the P loops' samples, the force into the actuator,
then MuJoCo's acceleration stage (``mj_step2``, joint damping as the trapezoid)
and the force probes: second order in the step (``docs/modelling.md``).
It stops before MuJoCo gets a force from a cylinder that is no longer physical
(:data:`FAULTS`). :class:`hydromj.hydraulics.cylinder.HydraulicCylinders` is
its Python face.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hydromj import mujoco_c
from hydromj.hydraulics import servo, supply
from hydromj.hydraulics.jit_cache import drop_stale_caches
from hydromj.sensors import encoder_reading

_mj_step1 = mujoco_c.mj_step1_symbol  # by symbol name: run_steps can be cached on disk
_mj_step2 = mujoco_c.mj_step2_symbol

DIVERGED_FORCE_N = 1e9
"""A cylinder force beyond this [N] means the integration has blown up (MuJoCo
itself silently resets the data on controls beyond 1e10)."""

OVERTRAVEL_M = 0.02
"""Default of how far past either end of its stroke [m] a rod may go before
:meth:`HydraulicCylinders.step` stops: the give of an end stop. Stiff stops
(``solreflimit`` 2 ms) hold a stalled rod within 0.5 mm; MuJoCo's default soft
joint limit lets it sink 9-16 mm; a model with no stop lets it run away."""

FAULTS = (
    "",
    "a state became non-finite (or |force| > 1e9 N)",
    "a chamber volume became non-positive",
    "the stroke left [0, L] by more than the end stop allows",
    "a force probe read a non-finite force (MuJoCo's state is no longer finite)",
)
"""Why :func:`run_steps` stopped, by its returned code (0: it did not; 4: after MuJoCo's step, naming the probe)."""


_encoder_reading = numba.njit(nogil=True, cache=True)(encoder_reading)  # the sensors' model, compiled for the loop


@numba.njit(nogil=True, cache=True)
def _fault(y: float, force: float, prm: np.ndarray, overtravel: float) -> int:
    """0 if the cylinder is physical after its step, else the :data:`FAULTS` code.

    A non-finite spool or pressure state makes the force non-finite within
    the same RK4 step (every stage's flows depend on them), so the force
    stands for the whole state.
    """
    if not abs(force) < DIVERGED_FORCE_N:  # also true for NaN
        return 1
    v1, v2 = servo.chamber_volumes(prm, y)
    if v1 <= 0.0 or v2 <= 0.0:
        return 2
    if not -overtravel <= y <= prm[servo.STROKE] + overtravel:
        return 3
    return 0


@numba.njit(nogil=True, cache=True)
def run_steps(
    model_ptr: int,
    data_ptr: int,
    actuator_length: np.ndarray,
    actuator_velocity: np.ndarray,
    actuator_force: np.ndarray,
    ctrl: np.ndarray,
    cylinder_id: np.ndarray,
    stroke_offset: np.ndarray,
    stroke_references: np.ndarray,
    encoder_offset: np.ndarray,
    encoder_resolution: float,
    states: np.ndarray,
    params: np.ndarray,
    dt: float,
    probe_id: np.ndarray,
    probe_coef: np.ndarray,
    out_stroke: np.ndarray,
    out_probe: np.ndarray,
    wiring: np.ndarray,
    held_command: np.ndarray,
    previous: np.ndarray,
    supply_pressure: np.ndarray,
    supply_setting: np.ndarray,
    supply_params: np.ndarray,
    clips: np.ndarray,
    friction_wiring: np.ndarray,
    friction_base: np.ndarray,
    dof_frictionloss: np.ndarray,
    tendon_frictionloss: np.ndarray,
    damped_dof: np.ndarray,
    dof_damping: np.ndarray,
    pressure_adr: np.ndarray,
    sensordata: np.ndarray,
    overtravel: float,
) -> tuple:
    """Advance ``n`` physics steps of every cylinder of every rig, and MuJoCo with them.

    Args:
      model_ptr: address of the MjModel (``._address``).
      data_ptr: address of the MjData.
      actuator_length: MjData's array (a view); so are the next three.
      actuator_velocity: MjData's.
      actuator_force: MjData's.
      ctrl: MjData's.
      cylinder_id: ``(B, N)`` actuator of each cylinder.
      stroke_offset: ``(B, N)`` actuator length at y = 0 [m].
      stroke_references: ``(n, B, N)`` P-loop references on the stroke [m].
      encoder_offset: ``(B, N)`` error of each position reading [m] (the P loop acts on the reading).
      encoder_resolution: quantisation of the readings [m] (0: exact).
      states: ``(B, N, 4)`` valve and chamber states, updated in place.
      params: ``(B, N, P)`` packed parameter rows.
      dt: step [s].
      probe_id: ``(B, M, T)`` actuators of the force probes' terms (see :class:`ForceProbe`).
      probe_coef: ``(B, M, T)`` their coefficients.
      out_stroke: ``(n, B, N)`` written with y at the start of each step [m].
      out_probe: ``(n, B, M)`` written with each probe after each step's
        acceleration stage (the force at the start of the step) [N].
      wiring: ``(B, N, 5)`` int: [model (0: the paper's RK4 step, 1: the
        extended model), chamber sub-steps, physics steps per control sample
        (0: a continuous P loop), steps since the last sample (updated), 1 when
        the fluid has a step to catch up with (0 after a reset; updated)].
      held_command: ``(B, N)`` the valve command sampled at the last sample [V] (a continuous P loop's:
        at the start of the last step; the fluid gets it at each step's midpoint; updated).
      previous: ``(B, N, 2)`` the stroke [m] and stroke reference [m] at the start of the
        last step (updated).
      supply_pressure: ``(B,)`` each rig's supply pressure [Pa] (updated when finite).
      supply_setting: ``(B,)`` each rig's pump setting [Pa]; supply_params: the
        packed ``supply.SUPPLY_FIELDS`` row (``pump_flow`` inf: ideal supply).
      clips: ``(B,)`` chamber-pressure clips at the cavitation floor (incremented).
      friction_wiring: ``(F, 4)`` int [rig, cylinder, 0 dof / 1 tendon, index] of
        each cylinder with seal friction; friction_base ``(F, 2)``: [the element's
        own friction loss, |gear|]; dof_frictionloss, tendon_frictionloss: MjModel's arrays.
      damped_dof: ``(D,)`` the degrees of freedom with damping that MuJoCo integrates implicitly
        (Euler with ``eulerdamp``, implicit, implicitfast); dof_damping: MjModel's array (each of
        those entries halved during ``mj_step2`` and restored).
      pressure_adr: ``(B, N, 2)`` sensordata address of each chamber's pressure
        sensor (-1: none); sensordata: MjData's array.
      overtravel: how far past [0, L] a stroke may go [m] (the end stops' give).

    Returns:
      ``(-1, -1, -1, 0)``, or ``(step, rig, cylinder, code)`` of the first
      cylinder that is no longer physical (:data:`FAULTS`), before its force
      reaches MuJoCo, or ``(step, rig, probe, 4)`` of the first probe that read
      a non-finite force after MuJoCo's step. The states of the other
      cylinders in that step are then undefined (they were stepped together).
    """
    n_steps, n_rigs, n_cyl = stroke_references.shape
    n_probes, n_terms = probe_id.shape[1], probe_id.shape[2]
    ideal_supply = not supply_params[supply.QMAX] < math.inf
    # The paper's cylinders (model 0) are stepped together (servo.rk4_ram_steps: SIMD over cylinders),
    # the others one at a time.
    n_paper = 0
    for b in range(n_rigs):
        for c in range(n_cyl):
            n_paper += wiring[b, c, 0] == 0
    paper_rig = np.empty(n_paper, dtype=np.int64)
    paper_cylinder = np.empty(n_paper, dtype=np.int64)
    slot = np.full((n_rigs, n_cyl), -1, dtype=np.int64)
    j = 0
    for b in range(n_rigs):
        for c in range(n_cyl):
            if wiring[b, c, 0] == 0:
                paper_rig[j], paper_cylinder[j], slot[b, c] = b, c, j
                j += 1
    constants = servo.ram_constants(params, paper_rig, paper_cylinder)
    rows = servo.packed_rows(params, paper_rig, paper_cylinder)
    x = np.empty((servo.N_STATE, n_paper))
    for j in range(n_paper):
        for i in range(servo.N_STATE):
            x[i, j] = states[paper_rig[j], paper_cylinder[j], i]
    y_held = np.empty(n_paper)
    v_held = np.empty(n_paper)
    u_held = np.empty(n_paper)
    work = np.empty((21, n_paper))
    for k in range(n_steps):
        # Seal friction at the level of the Stribeck curve for the last velocity:
        # MuJoCo's friction-loss constraint then applies it (stable at any step).
        for i in range(friction_wiring.shape[0]):
            b, c, kind, index = (
                friction_wiring[i, 0],
                friction_wiring[i, 1],
                friction_wiring[i, 2],
                friction_wiring[i, 3],
            )
            level = friction_base[i, 0] + friction_base[i, 1] * servo.friction_level(
                actuator_velocity[cylinder_id[b, c]], params[b, c]
            )
            if kind == 0:
                dof_frictionloss[index] = level
            else:
                tendon_frictionloss[index] = level
        _mj_step1(model_ptr, data_ptr)
        # The fluid catches up with MuJoCo over the step that just ended, [t - dt, t]: the stroke moved
        # from its value then to its value now (the chambers see the midpoint and the mean velocity), the
        # valve got the command held over that step. Then every controller samples (or holds) its command
        # for the step ahead. The extended model steps here, one cylinder at a time.
        for b in range(n_rigs):
            ps = supply_pressure[b]
            demand = 0.0
            for c in range(n_cyl):
                prm = params[b, c]
                a = cylinder_id[b, c]
                y = actuator_length[a] - stroke_offset[b, c]
                out_stroke[k, b, c] = y
                if wiring[b, c, 4]:  # a step is pending: [t - dt, t]
                    y_then = previous[b, c, 0]
                    y_mid = 0.5 * (y_then + y)
                    v_mean = (y - y_then) / dt
                    u = held_command[b, c]  # a sampled P loop: what it held over the step
                    if wiring[b, c, 2] == 0:  # a continuous P loop: its command at the step's midpoint
                        measured = _encoder_reading(y_mid, encoder_offset[b, c], encoder_resolution)
                        reference = 0.5 * (previous[b, c, 1] + stroke_references[k, b, c])
                        u = servo.quantise(servo.servo_command(reference, measured, prm), prm[servo.DAC])
                    j = slot[b, c]
                    if j >= 0:
                        y_held[j], v_held[j], u_held[j] = y_mid, v_mean, u
                    else:
                        clipped, drawn = servo.rk4_full_step(
                            states[b, c],
                            y_mid,
                            v_mean,
                            u,
                            prm,
                            dt,
                            prm[servo.PS] if ideal_supply else ps,
                            wiring[b, c, 1],
                        )
                        clips[b] += clipped
                        demand += drawn
                # The controller samples y now (a continuous one every step: its command at this instant).
                if wiring[b, c, 3] == 0:
                    measured = _encoder_reading(y, encoder_offset[b, c], encoder_resolution)
                    held_command[b, c] = servo.quantise(
                        servo.servo_command(stroke_references[k, b, c], measured, prm), prm[servo.DAC]
                    )
                if wiring[b, c, 2] > 0:
                    wiring[b, c, 3] += 1
                    if wiring[b, c, 3] >= wiring[b, c, 2]:
                        wiring[b, c, 3] = 0
                previous[b, c, 0] = y
                previous[b, c, 1] = stroke_references[k, b, c]
            if not ideal_supply and wiring[b, 0, 4]:
                supply_pressure[b] = supply.advance(ps, demand, supply_setting[b], supply_params, dt)
        if n_paper and wiring[paper_rig[0], paper_cylinder[0], 4]:  # pending for all together (reset clears all)
            servo.rk4_ram_steps(constants, rows, x, y_held, v_held, u_held, dt, work)
            for j in range(n_paper):
                for i in range(servo.N_STATE):
                    states[paper_rig[j], paper_cylinder[j], i] = x[i, j]
        for b in range(n_rigs):
            for c in range(n_cyl):
                wiring[b, c, 4] = 1
        # The end-of-step forces go to MuJoCo, unless a cylinder is no longer physical.
        for b in range(n_rigs):
            for c in range(n_cyl):
                prm = params[b, c]
                f = servo.piston_force(states[b, c], prm)
                code = _fault(out_stroke[k, b, c], f, prm, overtravel)
                if code:
                    return k, b, c, code
                ctrl[cylinder_id[b, c]] = f
        # Joint damping by the trapezoidal rule: mj_step1 applied -D v at the start-of-step velocity;
        # MuJoCo's implicit Euler then takes h D / 2, not h D, into its mass matrix, so the step's
        # damping force is -D (v_start + v_end) / 2 (second order; the full D is back before anyone reads it).
        for i in range(damped_dof.shape[0]):
            dof_damping[damped_dof[i]] = 0.5 * dof_damping[damped_dof[i]]
        _mj_step2(model_ptr, data_ptr)
        for i in range(damped_dof.shape[0]):
            dof_damping[damped_dof[i]] = 2.0 * dof_damping[damped_dof[i]]
        for b in range(n_rigs):
            for m in range(n_probes):
                total = 0.0
                for t in range(n_terms):
                    total += probe_coef[b, m, t] * actuator_force[probe_id[b, m, t]]
                out_probe[k, b, m] = total
                if not math.isfinite(total):
                    return k, b, m, 4
            for c in range(n_cyl):  # MuJoCo zeroes user sensors in mj_step2: write after it
                for j in range(2):
                    if pressure_adr[b, c, j] >= 0:
                        sensordata[pressure_adr[b, c, j]] = states[b, c, j]
    return -1, -1, -1, 0


# numba keys run_steps' cache to this file alone; it compiles in the valve, supply and sensor models and
# MuJoCo's bindings from other modules, so an edit there must drop it (and any other function it reaches
# that is made of more than its own module): jit_cache finds those modules by walking the compiled code.
drop_stale_caches(run_steps)
