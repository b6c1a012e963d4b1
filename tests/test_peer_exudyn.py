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

* **Structure.** Within a step the chambers advance with the velocity held at its start-of-step
  value and MuJoCo then moves the mass with the end-of-step force (semi-implicit Euler). The
  pressures and the velocity form a leapfrog pair: MuJoCo's velocity at the start of a step
  stands for the velocity half a step later, so the pressures are second-order accurate, the
  oil column rings at the leapfrog's (2 / dt) asin(omega dt / 2) (1.52 % fast at 1 ms,
  omega dt = 0.59), and the position MuJoCo reports is the true one a whole step later.
* **The joint damping** is first order: MuJoCo's Euler integrator applies it at the end-of-step
  velocity, half a step late, an error + b dt a / 2 (an added mass b dt / 2: 1.75 % of the
  10 kg at 1 ms, which slows the oil column by 0.88 %, leaving it 0.61 % fast); with
  ``eulerdamp`` disabled, half a step early, - b dt a / 2. The mean of the two runs' pressure
  errors cancels it and must converge at second order; their half-difference must converge at
  first order. Both are asserted (ratios between successive halvings >= 3, and in [1.6, 2.6];
  measured 4.0-4.4 and 2.0-2.2). A wrong equation or constant in either simulator leaves an error
  that does not shrink with the step and fails both.
* **Pressures at 1 ms** (MuJoCo's default, implicit damping): within 1.1 % of the supply
  pressure. The leading error is the oil column's phase error: a ringing of amplitude A whose
  frequency is off by eps and which decays with tau = 2 m / b = 57 ms reaches at most
  A eps omega tau / e = 0.076 A at eps = 0.61 % (asserted below). The 10 mm step rings with
  A ~ 5 % of Ps (measured from Exudyn's pressures less their one-period mean): 0.4 %; the bound
  leaves a factor ~3. Measured: 0.37 % (step), 0.025 % (sine, A ~ 0.3 %), 0.015 % (near closed,
  A ~ 0.13 %): loose there, where the convergence checks are the sharp ones.
* **Position**: hydromj's stroke leads by one step, so at the same instant it differs by one step
  of travel, dt |v| (0.25 mm for the step, 0.21 mm for the sine at 1 ms), and compared with
  Exudyn's one step later what is left is the pressure error integrated twice. Asserted at every
  step: the shifted difference within 0.25 dt max|v| (measured <= 0.10: 2.5 x room) and the
  difference within 1.1 dt max|v| (measured <= 1.02: it peaks at the top speed, where the
  lead does, while the residual peaks during the ringing, at <= 0.54 of the top speed, so the
  two do not add).
* **Oil column**: Exudyn rings at the closed-form damped frequency of m y'' + b y' + (k_oil + k) y
  = 0 (measured within 1e-4 %: RK4 at omega dt = 0.015); hydromj's excess over Exudyn equals the
  excess of its linearised step's eigenvalues (``scheme_frequency``) within 0.03 percentage
  points (measured <= 0.010: the amplitude's effect on the chamber volumes and the crossings
  read off samples at dt).
* **Reference**: halving Exudyn's step moves its pressures by < 0.1 x the smallest hydromj
  error it judges, the near-closed case's second-order part at 0.25 ms (measured 1e-8 of Ps
  against 2e-5; at most 6e-7 of Ps in any case).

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
FIRST_ORDER_RATIOS = (1.6, 2.6)
LEAD_TOLERANCE = 1.1  # steps of travel
LEAD_RESIDUAL = 0.25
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
def test_pressure_error_is_second_order_plus_the_joint_dampings_first_order(case_name):
    split = [peer.damping_split(comparison(case_name, dt, True), comparison(case_name, dt, False)) for dt in peer.STEPS]
    second, first = zip(*split)
    for coarse, fine in zip(second, second[1:]):
        assert coarse / fine >= SECOND_ORDER_RATIO, [f"{100 * e:.4f} %" for e in second]
    for coarse, fine in zip(first, first[1:]):
        assert FIRST_ORDER_RATIOS[0] <= coarse / fine <= FIRST_ORDER_RATIOS[1], [f"{100 * e:.4f} %" for e in first]


@pytest.mark.parametrize("case_name", CASE_NAMES)
def test_position_leads_by_one_step(case_name):
    for dt in peer.STEPS:
        run = comparison(case_name, dt)
        travel = run.travel_per_step
        assert run.position_error <= LEAD_TOLERANCE * travel, (dt, run.position_error, travel)
        assert run.lead_residual <= LEAD_RESIDUAL * travel, (dt, run.lead_residual, travel)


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
    dt = peer.STEPS[-1]
    run = comparison("near_closed", dt)
    second, _ = peer.damping_split(run, comparison("near_closed", dt, False))
    assert peer.exudyn_self_error(run) < 0.1 * second
