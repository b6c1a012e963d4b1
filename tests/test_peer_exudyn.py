"""hydromj's hydraulic cylinder against an independent implementation, Exudyn's ``HydraulicActuatorSimple``.

The same Table 1 cylinder pushes the same 10 kg mass (Table 1's 350 N s/m damping) against
the same 10 kN/m spring in both simulators, built by ``scripts/peer_exudyn.py`` (imported
here; ``python scripts/peer_exudyn.py`` prints the docs table). hydromj runs its own P loop,
spool and chambers on a small MJCF model through ``HydraulicCylinders``; Exudyn integrates its
chamber pressures and the mass by RK4 at 25 us with its two valve openings following hydromj's
recorded spool. Three cases: a 10 mm step of the reference, a 40 mm 1 Hz sine, and a 0.2 mm
step that opens the valve by < 1 % (near closed); and a closed valve with the mass knocked, for
the oil column's frequency.

What hydromj's step is, and so what the tolerances are (measured numbers from the script, on
this cylinder at the 0.3 m start stroke):

* **Structure** (``docs/modelling.md``). Within step k MuJoCo moves the mass from t_k to t_k+1
  with the force of the pressures at t_k (semi-implicit Euler), and the fluid catches up from
  t_k-1 to t_k with the stroke at that interval's midpoint and its mean velocity, which is
  MuJoCo's velocity after step k-1: pressures and velocity form a leapfrog pair, second order,
  and the oil column rings at the leapfrog's (2 / dt) asin(omega dt / 2) (1.52 % fast at 1 ms,
  omega dt = 0.59). MuJoCo's Euler applies the joint damping implicitly; hydromj's step halves
  what goes into its implicit term, so the damping force is the trapezoid's, -b (v + v') / 2,
  second order too. Asserted: the pressure and the position errors shrink >= 3x per halving of
  the step (measured 3.9-4.2 and 4.0-4.7). A wrong equation or constant in either simulator
  leaves an error that does not shrink with the step and fails it.
* **Damping taken explicitly** (``eulerdamp`` disabled): -b v at the start-of-step velocity, half
  a step early, an error of first order: larger than the trapezoid's at every step (measured
  1.5-3.4x).
* **Pressures at 1 ms** (MuJoCo's default, implicit damping): within 1.1 % of the supply
  pressure. The leading error is the oil column's phase error: a ringing of amplitude A whose
  frequency is off by eps and which decays with tau = 2 m / b = 57 ms reaches at most
  A eps omega tau / e = 0.19 A at eps = 1.52 %. The 10 mm step rings with A ~ 5 % of Ps: 0.95 %.
  Measured: 0.86 % (step), 0.048 % (sine), 0.034 % (near closed): loose there, where the
  convergence checks are the sharp ones.
* **Position**: both simulators' strokes at the same instant; the difference is the pressure
  error integrated twice: at 1 ms at most 35 um (measured 29.3 um for the step, 1.9 um for the
  sine, against 0.25 / 0.21 mm of travel in one step at the top speed).
* **Oil column**: Exudyn rings at the closed-form damped frequency of m y'' + b y' + (k_oil + k) y
  = 0 (measured within 1e-4 %: RK4 at omega dt = 0.015); hydromj's excess over Exudyn equals the
  excess of its linearised step's eigenvalues (``scheme_frequency``) within 0.03 percentage
  points.
* **Reference**: halving Exudyn's step moves its pressures by < 0.1 x the smallest hydromj
  error it judges, the near-closed case at 0.25 ms (measured 6e-7 of Ps against 2e-5).

Exudyn is in the ``test`` extra; without it this module skips.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import math
import sys
import types
from pathlib import Path

import pytest

pytest.importorskip("exudyn")


def _load_peer() -> types.ModuleType:
    """``scripts/peer_exudyn.py`` as a module (scripts/ is not a package)."""
    path = Path(__file__).resolve().parents[1] / "scripts" / "peer_exudyn.py"
    spec = importlib.util.spec_from_file_location("peer_exudyn", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


peer = _load_peer()
RIG = peer.Rig()
CASE_NAMES = [c.name for c in peer.CASES]
PRESSURE_TOLERANCE_1MS = 0.011  # of the supply pressure, see the module docstring
SECOND_ORDER_RATIO = 3.0
POSITION_TOLERANCE_1MS = 35e-6  # m
FREQUENCY_EXUDYN = 2e-4  # relative
FREQUENCY_EXCESS = 3e-4  # relative, of hydromj's excess against the scheme's


@functools.cache
def comparison(case_name: str, timestep: float, implicit_damping: bool = True) -> peer.Comparison:
    """hydromj and Exudyn on one case at one step (cached: several tests read each run)."""
    case = next(c for c in peer.CASES if c.name == case_name)
    return peer.compare(dataclasses.replace(RIG, implicit_damping=implicit_damping), case, timestep)


def test_the_rig_is_built_alike_and_the_steps_are_stable():
    """Both hold the spring's preload at rest, and every step compared is inside hydromj's stability limit."""
    model, data, cylinders = peer.build_hydromj(RIG, peer.STEPS[0])
    force = cylinders.reset(data)[0, 0]
    assert force == pytest.approx(RIG.static_load(), rel=1e-9)
    limit = cylinders.max_stable_timestep(data)
    assert max(peer.STEPS) < limit
    # At rest with the valve closed neither simulator moves: the same balance, the same conventions.
    still = peer.compare(RIG, peer.Case("rest", 0.05, lambda t: 0.0 * t), peer.STEPS[0])
    assert abs(still.hydromj.y - RIG.start_stroke).max() < 1e-9
    assert abs(still.exudyn.y - RIG.start_stroke).max() < 1e-9
    assert still.max_pressure_error < 1e-9


def test_near_closed_case_barely_opens_the_valve_and_the_others_open_it():
    assert comparison("near_closed", peer.STEPS[0]).max_opening < 0.01
    assert comparison("step", peer.STEPS[0]).max_opening > 0.2
    assert comparison("sine", peer.STEPS[0]).max_opening > 0.4


@pytest.mark.parametrize("case_name", CASE_NAMES)
def test_chamber_pressures_agree_at_1ms(case_name):
    run = comparison(case_name, 1e-3)
    assert run.max_pressure_error < PRESSURE_TOLERANCE_1MS, f"{100 * run.max_pressure_error:.3f} % of Ps"


@pytest.mark.parametrize("case_name", CASE_NAMES)
def test_pressure_and_position_errors_are_second_order(case_name):
    runs = [comparison(case_name, dt) for dt in peer.STEPS]
    pressure = [r.max_pressure_error for r in runs]
    position = [r.position_error for r in runs]
    for errors in (pressure, position):
        for coarse, fine in zip(errors, errors[1:]):
            assert coarse / fine >= SECOND_ORDER_RATIO, [f"{e:.3e}" for e in errors]
    assert position[0] <= POSITION_TOLERANCE_1MS, f"{1e6 * position[0]:.2f} um at 1 ms"


@pytest.mark.parametrize("case_name", CASE_NAMES)
def test_explicit_damping_is_worse_than_the_trapezoid(case_name):
    """With ``eulerdamp`` disabled MuJoCo takes -b v at the start-of-step velocity (first order)."""
    for dt in peer.STEPS:
        assert comparison(case_name, dt, False).max_pressure_error > 1.3 * comparison(case_name, dt).max_pressure_error


@pytest.mark.parametrize(
    "damping, implicit",
    [(RIG.damping, True), (RIG.damping, False), (0.0, True)],
    ids=["damped-implicit", "damped-explicit", "undamped"],
)
def test_oil_column_frequency(damping, implicit):
    """Exudyn rings at the closed form; hydromj at the frequency its linearised step predicts."""
    rig = dataclasses.replace(RIG, damping=damping, implicit_damping=implicit)
    exact = peer.oil_column_frequency(rig)
    for dt in peer.STEPS:
        f_hydromj, f_exudyn = peer.oil_column(rig, dt)
        assert f_exudyn == pytest.approx(exact, rel=FREQUENCY_EXUDYN)
        predicted = peer.scheme_frequency(rig, dt) / exact - 1.0
        assert f_hydromj / f_exudyn - 1.0 == pytest.approx(predicted, abs=FREQUENCY_EXCESS), dt
    if damping == 0.0:  # the scheme is the leapfrog: (2 / dt) asin(omega dt / 2)
        omega = 2.0 * math.pi * exact
        for dt in peer.STEPS:
            assert peer.scheme_frequency(rig, dt) == pytest.approx(
                math.asin(omega * dt / 2) / (math.pi * dt), rel=1e-12
            )


def test_exudyn_reference_is_converged():
    """Halving Exudyn's step moves it far less than the smallest hydromj error it is used to judge."""
    run = comparison("near_closed", peer.STEPS[-1])
    assert peer.exudyn_self_error(run) < 0.1 * run.max_pressure_error
