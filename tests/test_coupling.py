"""The coupled loop (fluid, P loop and MuJoCo's bodies) converges at second order to the paper's ODE.

The reference is ``coupled_reference.py``: the paper's two-ram rig as one ODE written from the
paper's equations (nothing of hydromj imported), integrated by scipy's DOP853 at rtol 1e-10. hydromj
runs the same rig (``support.paper_rig``: assets/rig.xml, Table 1) at physics steps of 1, 0.5 and
0.25 ms; the stroke errors at the common 1 ms instants and the chamber-pressure errors must shrink at
least 3x per halving (second order: 4x), and the strokes stay within 5 um rms at 1 ms. Measured
(``cd tests && python test_coupling.py``): sine, digital P loop at 1 kHz: 0.288 / 0.077 / 0.019 um rms
(ratios 3.74, 3.96), pressures 417 / 116 / 31 Pa rms (3.59, 3.80); a 1 -> 8 Hz chirp: 0.226 / 0.057 /
0.014 um (3.97, 3.99), pressures 4.13x, 4.05x; the sine with a continuous P loop: 3.72x, 3.95x and 3.95x,
4.01x. Before the coupling was made second order (the P loop read the position a step ahead, the
chamber volumes the end-of-step stroke, MuJoCo the damping at the end-of-step velocity) the sine's
strokes were 38.2 / 19.1 / 9.5 um rms off: first order.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from coupled_reference import PaperRig, simulate
from support import paper_simulator, reset_at

from hydromj.hydraulics.parameters import CylinderParameters

STEPS = (1e-3, 5e-4, 2.5e-4)
SECOND_ORDER_RATIO = 3.0
POSITION_RMS_1MS = 5e-6  # m


def sine(t: float) -> tuple[float, float]:
    """The paper's Eqs. 11-12 as the two rams' own strokes [m] (ram 2 mirrored: y2 = 0.60 - x2)."""
    s = 0.2 * math.sin(0.5 * math.pi * t)
    return 0.24 + s, 0.24 - s


def chirp(t: float, duration: float = 1.0) -> tuple[float, float]:
    """8 mm, 1 Hz -> 8 Hz linearly over ``duration``: the spools and oil columns take part."""
    s = 0.008 * math.sin(2 * math.pi * (t + 3.5 / duration * t * t))
    return 0.24 + s, 0.24 - s


def errors(references, duration: float, control_period: float) -> list[tuple[float, float]]:
    """(stroke rms [m], chamber-pressure rms [Pa]) against the reference at each of :data:`STEPS`."""
    chunk = 0.01  # s: pressures read every 10 ms
    fine = STEPS[-1]
    grid = np.arange(round(duration / fine) + 1) * fine
    exact = simulate(PaperRig(), references, (0.24, 0.24), grid, control_period=control_period)
    out = []
    for dt in STEPS:
        sim = paper_simulator(1, dt=dt, parameters=[CylinderParameters(control_period=control_period)] * 2)
        reset_at(sim, [0.24, 0.36])
        n, per_chunk = round(duration / dt), round(chunk / dt)
        refs = np.array([references(k * dt) for k in range(n)])[:, None, :]
        strokes, pressures = [], []
        for start in range(0, n, per_chunk):
            _, stroke, _ = sim.step(refs[start : start + per_chunk])
            strokes.append(stroke[:, 0])  # at the start of each step
            pressures.append(sim.hydraulics.states[0, :, :2].copy())  # at the start of the chunk's last step
        y_error = np.concatenate(strokes)[:: round(1e-3 / dt)] - exact[:-1:4, 0:2]  # the 1 ms instants
        at = (np.arange(1, len(pressures) + 1) * per_chunk - 1) * round(dt / fine)  # fine-grid index
        p_error = np.stack(pressures) - exact[at][:, [[4, 5], [8, 9]]]
        out.append((float(np.sqrt(np.mean(y_error**2))), float(np.sqrt(np.mean(p_error**2)))))
    return out


CASES = {
    "sine, digital P loop at 1 kHz": (sine, 2.0, 1e-3),
    "chirp, digital P loop at 1 kHz": (chirp, 1.0, 1e-3),
    "sine, continuous P loop": (sine, 2.0, 0.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def case_errors(request):
    return request.param, errors(*CASES[request.param])


def test_strokes_and_pressures_converge_at_second_order(case_errors):
    name, errs = case_errors
    for kind in range(2):
        values = [e[kind] for e in errs]
        for coarse, fine in zip(values, values[1:]):
            assert coarse / fine >= SECOND_ORDER_RATIO, (name, ("stroke", "pressure")[kind], values)


def test_strokes_within_5_um_rms_at_1ms(case_errors):
    name, errs = case_errors
    assert errs[0][0] <= POSITION_RMS_1MS, (name, errs[0][0])


if __name__ == "__main__":  # the numbers of the docstring
    for label, args in CASES.items():
        errs = errors(*args)
        ratios = [(a[0] / b[0], a[1] / b[1]) for a, b in zip(errs, errs[1:])]
        print(label, [f"{1e6 * e[0]:.3f} um, {e[1]:.1f} Pa" for e in errs], [f"{r[0]:.2f}, {r[1]:.2f}" for r in ratios])
    sys.exit(0)
