"""hydromj's hydraulic cylinder against an independent implementation: Exudyn's ``HydraulicActuatorSimple``.

The same cylinder (Table 1: areas, stroke, line volumes, bulk modulus, supply
and return pressure), mass and spring in both simulators:

* **hydromj**: a slide joint carrying the mass, the spring as the joint's
  stiffness, one actuator made a plain force input (``make_force_actuators``)
  and driven by ``HydraulicCylinders``: each physics step the P loop and the
  spool and chambers advance by RK4 with the stroke and velocity held, the
  end-of-step force goes into the control, and MuJoCo's semi-implicit Euler
  moves the mass (``docs/modelling.md``).
* **Exudyn**: a point mass on a coordinate spring to ground, pushed by a
  ``HydraulicActuatorSimple`` between ground and the mass. Exudyn integrates
  the two chamber pressures as ODE coordinates together with the mass, here by
  its explicit RK4 at a small fixed step (:data:`EXUDYN_STEP`). It has no spool
  or controller: its two valve openings follow **hydromj's recorded spool
  position**, so what is compared is the chambers, the orifices and the mass
  under the same valve motion.

Exudyn's orifice law is ``Q = A_v Q_n sqrt(dp)`` with ``A_v`` a relative opening
in [-1, 1] and ``Q_n`` [m^3/(s sqrt(Pa))] a flow coefficient; hydromj's is
``Q = c x_v sqrt(dp)`` with ``c = C_v w sqrt(2 / rho)`` [m^2/(s sqrt(Pa))] per
metre of spool travel. With ``Q_n = c x_s`` for a scale ``x_s`` [m] the openings
are ``A_v0 = x_v / x_s`` (cap side: > 0 connects it to supply) and
``A_v1 = -x_v / x_s`` (rod side: to tank while the cap side is on supply), which is
hydromj's four-edge critically centred valve exactly. Exudyn holds an opening
constant over each of its steps and hands its pre-step function the *end* time
t of the step; the opening it is given is the spool at the step's midpoint
t - dt/2, a cubic Hermite interpolation of hydromj's recorded spool position and
velocity (both are states of hydromj's step, so the interpolant is C1).

Exudyn's solver is its explicit RK4 (``DynamicSolverType.RK44``) at a fixed step,
rather than its implicit generalised-alpha: fourth order, no numerical damping
(generalised-alpha with a spectral radius below 1 damps the ~94 Hz oil-column
ringing that the comparison is about), no Newton tolerance, and fixed steps that
divide hydromj's so both are sampled at the same instants. The oil column and
the orifices near their full opening are far below RK4's stability bound at
25 us (omega dt = 0.015 for the oil column).

Usage::

    python scripts/peer_exudyn.py            # the table of docs/modelling.md, "Choosing the physics step"

``tests/test_peer_exudyn.py`` imports the builders and comparisons from here.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Sequence

import exudyn
import mujoco
import numpy as np
from exudyn import itemInterface as exi

from hydromj.hydraulics import servo
from hydromj.hydraulics.cylinder import Cylinder, HydraulicCylinders, make_force_actuators
from hydromj.hydraulics.parameters import CylinderParameters

EXUDYN_STEP = 2.5e-5
"""Exudyn's fixed RK4 step [s]: it divides every hydromj step compared (1, 0.5, 0.25, 0.125 ms)
so both are sampled at the same instants, and it is small enough that halving it moves Exudyn's
pressures by < 1e-6 of the supply pressure (:func:`exudyn_self_error`)."""

ACTUATOR = "cylinder"
EXUDYN_OFFSET_LENGTH = 0.5
"""Exudyn's actuator length at zero stroke [m] (the distance between its two markers there; any
positive value: only the stroke, length minus this offset, enters its chambers)."""


@dataclasses.dataclass(frozen=True)
class Rig:
    """A mass on a spring to ground, pushed along x by one hydraulic cylinder.

    Attributes:
      parameters: the cylinder, valve, oil and P loop (Table 1 by default).
      mass: the moving mass [kg] (Table 1: 10 kg).
      stiffness: the spring to ground [N/m].
      spring_free_stroke: stroke [m] at which the spring is relaxed; below the start
        stroke it pushes the rod back, a static load the cylinder holds.
      damping: viscous damping of the mass [N s/m] (Table 1: 350 N s/m). A joint damping in
        MuJoCo, a coordinate damper in Exudyn. Without it the P loop is unstable at null: a
        critically centred valve has no flow-pressure gain there, so the oil column has no
        damping at all and any position loop (K_v = K_p k_v c sqrt(dp) / A_1 ~ 10 1/s) makes it
        ring up (K_v < 2 zeta omega is the classic bound; b = 350 gives 2 zeta omega = b / m = 35 1/s).
      start_stroke: stroke at rest at t = 0 [m], chambers at static balance.
      implicit_damping: MuJoCo applies the joint damping implicitly (its Euler integrator's
        default, ``eulerdamp`` enabled) or explicitly (``eulerdamp="disable"``).
    """

    parameters: CylinderParameters = CylinderParameters()
    mass: float = 10.0
    stiffness: float = 1.0e4
    spring_free_stroke: float = 0.2
    damping: float = 350.0
    start_stroke: float = 0.3
    implicit_damping: bool = True

    def static_load(self) -> float:
        """Force the cylinder holds at the start [N] (the spring's push on the rod, as an extension force)."""
        return self.stiffness * (self.start_stroke - self.spring_free_stroke)


@dataclasses.dataclass(frozen=True)
class Case:
    """One run of the rig.

    Attributes:
      name: what it is called in tables and test ids.
      duration: simulated time [s].
      reference: the P loop's stroke reference as a change from the start stroke [m], a
        function of time [s] (vectorised).
      initial_velocity: the mass's velocity at t = 0 [m/s] (the chambers start balanced regardless).
      valve_closed: the controller holds the spool at null (its reference follows the
        reading, so the command is exactly 0): a pure oil column against the mass.
    """

    name: str
    duration: float
    reference: Callable[[np.ndarray], np.ndarray]
    initial_velocity: float = 0.0
    valve_closed: bool = False


@dataclasses.dataclass(frozen=True)
class Trace:
    """Samples at ``t_k = k dt``, k = 0..n (k = 0: the initial state).

    Attributes:
      t: times [s].
      p1, p2: cap- and rod-side chamber pressures [Pa].
      y: stroke [m]; v: its velocity [m/s].
      xv, vv: spool position [m] and velocity [m/s] (hydromj only; zeros for Exudyn).
    """

    t: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    y: np.ndarray
    v: np.ndarray
    xv: np.ndarray
    vv: np.ndarray

    @property
    def timestep(self) -> float:
        """The sampling step [s]."""
        return float(self.t[1] - self.t[0])


def mjcf(rig: Rig, timestep: float) -> str:
    """The hydromj side in MJCF: a slide joint with the mass and the spring, one actuator.

    The actuator is written as a position servo (anything would do): :func:`build_hydromj`
    turns it into a plain force input with ``make_force_actuators``, as a user does with a
    model of their own. No joint limits (the runs stay well inside the stroke), no gravity.
    """
    return f"""
<mujoco model="peer_cylinder">
  <option timestep="{timestep!r}" integrator="Euler" gravity="0 0 0">
    <flag contact="disable" eulerdamp="{"enable" if rig.implicit_damping else "disable"}"/></option>
  <worldbody>
    <body name="rod">
      <joint name="stroke" type="slide" axis="1 0 0" stiffness="{rig.stiffness!r}"
             springref="{rig.spring_free_stroke!r}" damping="{rig.damping!r}"/>
      <inertial pos="0 0 0" mass="{rig.mass!r}" diaginertia="0.01 0.01 0.01"/>
    </body>
  </worldbody>
  <actuator><position name="{ACTUATOR}" joint="stroke" kp="1000"/></actuator>
</mujoco>"""


def build_hydromj(rig: Rig, timestep: float) -> tuple[mujoco.MjModel, mujoco.MjData, HydraulicCylinders]:
    """The compiled model, its data at rest at ``rig.start_stroke`` and the balanced cylinder.

    The slide joint's position is the stroke itself (stroke offset 0).
    """
    spec = mujoco.MjSpec.from_string(mjcf(rig, timestep))
    make_force_actuators(spec, [ACTUATOR])
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[0] = rig.start_stroke
    cylinders = HydraulicCylinders(model, [Cylinder(ACTUATOR, rig.parameters)])
    cylinders.reset(data)
    return model, data, cylinders


def run_hydromj(rig: Rig, case: Case, timestep: float) -> Trace:
    """Run ``case`` in hydromj at ``timestep`` [s], one physics step at a time, recording every step.

    Within step k MuJoCo goes from t_k to t_k+1 while the fluid catches up with it from t_k-1
    to t_k (``docs/modelling.md``): after the step the cylinder's states (pressures, spool)
    belong to t_k and MuJoCo's position to t_k+1. Sample k pairs the states after step k with
    the position before it (and MuJoCo's velocity after it, which stands for t_k + dt / 2).
    """
    model, data, cylinders = build_hydromj(rig, timestep)
    data.qvel[0] = case.initial_velocity
    n = int(round(case.duration / timestep)) + 1
    t = np.arange(n) * timestep
    references = rig.start_stroke + np.asarray(case.reference(t), dtype=np.float64) * np.ones(n)
    out = np.empty((n, 6))
    reference = np.empty((1, 1, 1))
    for k in range(n):
        y = float(data.qpos[0])
        # valve_closed: the reading is the stroke itself (exact encoder), so u = K_p (y - y) = 0.
        reference[0, 0, 0] = y if case.valve_closed else references[k]
        cylinders.step(data, reference)
        state = cylinders.states[0, 0]
        out[k] = (state[servo.P1], state[servo.P2], y, data.qvel[0], state[servo.XV], state[servo.VV])
    return Trace(t, *out.T)


def flow_coefficient(parameters: CylinderParameters) -> float:
    """hydromj's orifice flow per metre of spool travel per sqrt(Pa) [m^2/(s sqrt(Pa))].

    Read off hydromj's own valve (``servo.orifice_flows``): the flow into the cap chamber
    at a unit spool opening across a 1 Pa drop from supply.
    """
    packed = parameters.packed()
    return servo.orifice_flows(parameters.supply_pressure - 1.0, parameters.return_pressure, 1.0, packed)[0]


def spool_scale(parameters: CylinderParameters) -> float:
    """Spool travel [m] that Exudyn's opening 1 stands for: 1.2 x the rated opening k_v u_max.

    The second-order spool overshoots a saturated command by 16 % at zeta = 0.5, so the
    relative openings handed to Exudyn stay within its documented [-1, 1].
    """
    return 1.2 * parameters.spool_gain * parameters.max_command


def hermite(t: np.ndarray, knots: np.ndarray, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Cubic Hermite interpolant of samples ``x`` with slopes ``dx`` at uniform ``knots``, at times ``t``."""
    h = knots[1] - knots[0]
    i = np.clip(np.floor((t - knots[0]) / h).astype(np.int64), 0, len(knots) - 2)
    s = (t - knots[i]) / h
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * x[i]
        + (s3 - 2 * s2 + s) * h * dx[i]
        + (-2 * s3 + 3 * s2) * x[i + 1]
        + (s3 - s2) * h * dx[i + 1]
    )


def build_exudyn(
    rig: Rig, pressures: tuple[float, float], initial_velocity: float = 0.0
) -> tuple[exudyn.SystemContainer, exudyn.MainSystem, int, int, int]:
    """The rig in Exudyn: a point mass on a coordinate spring-damper to ground, pushed by a
    ``HydraulicActuatorSimple`` between ground and the mass, its valve openings closed.

    Args:
      rig: the rig (cylinder, mass, spring, damping, start stroke).
      pressures: the chambers' initial (P1, P2) [Pa].
      initial_velocity: the mass's velocity at t = 0 [m/s].

    Returns:
      ``(system, mbs, node, chambers, actuator)``: keep ``system`` alive while ``mbs`` is used; ``node`` is the
      mass's node, ``chambers`` the pressures' ODE node, ``actuator`` the actuator object (its
      ``valveOpening0/1`` set the openings).
    """
    prm = rig.parameters
    system = exudyn.SystemContainer()
    mbs = system.AddSystem()
    ground = mbs.AddObject(exi.ObjectGround())
    barrel = mbs.AddMarker(exi.MarkerBodyPosition(bodyNumber=ground, localPosition=[-EXUDYN_OFFSET_LENGTH, 0.0, 0.0]))
    node = mbs.AddNode(
        exi.NodePoint(
            referenceCoordinates=[0.0, 0.0, 0.0],
            initialCoordinates=[rig.start_stroke, 0.0, 0.0],
            initialVelocities=[initial_velocity, 0.0, 0.0],
        )
    )
    mbs.AddObject(exi.MassPoint(mass=rig.mass, nodeNumber=node))
    rod = mbs.AddMarker(exi.MarkerNodePosition(nodeNumber=node))
    fixed = mbs.AddNode(exi.NodePointGround())
    mbs.AddObject(
        exi.CoordinateSpringDamper(
            markerNumbers=[
                mbs.AddMarker(exi.MarkerNodeCoordinate(nodeNumber=fixed, coordinate=0)),
                mbs.AddMarker(exi.MarkerNodeCoordinate(nodeNumber=node, coordinate=0)),
            ],
            stiffness=rig.stiffness,
            damping=rig.damping,
            offset=rig.spring_free_stroke,
        )
    )
    chambers = mbs.AddNode(
        exi.NodeGenericODE1(
            referenceCoordinates=[0.0, 0.0],
            initialCoordinates=[float(pressures[0]), float(pressures[1])],
            numberOfODE1Coordinates=2,
        )
    )
    actuator = mbs.AddObject(
        exi.HydraulicActuatorSimple(
            markerNumbers=[barrel, rod],
            nodeNumbers=[chambers],
            offsetLength=EXUDYN_OFFSET_LENGTH,
            strokeLength=prm.stroke,
            chamberCrossSection0=prm.piston_area,
            chamberCrossSection1=prm.annulus_area,
            hoseVolume0=prm.line_volume,
            hoseVolume1=prm.line_volume,
            valveOpening0=0.0,
            valveOpening1=0.0,
            oilBulkModulus=prm.bulk_modulus,
            cylinderBulkModulus=0.0,
            hoseBulkModulus=0.0,  # 0: rigid walls
            nominalFlow=flow_coefficient(prm) * spool_scale(prm),
            systemPressure=prm.supply_pressure,
            tankPressure=prm.return_pressure,
            useChamberVolumeChange=True,  # V = A y + V-bar, as hydromj's chambers
            visualization=exi.VHydraulicActuatorSimple(show=False),
        )
    )
    return system, mbs, node, chambers, actuator


def solve_rk4(mbs: exudyn.MainSystem, duration: float, step: float) -> None:
    """Assemble ``mbs`` and integrate it to ``duration`` [s] by Exudyn's explicit RK4 at a fixed ``step`` [s],
    its sensors storing every step."""
    mbs.Assemble()
    settings = exudyn.SimulationSettings()
    settings.timeIntegration.numberOfSteps = int(round(duration / step))
    settings.timeIntegration.endTime = duration
    settings.timeIntegration.verboseMode = 0
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = step
    settings.timeIntegration.explicit.computeEndOfStepAccelerations = False
    mbs.SolveDynamic(settings, solverType=exudyn.DynamicSolverType.RK44)


def run_exudyn(rig: Rig, driver: Trace, case: Case, step: float = EXUDYN_STEP) -> Trace:
    """The same rig in Exudyn, its valve openings following ``driver``'s spool, sampled at ``driver.t``.

    Args:
      rig: the rig (cylinder, mass, spring, damping, start).
      driver: hydromj's trace of the same case: its spool position and velocity set the
        openings, its first sample the initial pressures.
      case: the case (initial velocity, duration).
      step: Exudyn's RK4 step [s]; must divide ``driver``'s step.
    """
    prm = rig.parameters
    ratio = driver.timestep / step
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(f"step={step!r}: must divide the driver's step {driver.timestep!r}")
    scale = spool_scale(prm)
    system, mbs, node, chambers, actuator = build_exudyn(
        rig, (float(driver.p1[0]), float(driver.p2[0])), case.initial_velocity
    )

    def pre_step(mbs: exudyn.MainSystem, t: float) -> bool:  # t: the END of the step about to be taken
        opening = float(hermite(np.array([t - 0.5 * step]), driver.t, driver.xv, driver.vv)[0]) / scale
        mbs.SetObjectParameter(actuator, "valveOpening0", opening)
        mbs.SetObjectParameter(actuator, "valveOpening1", -opening)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    pressure_sensor = mbs.AddSensor(
        exi.SensorNode(
            nodeNumber=chambers, storeInternal=True, outputVariableType=exudyn.OutputVariableType.Coordinates
        )
    )
    position_sensor = mbs.AddSensor(
        exi.SensorNode(nodeNumber=node, storeInternal=True, outputVariableType=exudyn.OutputVariableType.Position)
    )
    velocity_sensor = mbs.AddSensor(
        exi.SensorNode(nodeNumber=node, storeInternal=True, outputVariableType=exudyn.OutputVariableType.Velocity)
    )
    solve_rk4(mbs, float(driver.t[-1]), step)

    index = np.rint(driver.t / step).astype(np.int64)
    pressures = mbs.GetSensorStoredData(pressure_sensor)[index]
    if not np.allclose(pressures[:, 0], driver.t, rtol=0.0, atol=1e-3 * step):
        raise RuntimeError("Exudyn's sensor samples are not at the driver's instants")
    position = mbs.GetSensorStoredData(position_sensor)[index, 1]
    velocity = mbs.GetSensorStoredData(velocity_sensor)[index, 1]
    zeros = np.zeros_like(driver.t)
    return Trace(driver.t.copy(), pressures[:, 1], pressures[:, 2], position, velocity, zeros, zeros)


# ------------------------------------------------------------------ the oil column
def oil_stiffness(parameters: CylinderParameters, stroke: float) -> float:
    """The two chambers' oil as a spring on the piston [N/m]: beta (A1^2 / V1 + A2^2 / V2) at ``stroke`` [m]."""
    p = parameters
    v1, v2 = servo.chamber_volumes(p.packed(), stroke)  # hydromj's volume law
    return p.bulk_modulus * (p.piston_area**2 / v1 + p.annulus_area**2 / v2)


def oil_column_frequency(rig: Rig) -> float:
    """Frequency [Hz] of the mass on the oil column and the spring, valve closed, viscous damping included.

    The damped natural frequency of m y'' + b y' + (k_oil + k) y = 0 at the start stroke (b: ``rig.damping``).
    """
    stiffness = oil_stiffness(rig.parameters, rig.start_stroke) + rig.stiffness
    omega2 = stiffness / rig.mass - (rig.damping / (2.0 * rig.mass)) ** 2
    return math.sqrt(omega2) / (2.0 * math.pi)


def scheme_frequency(rig: Rig, timestep: float) -> float:
    """Frequency [Hz] of the same oil column in hydromj's step at ``timestep`` [s], valve closed.

    Linearised about rest, one step maps (F, v, y) (F the cylinder force) as: the chambers
    advance with the mean velocity of the step before, v, F' = F - dt k_oil v (RK4 is exact
    for a constant rate); MuJoCo's semi-implicit Euler then takes m (v' - v) = dt (F' - k y -
    b v*), with v* = (v + v') / 2 when MuJoCo applies the joint damping implicitly (its Euler
    default, which hydromj's step makes the trapezoid), v* = v otherwise, and y' = y + dt v'.
    The frequency is the argument of the map's complex eigenvalues / dt. Without damping this
    is the leapfrog's (2 / dt) asin(omega dt / 2): faster than omega.
    """
    k_oil, k, m, d, h = oil_stiffness(rig.parameters, rig.start_stroke), rig.stiffness, rig.mass, rig.damping, timestep
    chambers = np.array([[1.0, -h * k_oil, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    if rig.implicit_damping:  # (m + h d / 2) v' = (m - h d / 2) v + h (F' - k y)
        e = m + 0.5 * h * d
        velocity = np.array([[1.0, 0.0, 0.0], [h / e, (m - 0.5 * h * d) / e, -h * k / e], [0.0, 0.0, 1.0]])
    else:  # m v' = m v + h (F' - k y - d v)
        velocity = np.array([[1.0, 0.0, 0.0], [h / m, 1.0 - h * d / m, -h * k / m], [0.0, 0.0, 1.0]])
    position = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, h, 1.0]])
    eigenvalues = np.linalg.eigvals(position @ velocity @ chambers)
    return float(np.max(np.abs(np.angle(eigenvalues)))) / (2.0 * math.pi * h)


def ringing_frequency(t: np.ndarray, signal: np.ndarray, level: float) -> float:
    """Mean frequency [Hz] of an oscillation about ``level`` from its upward crossings of it (linearly interpolated).

    ``level`` is the value at equilibrium (the mean of a decaying oscillation is not).
    """
    s = signal - level
    i = np.flatnonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))
    if len(i) < 3:
        raise ValueError(f"{len(i)} upward crossings: too few to measure a frequency")
    crossings = t[i] - s[i] * (t[i + 1] - t[i]) / (s[i + 1] - s[i])
    return (len(crossings) - 1) / (crossings[-1] - crossings[0])


# ------------------------------------------------------------------ the cases
CASES: tuple[Case, ...] = (
    Case("step", 0.4, lambda t: np.full_like(t, 0.010)),
    Case("sine", 1.0, lambda t: 0.040 * np.sin(2.0 * np.pi * 1.0 * t)),
    Case("near_closed", 0.4, lambda t: np.full_like(t, 0.2e-3)),
)
"""The P loop's reference, as a change from the start stroke [m]: a 10 mm step (the command
jumps to 2.5 V, a quarter of its range); a 40 mm, 1 Hz sine (up to 8 V, extending and
retracting); a 0.2 mm step (the spool opens by < 1 % of its rated travel: the chambers
hold the spring's load, their pressures ruled by the oil's compressibility)."""

OIL_COLUMN = Case("oil_column", 0.15, lambda t: np.zeros_like(t), initial_velocity=0.05, valve_closed=True)
"""The valve held closed and the mass knocked at 50 mm/s: it rings on the oil column (~94 Hz)."""

STEPS = (1e-3, 5e-4, 2.5e-4)
"""hydromj's physics steps compared [s]."""


@dataclasses.dataclass(frozen=True)
class Comparison:
    """hydromj and Exudyn on one case at one hydromj step.

    Attributes:
      rig, case: what ran.
      hydromj, exudyn: the two traces, sampled at the same instants.
    """

    rig: Rig
    case: Case
    hydromj: Trace
    exudyn: Trace

    @property
    def timestep(self) -> float:
        """hydromj's physics step [s]."""
        return self.hydromj.timestep

    @property
    def pressure_error(self) -> np.ndarray:
        """``(n + 1, 2)`` hydromj minus Exudyn, cap and rod chamber [Pa]."""
        return np.stack([self.hydromj.p1 - self.exudyn.p1, self.hydromj.p2 - self.exudyn.p2], axis=1)

    @property
    def max_pressure_error(self) -> float:
        """Largest chamber-pressure difference over the run, as a fraction of the supply pressure."""
        return float(np.abs(self.pressure_error).max()) / self.rig.parameters.supply_pressure

    @property
    def position_error(self) -> float:
        """Largest stroke difference at the same instant [m]."""
        return float(np.abs(self.hydromj.y - self.exudyn.y).max())

    @property
    def travel_per_step(self) -> float:
        """One step of travel at the run's top speed, dt max |v| [m] (Exudyn's velocity)."""
        return self.timestep * float(np.abs(self.exudyn.v).max())

    @property
    def max_opening(self) -> float:
        """Largest spool opening as a fraction of the rated opening k_v u_max."""
        prm = self.rig.parameters
        return float(np.abs(self.hydromj.xv).max()) / (prm.spool_gain * prm.max_command)


def compare(rig: Rig, case: Case, timestep: float, exudyn_step: float = EXUDYN_STEP) -> Comparison:
    """Run ``case`` in hydromj at ``timestep`` [s] and Exudyn on hydromj's spool."""
    driver = run_hydromj(rig, case, timestep)
    return Comparison(rig, case, driver, run_exudyn(rig, driver, case, exudyn_step))


def exudyn_self_error(comparison: Comparison) -> float:
    """How far Exudyn's pressures move when its step is halved, as a fraction of the supply pressure."""
    finer = run_exudyn(comparison.rig, comparison.hydromj, comparison.case, 0.5 * EXUDYN_STEP)
    change = np.maximum(np.abs(finer.p1 - comparison.exudyn.p1), np.abs(finer.p2 - comparison.exudyn.p2))
    return float(change.max()) / comparison.rig.parameters.supply_pressure


def oil_column(rig: Rig, timestep: float) -> tuple[float, float]:
    """Measured ringing frequencies [Hz] of the closed-valve oil column, ``(hydromj, Exudyn)``.

    Both from the cap pressure's crossings of its balanced value (the valve is closed, so
    each chamber keeps its oil and the rest state is the start).
    """
    run = compare(rig, OIL_COLUMN, timestep)
    level = float(run.hydromj.p1[0])
    return ringing_frequency(run.hydromj.t, run.hydromj.p1, level), ringing_frequency(
        run.exudyn.t, run.exudyn.p1, level
    )


# ------------------------------------------------------------------ the table
def measure(rig: Rig, steps: Sequence[float] = STEPS) -> list[dict[str, float]]:
    """One row per hydromj step: every number of the docs table (fractions and metres, not %)."""
    rows = []
    for dt in steps:
        row: dict[str, float] = {"step_s": dt}
        for case in CASES:
            implicit = compare(rig, case, dt)
            explicit = compare(dataclasses.replace(rig, implicit_damping=False), case, dt)
            row[f"{case.name}_pressure"] = implicit.max_pressure_error
            row[f"{case.name}_pressure_explicit"] = explicit.max_pressure_error
            row[f"{case.name}_position_m"] = implicit.position_error
            row[f"{case.name}_travel_m"] = implicit.travel_per_step
        for label, damped in (("oil", rig), ("oil_undamped", dataclasses.replace(rig, damping=0.0))):
            f_hydromj, f_exudyn = oil_column(damped, dt)
            row[f"{label}_hydromj_Hz"], row[f"{label}_exudyn_Hz"] = f_hydromj, f_exudyn
            row[f"{label}_predicted"] = scheme_frequency(damped, dt) / oil_column_frequency(damped) - 1.0
        rows.append(row)
    return rows


def markdown(rows: Sequence[dict[str, float]]) -> str:
    """The measured rows as the markdown table of docs/modelling.md."""
    names = [c.name for c in CASES]
    head = (
        "| physics step | "
        + " | ".join(f"P error, {n.replace('_', ' ')}" for n in names)
        + " | y error, step / sine | dt max v, step / sine | oil column, b = 350 N s/m | b = 0 |"
    )
    out = [head, "|---|" + "---|" * (len(names) + 4)]
    for r in rows:
        cells = [f"{100 * r[f'{n}_pressure']:.4f} % ({100 * r[f'{n}_pressure_explicit']:.3f} %)" for n in names]
        cells.append(f"{1e6 * r['step_position_m']:.2f} / {1e6 * r['sine_position_m']:.2f} um")
        cells.append(f"{1e3 * r['step_travel_m']:.3f} / {1e3 * r['sine_travel_m']:.3f} mm")
        for label in ("oil", "oil_undamped"):
            fast = r[f"{label}_hydromj_Hz"] / r[f"{label}_exudyn_Hz"] - 1.0
            cells.append(f"{100 * fast:+.2f} % ({100 * r[f'{label}_predicted']:+.2f} %)")
        out.append(f"| {1e3 * r['step_s']:g} ms | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args(argv)
    rig = Rig()
    begin = time.perf_counter()
    _, data, cylinders = build_hydromj(rig, STEPS[0])
    print(
        f"Table 1 cylinder, {rig.mass:g} kg, spring {rig.stiffness:g} N/m, damping {rig.damping:g} N s/m, "
        f"stroke {rig.start_stroke:g} m: max_stable_timestep = {1e3 * cylinders.max_stable_timestep(data):.3f} ms"
    )
    rows = measure(rig)
    reference = compare(rig, CASES[0], STEPS[0])
    print(markdown(rows))
    undamped = dataclasses.replace(rig, damping=0.0)
    print(
        f"oil column, Exudyn / closed form: {rows[0]['oil_exudyn_Hz']:.3f} / {oil_column_frequency(rig):.3f} Hz "
        f"(b = {rig.damping:g}), {rows[0]['oil_undamped_exudyn_Hz']:.3f} / {oil_column_frequency(undamped):.3f} Hz "
        f"(b = 0)"
    )
    print(
        f"\nExudyn's own error (its step halved from {EXUDYN_STEP * 1e6:g} us, step case at 1 ms): "
        f"{100 * exudyn_self_error(reference):.5f} % of Ps; measured in {time.perf_counter() - begin:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
