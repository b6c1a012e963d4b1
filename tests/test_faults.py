"""Scheduled faults (``faults.*``): each does what a real rig's fault does, checked by independent reasoning.

* Load-cell faults change only what the ram's computer reads: the physics and
  the metrics (true force) are bit for bit those of the fault-free run, and
  the reading differs from it by exactly the fault (0 N, the held value, the
  drift line, spikes of the set height, noise of the set spread).
* Encoder and valve faults move a P-controlled ram holding a constant
  reference to where the closed forms put it: a hydraulic P loop settles where
  the spool is closed, k_v (u + u_0) = 0, so a reading error e moves the ram by
  -e and a null shift u_0 by +u_0 / K_p; the spring then carries k times the
  offset. A blocked valve halves the velocity gain of the type-1 loop, so the
  quasi-static tracking lag v / K_v doubles.
* Message faults: a delay of d instants hands the receiver the sender's error
  from d instants earlier; a late message never overwrites a newer one; a
  silent sender times out and leaves its neighbour without penalty.
* Non-finite weights are caught, reset, counted, and do not touch other trials.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from hydromj import config
from hydromj.agents.comm import CommChannel
from hydromj.faults import CommFaults, Fault
from hydromj.hydraulics import servo
from hydromj.runner import Episode, run

K = 3000.0  # N/m, the object
KP = 250.0  # V/m, Table 1


def _p_only(*overrides: str, seconds: float = 4.0, trials: int = 1):
    cfg = config.compose(["task=sine", "learn=false", f"task.baseline_s={seconds:g}", f"trials={trials}", *overrides])
    return run(cfg, progress=False, trace_rigs=tuple(range(trials)))


def _hold(*overrides: str, seconds: float = 4.0):
    """P control holding constant references (amplitude 0): returns (times, per-period states, trace)."""
    cfg = config.compose(["task=sine", "learn=false", "task.amplitude=0.0", f"task.baseline_s={seconds:g}", *overrides])
    episode = Episode(cfg)
    spools, params = [], []
    while not episode.done:
        episode.advance(np.zeros((1, 2)))
        spools.append(episode.sim.states[0, :, servo.XV].copy())
        params.append(episode.sim.parameters()[0].copy())
    return episode, np.array(spools), np.array(params), episode.trace()


# ------------------------------------------------------------------ load cell
WINDOW = ["start_s=1.0", "duration_s=1.0", "ram=2"]


def _cell_fault(kind: str, *extra: str):
    clean = _p_only()
    faulty = _p_only(f"faults.{kind}.enabled=true", *(f"faults.{kind}.{w}" for w in WINDOW + list(extra)))
    t = clean.trace["t"]
    inside = (t >= 1.0) & (t < 2.0)
    return clean, faulty, t, inside


@pytest.mark.parametrize(
    "kind, extra",
    [
        ("cell_dropout", ()),
        ("cell_stuck", ()),
        ("cell_stuck", ("value_N=7.5",)),
        ("cell_drift", ("rate_N_per_s=3.0",)),
        ("cell_noise_burst", ("std_N=4.0",)),
        ("cell_spikes", ("rate_hz=100", "amplitude_N=60")),
    ],
)
def test_a_load_cell_fault_changes_only_the_reading(kind, extra):
    clean, faulty, t, inside = _cell_fault(kind, *extra)
    # The physics and the metrics (the true force) are untouched, bit for bit.
    for key in ("position", "springs"):
        assert_array_equal(faulty.trace[key], clean.trace[key])
    for key, value in clean.phases["baseline"].items():
        assert_array_equal(faulty.phases["baseline"][key], value, err_msg=key)
    true, read = clean.trace["force"][:, 0, 1], faulty.trace["force"][:, 0, 1]
    assert_array_equal(faulty.trace["force"][:, 0, 0], clean.trace["force"][:, 0, 0])  # the other ram
    assert_array_equal(read[~inside], true[~inside])
    diff = read[inside] - true[inside]
    if kind == "cell_dropout":
        assert_array_equal(read[inside], 0.0)
        assert np.abs(true[inside]).max() > 10.0  # there was a force to lose
    elif kind == "cell_stuck":
        held = 7.5 if extra else true[np.flatnonzero(inside)[0] - 1]
        assert_array_equal(read[inside], held)
    elif kind == "cell_drift":
        assert_allclose(diff, 3.0 * (t[inside] - 1.0), rtol=0, atol=1e-9)
    elif kind == "cell_noise_burst":
        assert abs(diff.std() / 4.0 - 1.0) < 0.1 and abs(diff.mean()) < 0.5  # 1000 samples
    else:
        spikes = diff[diff != 0.0]
        assert_allclose(np.abs(spikes), 60.0, rtol=1e-12)
        assert 60 <= spikes.size <= 140  # Poisson, mean 100 (rate 100 /s for 1 s)
        assert 0.25 < np.mean(spikes > 0) < 0.75


def test_learners_and_safety_see_the_faulty_reading_the_runaway_test_does_not():
    """Spikes of 150 N (> F_max) on ram 1's reading: the rollback rule fires on them, yet no runaway is counted."""
    cfg = config.compose(
        [
            "task=sine",
            "task.learn_s=10",
            "task.exploit_s=2",
            "faults.cell_spikes.enabled=true",
            "faults.cell_spikes.start_s=12",
            "faults.cell_spikes.rate_hz=50",
        ]
    )
    result = run(cfg, progress=False)
    assert int(result.extra["reinits"][0]) > 0
    assert not result.extra["runaway"][0]


def test_a_runaway_is_judged_on_the_true_force_even_while_both_readings_read_zero():
    """F_max 20 N (the sine's true force passes it at once): both rams' readings read 0 N from the learning's
    start (ram 1 stuck at 0, ram 2 dropped out), yet the runaway is counted at t = 10 s, on the true force."""
    cfg = config.compose(
        [
            "task=sine",
            "task.learn_s=4",
            "task.exploit_s=1",
            "reward.max_force=20",
            "faults.cell_stuck.enabled=true",
            "faults.cell_stuck.ram=1",
            "faults.cell_stuck.value_N=0",
            "faults.cell_stuck.start_s=10",
            "faults.cell_stuck.duration_s=5",
            "faults.cell_dropout.enabled=true",
            "faults.cell_dropout.ram=2",
            "faults.cell_dropout.start_s=10",
            "faults.cell_dropout.duration_s=5",
        ]
    )
    result = run(cfg, progress=False)
    assert result.extra["runaway"][0] and result.extra["runaway_time_s"][0] == pytest.approx(10.0)


# ------------------------------------------------------------------ encoders and valves
def _settled_force(trace, t_from: float, t_to: float) -> float:
    t = trace["t"]
    return float(trace["springs"][(t >= t_from) & (t < t_to), 0, 0].mean())


def test_an_encoder_glitch_moves_the_ram_by_minus_the_error_and_back():
    _, _, _, tr = _hold(
        "faults.encoder_glitch.enabled=true",
        "faults.encoder_glitch.start_s=1.0",
        "faults.encoder_glitch.duration_s=1.5",
        "faults.encoder_glitch.value_m=0.005",
    )
    # Ram 1 extends along +x: reading = y + e settles at the reference, so x1 drops by e and F = k e.
    assert _settled_force(tr, 0.5, 1.0) == pytest.approx(0.0, abs=0.05)
    assert _settled_force(tr, 2.0, 2.5) == pytest.approx(K * 0.005, rel=0.02)
    assert _settled_force(tr, 3.5, 4.0) == pytest.approx(0.0, abs=0.2)


def test_lost_counts_stay_lost():
    _, _, _, tr = _hold(
        "faults.encoder_count_loss.enabled=true",
        "faults.encoder_count_loss.start_s=1.0",
        "faults.encoder_count_loss.duration_s=0.5",
        "faults.encoder_count_loss.value_m=0.002",
        "faults.encoder_count_loss.ram=2",
    )
    # Ram 2 extends along -x: x2 rises by e, F = k (x2 - x1 - l) = +k e as well; kept after the window.
    t = tr["t"]
    for window in ((2.0, 2.5), (3.5, 4.0)):
        assert _settled_force(tr, *window) == pytest.approx(K * 0.002, rel=0.02)
        inside = (t >= window[0]) & (t < window[1])
        moved = (tr["position"] - tr["reference"])[inside, 0].mean(axis=0)  # (N,) true offset from the plan
        assert moved[1] == pytest.approx(0.002, rel=0.02) and abs(moved[0]) < 1e-4  # ram 2 moved, ram 1 did not


def test_a_null_shift_offsets_the_ram_by_u0_over_kp():
    _, _, params, tr = _hold(
        "faults.valve_null_shift.enabled=true",
        "faults.valve_null_shift.start_s=1.0",
        "faults.valve_null_shift.duration_s=1.5",
        "faults.valve_null_shift.command_V=0.4",
    )
    # Spool closed: u = -u0, so y1 = y_ref + u0 / Kp: x1 rises, the spring compresses, F = -k u0 / Kp.
    assert _settled_force(tr, 2.0, 2.5) == pytest.approx(-K * 0.4 / KP, rel=0.02)
    assert _settled_force(tr, 3.5, 4.0) == pytest.approx(0.0, abs=0.1)
    assert params[0, 0, servo.U0] == 0.0 and params[150, 0, servo.U0] == 0.4 and params[-1, 0, servo.U0] == 0.0


def test_a_stuck_spool_stays_put_and_the_valve_is_restored_after():
    episode, spools, params, _ = _hold(
        "task.amplitude=0.0",
        "faults.valve_stuck.enabled=true",
        "faults.valve_stuck.start_s=1.0",
        "faults.valve_stuck.duration_s=0.5",
        "faults.encoder_glitch.enabled=true",
        "faults.encoder_glitch.start_s=0.8",
        "faults.encoder_glitch.duration_s=1.0",
        "faults.encoder_glitch.value_m=0.003",
    )
    period = 0.01
    stuck = slice(int(1.0 / period) - 1, int(1.5 / period))  # from the end of the period before the fault
    assert np.ptp(spools[stuck, 0]) == 0.0  # ram 1's spool frozen although its reading jumps
    assert np.ptp(spools[stuck, 1]) > 0.0 or np.ptp(spools[:, 1]) == 0.0
    assert np.abs(spools[int(1.6 / period) : int(1.8 / period), 0] - spools[stuck, 0][0]).max() > 1e-7  # moves again
    base = config.compose(["task=sine", "learn=false"])
    fresh = Episode(base).sim.parameters()[0]
    assert_array_equal(params[-1], fresh)  # every parameter back, bit for bit
    assert params[120, 0, servo.WV] == 0.0


def test_a_blocked_valve_doubles_the_tracking_lag():
    """Soft object (no load): the quasi-static lag of the type-1 loop is v / K_v, and K_v scales with the flow gain.

    A 50 mm sine keeps the command (K_p e, doubled) below the amplifier's 10 V.
    """
    soft = ["object.stiffness=10", "task.amplitude=0.05"]
    clean = _p_only(*soft, seconds=12.0)
    faulty = _p_only(
        *soft,
        "faults.valve_blockage.enabled=true",
        "faults.valve_blockage.start_s=4.0",
        "faults.valve_blockage.duration_s=8.0",
        "faults.valve_blockage.flow_fraction=0.5",
        seconds=12.0,
    )
    t = clean.trace["t"]
    period = (t >= 8.0) & (t < 12.0)  # one whole sine period, well inside the fault
    lag = lambda r, ram: np.abs(r.trace["tracking_error"][period, 0, ram]).max()  # noqa: E731
    # First-order loop: e / x_ref = s / (s + K_v), so |e| = A w / sqrt(w^2 + K_v^2); K_v from the clean run.
    amplitude, w = 0.05, 2 * np.pi * 0.25
    k_v = w * np.sqrt((amplitude / lag(clean, 0)) ** 2 - 1.0)
    assert 5.0 < k_v < 30.0
    expected = np.sqrt(w**2 + k_v**2) / np.sqrt(w**2 + (0.5 * k_v) ** 2)
    assert lag(faulty, 0) / lag(clean, 0) == pytest.approx(expected, rel=0.01)
    assert lag(faulty, 1) / lag(clean, 1) == pytest.approx(1.0, rel=0.01)


def test_a_supply_dip_slows_the_rig_and_ends():
    clean = _p_only(seconds=6.0)
    faulty = _p_only(
        "faults.supply_dip.enabled=true",
        "faults.supply_dip.start_s=1.0",
        "faults.supply_dip.duration_s=3.0",
        "faults.supply_dip.pressure_fraction=0.4",
        seconds=6.0,
    )
    t = clean.trace["t"]
    during = (t >= 2.0) & (t < 4.0)
    after = t >= 5.0
    err = lambda r, when, ram: np.abs(r.trace["tracking_error"][when, 0, ram]).max()  # noqa: E731
    for ram in (0, 1):  # the dip is named on ram 1 but the rig's one power unit feeds both: both lag ...
        assert err(faulty, during, ram) > 1.2 * err(clean, during, ram), ram
        assert err(faulty, after, ram) == pytest.approx(err(clean, after, ram), rel=0.05), ram  # ... until it ends


def test_an_end_stop_fault_drives_the_ram_into_its_stop_and_the_run_finishes():
    for end, target in (("extend", 0.61), ("retract", 0.0)):
        result = _p_only(
            "faults.end_stop.enabled=true",
            "faults.end_stop.start_s=1.0",
            "faults.end_stop.duration_s=2.0",
            f"faults.end_stop.end={end}",
            seconds=5.0,
        )
        t = result.trace["t"]
        x1 = result.trace["position"][:, 0, 0]  # ram 1: x1 = y1
        assert np.abs(x1[(t > 2.7) & (t < 3.0)] - target).max() < 1e-3  # at the stop, against the spring
        late = t > 4.5
        assert np.abs(x1[late] - result.trace["reference"][late, 0, 0]).max() < 0.035  # back on its plan (lag < 35 mm)
        assert np.isfinite(result.trace["springs"]).all()


# ------------------------------------------------------------------ messages
def _channel(*faults: Fault, n=1, timeout=None):
    return CommChannel(
        n,
        2,
        period_instants=1,
        drop_prob=0.0,
        seed=0,
        gamma=0.025,
        cap=0.5,
        timeout_instants=timeout,
        faults=CommFaults(list(faults), n, 2, trial_offset=0, seed=0, period_s=0.01),
    )


def test_a_delay_hands_over_the_error_from_that_many_instants_earlier():
    ch = _channel(Fault("comm_delay", 0.0, 1.0, 0, None, {"delay_s": 0.03, "jitter_s": 0.0}))
    errors = np.arange(40.0)[:, None] * np.array([[1.0, -2.0]])
    for k in range(40):
        ch.exchange(k, errors[k][None], time_s=0.01 * k)
        if k >= 3:
            assert ch.received[0, 0, 1] == errors[k - 3, 1] and ch.received[0, 1, 0] == errors[k - 3, 0]
            assert ch.received_seq[0, 0, 1] == k - 3


def test_reordered_messages_never_replace_a_newer_one():
    ch = _channel(Fault("comm_reorder", 0.0, 10.0, 0, None, {"spread_s": 0.08}), n=20)
    last = np.full((20, 2, 2), -1)
    overtaken = 0
    for k in range(300):
        ch.exchange(k, np.full((20, 2), float(k)), time_s=0.01 * k)
        assert (ch.received_seq >= last).all()
        held = ch.received_seq[:, [0, 1], [1, 0]]
        assert_array_equal(ch.received[:, [0, 1], [1, 0]][held >= 0], held[held >= 0])  # the copy is that message
        overtaken += int((ch.received_seq == last)[:, [0, 1], [1, 0]].sum())
        last = ch.received_seq.copy()
    assert overtaken > 100  # messages did arrive out of order (held copies not renewed)
    assert (k - ch.received_seq[:, [0, 1], [1, 0]]).max() <= 8


def test_a_silent_neighbour_times_out_and_leaves_no_penalty():
    ch = _channel(Fault("comm_silent", 0.1, 1.0, 1, None, {}), timeout=25)
    penalties = []
    for k in range(100):
        e = np.array([[0.0, 4.0]])
        ch.exchange(k, e, time_s=0.01 * k)
        penalties.append(ch.penalties(e, np.zeros((1, 2)))[0])
    penalties = np.array(penalties)
    assert_allclose(penalties[:35, 0], 0.025 * 4.0)  # stale but fresh enough: last copy from k = 9, age <= 25
    assert_array_equal(penalties[35:, 0], 0.0)  # newest copy older than 25 instants: ignored
    assert_allclose(penalties[:, 1], 0.025 * 4.0)  # ram 2 still hears ram 1
    assert int(ch.timeouts[0]) == 100 - 35


def test_a_loss_burst_in_a_run_times_out_for_the_window_less_the_timeout():
    cfg = config.compose(
        [
            "task=sine",
            "comm=true",
            "task.learn_s=5",
            "task.exploit_s=0",
            "faults.comm_loss.enabled=true",
            "faults.comm_loss.start_s=11",
            "faults.comm_loss.duration_s=2",
        ]
    )
    result = run(cfg, progress=False)
    assert int(result.extra["comm_timeouts"][0]) == 200 - 25  # 2 s of instants at 100 Hz, less 0.25 s


# ------------------------------------------------------------------ learners
def test_non_finite_weights_are_reset_counted_and_leave_other_trials_alone():
    base = ["task=sine", "task.learn_s=6", "task.exploit_s=2", "trials=2", "comm=true"]
    clean = run(config.compose(base), progress=False, trace_rigs=(0, 1))
    cfg = config.compose(
        [
            *base,
            "faults.weights_nonfinite.enabled=true",
            "faults.weights_nonfinite.start_s=12",
            "faults.weights_nonfinite.rigs=[1]",
            "faults.weights_nonfinite.ram=2",
        ]
    )
    faulty = run(cfg, progress=False, trace_rigs=(0, 1))
    assert_array_equal(faulty.extra["nonfinite_resets"], [0, 1])
    for key, value in clean.phases["exploit"].items():
        if np.ndim(value):  # per-trial metrics: trial 0 bit for bit
            assert_array_equal(np.asarray(faulty.phases["exploit"][key])[0], np.asarray(value)[0], err_msg=key)
    assert np.isfinite(faulty.trace["correction"]).all()
    dx = faulty.trace["correction"][:, 1, 1]
    t = faulty.trace["t"]
    assert (dx[(t >= 12.0) & (t < 12.01)] == 0.0).all()  # held at 0 for the instant it was bad
    assert not np.array_equal(dx, clean.trace["correction"][:, 1, 1])
    for name, w in faulty.weights.items():
        assert np.isfinite(w.numpy()).all(), name


def test_a_fault_on_other_trials_leaves_a_trial_bit_identical():
    clean = _p_only(trials=3, seconds=3.0)
    faulty = _p_only(
        "faults.valve_blockage.enabled=true",
        "faults.valve_blockage.start_s=1.0",
        "faults.valve_blockage.rigs=[0,2]",
        trials=3,
        seconds=3.0,
    )
    assert_array_equal(faulty.trace["position"][:, 1], clean.trace["position"][:, 1])
    assert not np.array_equal(faulty.trace["position"][:, 0], clean.trace["position"][:, 0])


# ------------------------------------------------------------------ records and bad input
def test_faults_are_events_in_metrics_mcap_and_the_figure(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "hydromj.train",
            "task=sine",
            "comm=true",
            "task.learn_s=4",
            "task.exploit_s=1",
            "faults.comm_silent.enabled=true",
            "faults.comm_silent.start_s=11",
            "faults.cell_dropout.enabled=true",
            "faults.cell_dropout.start_s=12",
            "faults.cell_dropout.duration_s=0.5",
            f"outdir={out}",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env={**_env()},
    )
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    kinds = [(e["kind"], e["start_s"], e["end_s"], e["ram"]) for e in metrics["faults"]]
    assert kinds == [("cell_dropout", 12.0, 12.5, 1), ("comm_silent", 11.0, 16.0, 1)]
    assert metrics["comm_timeouts"] > 0
    from mcap.reader import make_reader

    with open(out / "recording.mcap", "rb") as f:
        events = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == "/trial0/events"]
    assert [(e["kind"], e["state"], e["t_s"]) for e in events] == [
        ("comm_silent", "start", 11.0),
        ("cell_dropout", "start", 12.0),
        ("cell_dropout", "end", 12.5),
    ]
    assert "fault: comm_silent on ram 1" in proc.stdout
    assert (out / "run.png").stat().st_size > 0


def _env():
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONSTARTUP"} | {"MPLBACKEND": "Agg"}


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["faults.valve_stuck.enabled=true", "faults.valve_stuck.ram=3"], "faults.valve_stuck.ram=3"),
        (["faults.cell_drift.enabled=true", "faults.cell_drift.start_s=80"], "faults.cell_drift.start_s=80"),
        (["faults.valve_blockage.enabled=true", "faults.valve_blockage.flow_fraction=0"], "flow_fraction=0"),
        (["faults.comm_delay.enabled=true"], "needs comm=true"),
        (["agent=p_only", "faults.weights_nonfinite.enabled=true"], "agent=p_only has no weights"),
        (["faults.end_stop.enabled=true", "faults.end_stop.end=sideways"], "allowed: extend, retract"),
        (["faults.cell_spikes.enabled=true", "faults.cell_spikes.rate_hz=-1"], "rate_hz=-1"),
        (["comm=true", "comm.timeout_s=0.005"], "comm.timeout_s=0.005"),
        (["faults.encoder_glitch.enabled=true", "faults.encoder_glitch.duration_s=0"], "duration_s=0"),
        (["faults.no_such_fault.enabled=true"], "faults.no_such_fault"),
    ],
)
def test_bad_fault_settings_are_one_line_naming_the_key(overrides, key):
    with pytest.raises(config.ConfigError) as err:
        config.compose(["task=sine", *overrides])
    assert key in str(err.value) and "\n" not in str(err.value)
