"""Sensors and imperfections as the runner uses them, checked against closed forms.

* The twin's load cell: what the learners read is the raw spring force passed
  through a^2 / (s + a)^2, here computed independently (scipy's ``lsim`` of the
  continuous filter with the samples held between steps) from the spring law
  and the recorded positions.
* Encoder bias and drift: a hydraulic P loop has no steady-state error under a
  constant load (the valve must close, u = 0), so the ram settles where its
  *reading* equals the reference: its true position is off by the encoder
  error, and the object force is k times that offset.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import signal

from hydromj import config
from hydromj.runner import Episode, run

K_SIM, L_SIM = 3000.0, 0.12  # paper Sec. 4.1


def test_twin_learns_on_the_filtered_load_cell():
    """rig=experimental: the force the run reports (and the learners read) is the raw force, filtered."""
    cfg = config.compose(["rig=experimental", "task=sine_rig", "learn=false", "task.baseline_s=3"])
    result = run(cfg, progress=False)
    tr = result.trace
    x = tr["position"][:, 0, :]
    stretch = x[:, 1] - x[:, 0] - 0.22
    raw = np.where(stretch > 0, 5300.0, 5300.0) * stretch  # two banks, both 5.3 kN/m (Sec. 5.1)
    a, dt = 25.0, float(cfg.sim.dt)
    t = np.arange(raw.size + 1) * dt
    # Sample k is held over [t_k, t_k+1); the reading after step k is the filter output at t_k+1.
    _, expected, _ = signal.lsim(([a * a], [1.0, 2 * a, a * a]), np.append(raw, raw[-1]), t, interp=False)
    measured = tr["force"][:, 0, 0]
    assert_allclose(measured, expected[1:], rtol=0, atol=1e-7 * np.abs(raw).max())
    # ... and that is not the raw force: the filter lags it by newtons.
    assert np.abs(measured - raw).max() > 5.0
    assert np.abs(raw).max() > 15.0


def _constant_reference_run(*overrides: str, seconds: float = 2.0):
    cfg = config.compose(["task=sine", "learn=false", "task.amplitude=0.0", f"task.baseline_s={seconds:g}", *overrides])
    episode = Episode(cfg)
    while not episode.done:
        episode.advance(np.zeros((1, 2)))
    return episode, episode.trace()


@pytest.mark.parametrize("loop", ["continuous", "hydraulics.control_period=0.001"])
@pytest.mark.parametrize("ram, bias", [(0, 1e-3), (1, 1e-3), (0, -2e-3)])
def test_encoder_bias_offsets_the_true_position_and_the_force(ram, bias, loop):
    """Reading = y + bias in the ram's own stroke frame; the loop drives the reading to the reference.

    So the true stroke settles at y_ref - bias. Ram 1 extends towards +x
    (x1 = y1), ram 2 towards -x (x2 = 0.60 - y2): either way a positive bias
    retracts the rod end, away from the object, and F = k (x2 - x1 - l) = +k bias. The same for a continuous
    P loop (acting at each step's midpoint) and a digital one sampling at 1 kHz (its own code path).
    """
    biases = [0.0, 0.0]
    biases[ram] = bias
    digital = [] if loop == "continuous" else [loop]
    episode, tr = _constant_reference_run(f"imperfections.encoder_bias=[{biases[0]},{biases[1]}]", *digital)
    force = tr["force"][-1, 0]  # both rams' cells
    assert_allclose(force, K_SIM * bias, rtol=2e-3)
    # What the ram's computer believes: no tracking error (it reads the reference) ...
    assert_allclose(episode.instant.trajectory_error[0, ram], 0.0, atol=1e-6)
    # ... while its true tracking error is the bias, in absolute x.
    true_error = tr["reference"][-1, 0, ram] - tr["position"][-1, 0, ram]
    direction = 1.0 if ram == 0 else -1.0
    assert_allclose(true_error, direction * bias, rtol=2e-3)


def test_encoder_drift_grows_with_time():
    """A reading drifting at d [m/s] on ram 2: its rod end walks outwards at d, so F = k d (t - lag).

    The loop follows that ramp with the velocity lag of a type-1 loop: at small
    openings the retracting ram moves at v = K_v e with
    K_v = kv Kp c sqrt(A2 Ps / (A1^3 + A2^3)) (the steady state of
    ``test_hydraulics``), so it trails by 1 / K_v (about 0.1 s); the offset is
    also held over each 10 ms control period (half a period more on average).
    """
    from hydromj.hydraulics.parameters import CylinderParameters

    drift = 1e-3
    _, tr = _constant_reference_run(f"imperfections.encoder_drift=[0.0,{drift}]", seconds=3.0)
    t, force = tr["t"], tr["force"][:, 0, 0]
    p = CylinderParameters()
    c = p.discharge_coefficient * p.orifice_area_gradient * np.sqrt(2.0 / p.fluid_density)
    k_v = (
        p.spool_gain
        * p.proportional_gain
        * c
        * np.sqrt(p.annulus_area * p.supply_pressure / (p.piston_area**3 + p.annulus_area**3))
    )
    lag = 1.0 / k_v + 0.005
    assert 0.08 < lag < 0.13
    for when in (1.0, 2.0, 2.99):
        k = int(np.searchsorted(t, when))
        assert_allclose(force[k], K_SIM * drift * (t[k] - lag), atol=0.02)


def test_encoder_quantisation_acts_on_the_loop():
    """With 1 mm counts and the reference between two counts the loop hunts around the rounding threshold.

    Below y = 0.2405 m the reading is 0.240 (u > 0), above it 0.241 (u < 0):
    a limit cycle of a fraction of a millimetre around 0.2405 m.
    """
    # Ram 1's reference (and so its stroke) 0.2403 m: readings 0.240 below y = 0.2405, 0.241 above.
    episode, tr = _constant_reference_run("sensors.encoder_resolution=0.001", "task.offsets=[0.2403,0.36]")
    y1 = tr["position"][-200:, 0, 0]
    assert_allclose(y1.mean(), 0.2405, atol=1.5e-4)
    assert np.abs(y1 - 0.2405).max() < 4e-4


def test_encoder_slip_grows_with_distance_travelled_and_not_while_dwelling():
    """A reading that slips s [m] per metre travelled: after the ram has moved D its error is s D.

    On the stop-start plan ram 2 moves 0.05, 0.10 and 0.05 m between dwells;
    in each dwell the type-1 loop settles where the reading equals the
    reference, so the force is off by k s D (as for a bias) and stays put,
    where a drift in time would keep growing.
    """
    slip = 2e-3

    def run_plan(*overrides):
        cfg = config.compose(["task=stopstart", "learn=false", "task.baseline_s=14", *overrides])
        episode = Episode(cfg)
        while not episode.done:
            episode.advance(np.zeros((1, 2)))
        return episode.trace()

    clean, slipping = run_plan(), run_plan(f"imperfections.encoder_slip=[0.0,{slip}]")
    t = clean["t"]
    shift = slipping["force"][:, 0, 0] - clean["force"][:, 0, 0]
    for when, travelled in ((5.4, 0.05), (9.9, 0.15), (13.9, 0.20)):
        k = int(np.searchsorted(t, when))
        assert_allclose(shift[k], K_SIM * slip * travelled, rtol=5e-3)
        assert abs(shift[k] - shift[k - 100]) < 1e-3 * shift[k]  # 0.1 s earlier in the dwell: no growth
