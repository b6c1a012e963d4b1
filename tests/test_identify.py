"""System identification (``python -m hydromj.identify``): replay, fit, uncertainty, the three validations.

Reasoning the tests rest on, independent of the fit:

* a recording hydromj made, replayed with the parameters it was made with,
  must come back exactly (same run loop, same numbers): the replay's alignment
  of samples, corrections and pressures is tested against that, not against a
  tolerance;
* B rigs of one batch with their own parameters must equal B separate runs;
* the flow gain of the paper's valve is C_v w k_v sqrt(2 / rho): a recording
  cannot tell the discharge coefficient from the two spool gains, and moving
  along ln C_v = -ln k_v1 = -ln k_v2 leaves every sample unchanged, so a fit
  that frees all three must flag them, and the others must still be recovered;
* a peer simulator (Exudyn) of a cylinder with known parameters: the fitted
  values must approach the peer's as hydromj's step shrinks.

The validations run at reduced sizes here (10 s recordings, smaller screens);
``python scripts/identify_validation.py`` gives the full tables of
docs/identification.md.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from support import paper_rig, reset_at

from hydromj import config
from hydromj.errors import ConfigError
from hydromj.hydraulics.parameters import CylinderParameters
from hydromj.identify.app import IdentifyConfig
from hydromj.identify.recording import load, write_csv
from hydromj.identify.replay import Replay
from hydromj.reference import chirp
from hydromj.sensors import LoadCellFilter

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _load_script(name: str) -> types.ModuleType:
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


validation = _load_script("identify_validation")
TWIN = ["ram1_cylinder", "ram2_cylinder"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    return env


def _run(module: str, args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture(scope="module")
def twin_recording(tmp_path_factory) -> Path:
    """A 10 s chirp of the experimental twin with drawn hidden values (seed 0), its sensors' noise inside."""
    folder = tmp_path_factory.mktemp("twin")
    hidden = validation.draw_hidden(0)
    path = validation.record([f"{k}={v!r}" for k, v in hidden.items()], folder, 10.0)
    return path


# ------------------------------------------------------------------ pieces
def test_the_chirp_sweeps_linearly_from_its_start_to_its_end_frequency():
    """Instantaneous frequency (phase slope / 2 pi, from the zero crossings) rises linearly, then holds."""
    t = np.arange(0.0, 14.0, 1e-5)
    x = chirp(t, amplitude=0.01, sweep_start_hz=1.0, sweep_end_hz=5.0, baseline_s=10.0, offsets=[0.3, 0.4])
    assert np.allclose(x[:, 1] - x[:, 0], 0.1) and x[0, 0] == pytest.approx(0.3)
    wave = np.sin(np.arcsin(np.clip((x[:, 0] - 0.3) / 0.01, -1, 1)))  # the sweep without its offset
    positive = wave[1:] > 0
    crossings = t[1:][1:][positive[1:] != positive[:-1]]
    mid = 0.5 * (crossings[1:] + crossings[:-1])
    frequency = 0.5 / np.diff(crossings)  # half a period between crossings
    sweep = mid < 9.5
    expected = 1.0 + 4.0 * mid[sweep] / 10.0
    assert np.abs(frequency[sweep] - expected).max() < 0.02
    assert np.abs(frequency[mid > 10.5] - 5.0).max() < 1e-3  # held at the end frequency, phase continuous


def test_the_autocorrelation_time_of_white_and_ar1_residuals():
    """White noise: 1. AR(1) with coefficient phi: (1 + phi) / (1 - phi) = 9 at phi = 0.8, here summed up to the
    first lag below 0.05 (lag 14: 1 + 2 sum_{k<14} 0.8^k = 8.56)."""
    from hydromj.identify.fit import autocorrelation_time

    rng = np.random.default_rng(1)
    white = rng.standard_normal(200_000)
    assert autocorrelation_time(white) == pytest.approx(1.0, abs=0.05)
    ar = np.empty_like(white)
    ar[0] = white[0]
    for i in range(1, ar.size):
        ar[i] = 0.8 * ar[i - 1] + white[i]
    assert autocorrelation_time(ar) == pytest.approx(1.0 + 2.0 * sum(0.8**k for k in range(1, 14)), rel=0.04)


def test_per_rig_load_cell_poles_equal_separate_filters():
    rng = np.random.default_rng(0)
    samples = rng.standard_normal((500, 3))
    together = LoadCellFilter(np.array([10.0, 25.0, 60.0]), 1e-3, 3)(samples)
    for b, pole in enumerate((10.0, 25.0, 60.0)):
        alone = LoadCellFilter(pole, 1e-3, 1)(samples[:, b : b + 1])
        assert np.array_equal(together[:, b], alone[:, 0])


def test_each_rig_of_a_batch_runs_its_own_cylinders_as_a_separate_run_would():
    """Rig b with use_parameters(...)[b] is bit-identical to a one-rig model built with those parameters."""
    from hydromj.simulator import RigSimulator

    machines = [
        [CylinderParameters(), CylinderParameters(spool_gain=3e-5)],
        [CylinderParameters(bulk_modulus=4e8, coulomb_friction=30.0), CylinderParameters(laminar_pressure=2e5)],
    ]
    built = [CylinderParameters(coulomb_friction=30.0), CylinderParameters(laminar_pressure=2e5)]  # friction wired
    batch = RigSimulator(paper_rig(parameters=built), 2, timestep=1e-3)
    batch.hydraulics.use_parameters(machines)
    reset_at(batch, [0.24, 0.36])
    refs = np.broadcast_to(batch.hydraulics.strokes(batch.data) + 0.02, (200, 2, 2))
    cells, strokes, _ = batch.step(refs)
    for b, machine in enumerate(machines):
        alone = RigSimulator(paper_rig(parameters=machine), 1, timestep=1e-3)
        reset_at(alone, [0.24, 0.36])
        c, s, _ = alone.step(refs[:, b : b + 1])
        assert np.array_equal(c[:, 0], cells[:, b]) and np.array_equal(s[:, 0], strokes[:, b])
    with pytest.raises(ValueError, match="friction"):
        RigSimulator(paper_rig(), 1, timestep=1e-3).hydraulics.use_parameters([[built[0], CylinderParameters()]])
    with pytest.raises(ValueError, match="need 2 rigs"):
        batch.hydraulics.use_parameters(machines[:1])
    with pytest.raises(ValueError, match="discharge_coefficient"):
        batch.hydraulics.use_parameters([machines[0], [CylinderParameters(discharge_coefficient=2.0)] * 2])


def test_a_recording_round_trips_through_the_csv_layout(twin_recording, tmp_path):
    rec = load(twin_recording, n_rams=2, cylinders=TWIN)
    assert rec.t[0] == 0.0 and rec.has_pressures and rec.pressure.shape[1:] == (2, 2)
    write_csv(rec, tmp_path / "log.csv", TWIN)
    back = load(tmp_path / "log.csv", n_rams=2, cylinders=TWIN)
    for field in ("t", "reference", "correction", "position", "load_cell", "pressure_t", "pressure"):
        assert np.array_equal(getattr(back, field), getattr(rec, field)), field


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t_s,ram1_reference_m\n0,0.1\n", "no column ram1_position_m"),
        ("", "empty file"),
        (
            "t_s,ram1_reference_m,ram1_position_m,ram1_load_cell_N,ram2_reference_m,ram2_position_m,"
            "ram2_load_cell_N\n" + "".join(f"{t},0,0,0,0,0,0\n" for t in [0, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
            "times must increase",
        ),
        (
            "t_s,ram1_reference_m,ram1_position_m,ram1_load_cell_N,ram2_reference_m,ram2_position_m,"
            "ram2_load_cell_N\n0,x,0,0,0,0,0\n",
            "line 2: ram1_reference_m=.x. is not a number",
        ),
    ],
)
def test_a_bad_csv_is_refused_naming_the_recording(tmp_path, content, message):
    path = tmp_path / "log.csv"
    path.write_text(content)
    with pytest.raises(ConfigError, match=message) as info:
        load(path, n_rams=2, cylinders=TWIN)
    assert str(info.value).startswith(f"recording={path}")


def test_a_replay_with_the_recorded_parameters_gives_the_recording_back(tmp_path):
    """A learning run (corrections held per period, filtered load cells, encoder slip, pressures) recorded at every
    physics step and replayed through the same run loop: every sample equals what was recorded (JSON keeps
    floats exactly)."""
    from hydromj.train import main as train

    out = tmp_path / "run"
    args = [
        "rig=experimental",
        "task=sine_rig",
        "task.baseline_s=0.5",
        "task.learn_s=1.0",
        "task.exploit_s=0.5",
        "record.rate_hz=800",
        f"outdir={out}",
    ]
    assert train(args) == 0
    run = config.load(args)
    rec = load(out / "recording.mcap", n_rams=2, cylinders=TWIN)
    assert np.abs(rec.correction).max() > 1e-4  # the learners did move the references
    replay = Replay(run.cfg, run.rig, rec)
    machine = validation_candidates(run.cfg)
    prediction = replay.predict([machine])
    observed = replay.observed()
    for name in ("position", "load_cell", "pressure"):
        assert observed[name][1].shape[0] > 100, name
        assert np.allclose(prediction.signal(name)[0], observed[name][1], rtol=1e-12, atol=1e-12), name


def validation_candidates(cfg):
    from hydromj.identify.parameters import ConfigCandidates

    candidates = ConfigCandidates(cfg, ["sensors.load_cell_filter_rad_s"], 2.0)
    return candidates(candidates.start)


# ------------------------------------------------------------------ the three validations
def test_recovery_of_drawn_hidden_values_and_the_flow_gain_flagged(twin_recording):
    """Seed 0's hidden values, through noisy, quantised sensors: the five keys within the stated tolerance;
    freeing C_v too flags it and both spool gains (the flow gain is their product) and keeps the rest."""
    hidden = validation.draw_hidden(0)
    rec = validation.logged(twin_recording, 0)
    # The recording is hydromj's at the fit's own step: the step's discretisation is part of its truth, so the
    # half-step check (which flags the bulk modulus and friction here) is off; the noise's share is tested.
    fast = ["identify.population=16", "identify.max_evaluations=20", "identify.half_step_evaluations=0"]
    found = validation.fit_recording(rec, validation.FIT, fast)
    assert found.result.converged
    for row in found.result.table():
        key = row["key"].split(":")[0]
        scale = 80.0 if "friction" in key else hidden[key]
        assert row["identified"], row
        assert abs(row["value"] - hidden[key]) <= validation.TOLERANCE * scale, row
        assert abs(row["value"] - hidden[key]) <= 4.0 * row["sd"], row  # the stated uncertainty covers the truth
    assert found.validation["held_out"]["fitted"]["position"] < 3 * found.sigma["position"]
    confounded = validation.fit_recording(rec, [*validation.FIT, validation.CONFOUNDED], fast)
    flags = {row["key"].split(":")[0]: row["identified"] for row in confounded.result.table()}
    reasons = {row["key"].split(":")[0]: row["reason"] for row in confounded.result.table()}
    gains = ["rig.cylinders.ram1_cylinder.spool_gain", "rig.cylinders.ram2_cylinder.spool_gain"]
    assert not any(flags[k] for k in [*gains, "hydraulics.discharge_coefficient"]), flags
    assert all(reasons[k].startswith("not seen by the recording") for k in gains), reasons  # the simulated check
    assert all(flags[k] for k in ("hydraulics.bulk_modulus", "sensors.load_cell_filter_rad_s")), flags
    products = [confounded.result.value[i] * confounded.result.value[-1] for i in (0, 1)]
    assert products == pytest.approx([hidden[k] * 0.6 for k in gains], rel=0.01)  # what the recording does fix


def test_a_fit_missing_an_effect_still_predicts_better_and_its_residuals_show_it(tmp_path):
    """Seal friction in the recording, none in the fitted model: the fit beats the defaults on the held-out end,
    its position residual stays well above the encoder's noise, and freeing the friction cuts it to the noise."""
    rows = validation.mismatch(
        ["seal friction (60 N)"], seconds=10.0, population=16, max_evaluations=20, half_step_evaluations=0
    )
    row = rows[0]
    for name in ("position", "load_cell"):
        assert row["fitted"][name] < row["start"][name], (name, row)
    assert row["signature"]["position"][0] > 2.0, row["signature"]  # rms / sigma: structure left
    assert row["with_missing"]["position"] < 0.5 * row["fitted"]["position"], row
    assert row["with_missing"]["position"] < 1.5 * row["sigma"]["position"], row
    assert row["missing_value"] == pytest.approx(60.0, rel=0.05)


def test_the_fitted_values_match_the_exudyn_peers_at_either_step():
    """Fitted to Exudyn's recording of the peer cylinder, every value within 0.1 % of Exudyn's at 0.25 and
    0.125 ms (measured <= 0.015 % and <= 0.032 %: at the fit's floor, no longer shrinking with the step; with
    the first-order coupling they were 0.8-1.2 % and 0.4-0.6 %, halving with it)."""
    pytest.importorskip("exudyn")
    _load_script("peer_exudyn")
    for step in (2.5e-4, 1.25e-4):
        validation.PEER_DT = step
        result = validation.peer(seconds=2.0, population=8, max_evaluations=15)
        errors = np.array([abs(r["error"]) for r in result["rows"]])
        assert all(r["identified"] for r in result["rows"]), result["rows"]
        assert errors.max() < validation.PEER_TOLERANCE, (step, errors)


# ------------------------------------------------------------------ the command
def test_the_command_has_help_and_cfg_job(twin_recording, tmp_path):
    helped = _run("hydromj.identify", ["--help"], cwd=tmp_path)
    assert helped.returncode == 0 and "identify.params=" in helped.stdout and "recording=" in helped.stdout
    args = ["rig=experimental", "task=chirp", f"recording={twin_recording}", "identify.params=[control.kp]"]
    shown = _run("hydromj.identify", [*args, "identify.population=5", "--cfg", "job"], cwd=tmp_path)
    assert shown.returncode == 0, shown.stderr
    assert "population: 5" in shown.stdout and "- control.kp" in shown.stdout
    assert list(tmp_path.iterdir()) == []  # ran nothing, wrote nothing


def test_the_command_fits_writes_and_a_later_run_loads_the_result(twin_recording, tmp_path):
    out = tmp_path / "fit"
    res = _run(
        "hydromj.identify",
        [
            f"recording={twin_recording}",
            "rig=experimental",
            "task=chirp",
            f"identify.params=[{','.join(validation.FIT)}]",
            *validation.SIGMAS,
            "identify.population=8",
            "identify.max_evaluations=15",
            f"outdir={out}",
        ],
        cwd=tmp_path,
    )
    assert res.returncode == 0, res.stderr
    assert {p.name for p in out.iterdir()} == {"identified.yaml", "identify.json", "identify.md", "identify.png"}
    summary = json.loads((out / "identify.json").read_text())
    fitted = {row["key"].split(":")[0]: row["value"] for row in summary["parameters"]}
    hidden = validation.draw_hidden(0)
    for key, value in fitted.items():
        assert abs(value - hidden[key]) <= validation.TOLERANCE * (80.0 if "friction" in key else hidden[key]), key
    assert set(summary["validation"]["held_out"]["fitted"]) == {"position", "load_cell", "pressure"}
    shown = _run(
        "hydromj.train",
        ["rig=experimental", "task=sine_rig", f"@{out / 'identified.yaml'}", "--cfg", "job"],
        cwd=tmp_path,
    )
    assert shown.returncode == 0, shown.stderr
    cfg = __import__("yaml").safe_load(shown.stdout)
    assert cfg["rig"]["cylinders"]["ram2_cylinder"]["spool_gain"] == fitted["rig.cylinders.ram2_cylinder.spool_gain"]
    assert cfg["sensors"]["load_cell_filter_rad_s"] == fitted["sensors.load_cell_filter_rad_s"]
    assert cfg["rig"]["cylinders"]["ram1_cylinder"]["spool_gain"] == fitted["rig.cylinders.ram1_cylinder.spool_gain"]
    assert cfg["hydraulics"]["coulomb_friction"] == fitted["hydraulics.coulomb_friction"]
    assert cfg["rig"]["cylinders"]["ram1_cylinder"]["stroke"] == 0.61  # the rest of the rig kept
    assert "warning" not in shown.stderr  # loaded at the step it was fitted under
    assert summary["fitted_under"] == {"sim.dt": 0.00125, "hydraulics.control_period": 0.0}
    assert all(math.isfinite(row["value_half_step"]) for row in summary["parameters"])  # the step's share checked
    finer = _run(
        "hydromj.train",
        ["rig=experimental", "task=sine_rig", f"@{out / 'identified.yaml'}", "sim.dt=0.000625", "--cfg", "job"],
        cwd=tmp_path,
    )
    assert finer.returncode == 0, finer.stderr  # it still runs, saying so in one line
    lines = finer.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: @") and "sim.dt=0.00125" in lines[0], finer.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["~recording"], "recording: required"),
        (["recording=/nonexistent.mcap"], "recording=/nonexistent.mcap: no such file"),
        (["recording=notes.txt"], "recording=notes.txt: allowed: a .mcap"),
        (["identify.params=[]"], "identify.params: empty"),
        (["identify.params=[object.stiffness]"], "identify.params: object.stiffness: cannot be fitted; allowed"),
        (["identify.params=[hydraulics.spool_gain]"], "hydraulics.spool_gain moves no cylinder of this rig"),
        (["identify.params=[hydraulics.discharge_coefficient]"], "up to 1.8: .*discharge_coefficient"),
        (["identify.params=[hydraulics.coulomb_friction]"], "is 0.0 in this config: give its bounds"),
        (["identify.params=[hydraulics.bulk_modulus:2e9:1e8]"], "0 <= LOWER < UPPER"),
        (["identify.params=[rig.cylinders.ram3_cylinder.spool_gain]"], "no cylinder ram3_cylinder"),
        (["identify.params=[hydraulics.bulk_modulus:1e8:1e11]"], "at the corner .*bulk_modulus=1e.11.*stable limit"),
        (["identify.signals=[force]"], "identify.signals=\\['force'\\]: allowed"),
        (["identify.holdout=0.9"], "identify.holdout=0.9: allowed: 0 to 0.75"),
        (["identify.step=0"], "identify.step=0.0: must be a finite number > 0"),
        (["identify.population=-1"], "identify.population=-1: allowed: 0 to 4096"),
        (
            ["rig=two_arms", "task=carry"],
            "rig.kind=arms: identification replays a recording of its machine; allowed: rams",
        ),
        (["@/nonexistent.yaml"], "@/nonexistent.yaml: no such file"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_key(tmp_path, twin_recording, args, message):
    import re

    base = [
        "rig=experimental",
        "task=chirp",
        f"recording={twin_recording}",
        "identify.params=[hydraulics.bulk_modulus]",
    ]
    if args == ["~recording"]:
        base, args = [a for a in base if not a.startswith("recording=")], []
    (tmp_path / "notes.txt").write_text("not a recording")
    res = _run("hydromj.identify", [*base, *args], cwd=tmp_path, timeout=120)
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert re.search(message, lines[0]), lines[0]
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]  # nothing written


def test_every_identify_key_takes_every_class_of_value_or_refuses_it_in_one_line(twin_recording):
    """Each ``identify.*`` leaf and ``recording`` with valid, zero, tiny, huge, negative, nan, inf, wrong-type and
    null values: it composes and passes the checks, or raises ConfigError in one line naming that key."""
    from hydromj.config.schema import Leaf  # noqa: F401  (the leaves are the schema's)
    from hydromj.identify import run as run_mod

    config.register("identify_app", IdentifyConfig)
    base = [
        f"recording={twin_recording}",
        "rig=experimental",
        "task=chirp",
        "identify.params=[hydraulics.bulk_modulus]",
    ]
    keys = [f"identify.{f.name}" for f in dataclasses.fields(IdentifyConfig().identify)] + ["recording"]
    values = ["0", "1e-300", "1e300", "-1", "nan", "inf", "abc", "null", "[1,2]"]
    for key in keys:
        for value in values:
            try:
                run = config.load([*base, f"{key}={value}"], "identify_app")
                run_mod.check(run.cfg)
            except ConfigError as exc:
                text = str(exc)
                assert "\n" not in text, (key, value, text)
                assert key.split(".")[-1] in text or key in text or "recording" in text, (key, value, text)


def test_an_at_file_expands_to_overrides_in_its_place_and_refuses_what_it_cannot_be(tmp_path):
    from hydromj.cli import expand_files

    good = tmp_path / "good.yaml"
    good.write_text(
        "control.kp: 200.5\nlearn.enabled: false\nimperfections.start_skew_s: [0.0, 0.02]\n"
        "sensors.load_cell_filter_rad_s: null\n"
    )
    assert expand_files(["rig=experimental", f"@{good}", "control.kp=10"]) == [
        "rig=experimental",
        "control.kp=200.5",
        "learn.enabled=false",
        "imperfections.start_skew_s=[0.0,0.02]",
        "sensors.load_cell_filter_rad_s=null",
        "control.kp=10",
    ]
    assert config.compose(expand_files([f"@{good}", "control.kp=10"])).control.kp == 10.0  # the later one wins
    nested = tmp_path / "nested.yaml"
    nested.write_text("control:\n  kp: 3\n")
    for path, message in ((nested, "a flat mapping"), (tmp_path / "absent.yaml", "no such file")):
        with pytest.raises(ConfigError, match=message):
            expand_files([f"@{path}"])
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="not a mapping"):
        expand_files([f"@{listed}"])


# ------------------------------------------------------------------ the fit's machinery on closed forms (issue 35)
# A first-order lag y' = w (u - y), u = sin(omega t), y(0) = 0, has the closed form
#   y = w / (w^2 + omega^2) (w sin(omega t) - omega cos(omega t) + omega exp(-w t));
# a model integrating it by explicit Euler at step h, with the input read one step late (a loop acting on the last
# step's sample), is first order in h and blows up for w h > 2. Fitted to the closed form, its w comes out high
# (63.4, 55.8, 52.7, 51.3 at h = 4, 2, 1, 0.5 ms for w = 50: the error halves with h).
LAG_W, LAG_OMEGA, LAG_SIGMA = 50.0, 30.0, 1e-3
LAG_T = np.arange(0.0, 1.0, 4e-3)  # samples [s]


def _lag_exact(w: float, t: np.ndarray) -> np.ndarray:
    return (
        w
        / (w * w + LAG_OMEGA**2)
        * (w * np.sin(LAG_OMEGA * t) - LAG_OMEGA * np.cos(LAG_OMEGA * t) + LAG_OMEGA * np.exp(-w * t))
    )


def _lag_euler(w: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(y (B, samples), diverged (B,))`` of explicit Euler at step ``h`` for each pole ``w`` (B,)."""
    n = int(round(LAG_T[-1] / h)) + 1
    y = np.zeros((w.size, n))
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n - 1):
            y[:, k + 1] = y[:, k] + h * w * (np.sin(LAG_OMEGA * max(k - 1, 0) * h) - y[:, k])
    picks = np.rint(LAG_T / h).astype(int)
    diverged = ~np.isfinite(y).all(axis=1) | (np.abs(y).max(axis=1) > 1e6)
    out = y[:, picks]
    out[diverged] = 0.0  # a stand-in's rows, as the replay gives them
    return out, diverged


def _prediction(values: np.ndarray, diverged: np.ndarray):
    from hydromj.identify.replay import Prediction

    empty = np.zeros((values.shape[0], 0, 0))
    return Prediction(position=values[:, :, None], load_cell=empty, pressure=empty, diverged=diverged)


def _lag_problem(h: float, lower: float, upper: float, start: float):
    """The lag's fit: (free, machine, predict at step h, signals, predict at step x) on a noisy closed-form record."""
    from hydromj.identify.fit import Signals
    from hydromj.identify.parameters import Candidate, FreeParameter

    rng = np.random.default_rng(3)
    observed = _lag_exact(LAG_W, LAG_T) + LAG_SIGMA * rng.standard_normal(LAG_T.size)
    free = (FreeParameter("lag.w", start, lower, upper, None),)
    machine = lambda values: Candidate((), float(values[0]))  # noqa: E731  (the pole rides as the filter's)

    def at_step(step: float):
        return lambda machines: _prediction(*_lag_euler(np.array([m.load_cell_pole for m in machines]), step))

    signals = Signals({"position": observed[:, None]}, {"position": LAG_SIGMA})
    return free, machine, at_step(h), signals, at_step


def test_the_step_share_of_a_first_order_scheme_is_twice_its_move_at_half_the_step():
    """Euler at w h = 0.2 fitted to the closed form: w comes out 27 % high, 5 of its 5 % sds (confidently wrong);
    refit at h / 2, twice its move is its actual error within 25 % (first order), the sd with the step's share
    covers the truth, and the key is flagged step-sensitive, not identified."""
    from hydromj.identify import fit as fit_mod
    from hydromj.identify import step_share

    h = 0.2 / LAG_W
    free, machine, predict, signals, at_step = _lag_problem(h, LAG_W / 3, LAG_W * 3, LAG_W * 1.4)
    result = fit_mod.fit(free, machine, predict, signals, population=8, max_evaluations=20)
    error = result.value[0] / LAG_W - 1.0
    assert result.identified[0] and error > 0.2 and math.log(1 + error) > 4 * result.sd_z[0], (
        result.value,
        result.sd_z,
    )
    checked = step_share.step_check(result, machine, at_step(h / 2), signals, h / 2, max_evaluations=5)
    z_error = math.log(result.value[0] / LAG_W)
    assert fit_mod.STEP_BIAS_FACTOR * checked.step_shift_z[0] == pytest.approx(z_error, rel=0.25)
    assert abs(z_error) < 2.0 * checked.sd_z[0] < 4.0 * abs(z_error)  # the truth inside, the sd not inflated
    assert checked.noise_sd_z[0] == result.sd_z[0]
    assert not checked.identified[0] and checked.reasons[0].startswith("step-sensitive: "), checked.reasons
    assert checked.evaluations > result.evaluations and checked.half_step_s == h / 2
    row = checked.table()[0]
    assert row["value_half_step"] == pytest.approx(result.value[0] * math.exp(-checked.step_shift_z[0]))
    assert row["step_bias"] == pytest.approx(result.value[0] * 2.0 * checked.step_shift_z[0])


def test_a_candidate_that_diverged_explains_nothing():
    """A quarter of the box (w h > 2) blows up: those candidates must lose to every other, or the screen would
    start the refinement there and stop at once (no residual moves around a stand-in's rows)."""
    from hydromj.identify import fit as fit_mod

    h = 0.2 / LAG_W
    free, machine, predict, signals, _ = _lag_problem(h, LAG_W / 3, LAG_W * 30, LAG_W * 1.4)
    assert _lag_euler(np.array([LAG_W * 12, LAG_W * 8]), h)[1].tolist() == [True, False]
    result = fit_mod.fit(free, machine, predict, signals, population=16, max_evaluations=20)
    safe = fit_mod.fit(*_lag_problem(h, LAG_W / 3, LAG_W * 3, LAG_W * 1.4)[:4], population=8, max_evaluations=20)
    assert result.value[0] * h < 2.0 and result.value[0] == pytest.approx(safe.value[0], rel=1e-3), result.value
    assert result.loss == pytest.approx(safe.loss, rel=1e-3)  # the optimum of a box that never diverges


def test_the_refinement_starts_from_the_screens_best_point():
    """A sinusoid's frequency: the loss has a local minimum every cycle of mismatch, and the start sits 1.3
    cycles off. The screen lands in the true basin; Gauss-Newton from the start would stop in another."""
    from hydromj.identify import fit as fit_mod
    from hydromj.identify.fit import Signals
    from hydromj.identify.parameters import Candidate, FreeParameter

    t = np.linspace(0.0, 1.0, 400)
    true = 2 * np.pi * 3.0
    observed = np.sin(true * t)[:, None]
    free = (FreeParameter("wave.frequency", 1.45 * true, true / 1.6, true * 1.6, None),)

    def predict(machines):
        f = np.array([m.load_cell_pole for m in machines])
        return _prediction(np.sin(f[:, None] * t[None]), np.zeros(f.size, dtype=bool))

    machine = lambda values: Candidate((), float(values[0]))  # noqa: E731
    signals = Signals({"position": observed}, {"position": 0.01})
    alone = fit_mod.fit(free, machine, predict, signals, population=0, max_evaluations=20)
    assert abs(alone.value[0] / true - 1.0) > 0.1  # from the start: another basin (what the screen is for)
    result = fit_mod.fit(free, machine, predict, signals, population=16, max_evaluations=20)
    assert result.value[0] == pytest.approx(true, rel=1e-4), (result.value, true)


def test_a_direction_flat_near_the_fit_but_rising_farther_out_is_seen_and_widened():
    """The direction check at alpha (loss rise 0.4 % of the fit's loss: below the blind threshold) and 3 alpha
    (a clear rise, a dead band's edge passed): seen, its variance divided by the near ratio; a direction that
    rises by less than 1 % at both (0.04 %, 0.36 %) is not seen (inf)."""
    from hydromj.identify.fit import BLIND_RISE, direction_check

    jac = np.array([[1.0], [0.0]])  # J^T J = 1: alpha = sqrt(loss) = 0.1
    loss_fit, cov = 0.01, np.array([[1e-3]])
    near = 0.004 * loss_fit / (2 * 0.1**2)  # the rise at +/- alpha sums to 0.4 % of the loss

    def losses(kappa: float, slope: float = near):
        def rise(points: np.ndarray) -> np.ndarray:
            d = np.abs(points[:, 0] - 0.5)
            return loss_fit + slope * d**2 + kappa * np.clip(d - 0.15, 0.0, None) ** 2

        return rise

    low, high = np.array([-5.0]), np.array([5.0])
    out, ratio = direction_check(jac, cov, np.array([0.5]), loss_fit, low, high, losses(1.0))
    assert 0.004 < BLIND_RISE
    assert ratio[0] == pytest.approx(0.004 * loss_fit / (2 * 0.1**2), rel=1e-9)
    assert out[0, 0] == pytest.approx(cov[0, 0] / ratio[0], rel=1e-9)
    flat, ratio = direction_check(jac, cov, np.array([0.5]), loss_fit, low, high, losses(0.0, near / 10))
    assert ratio[0] == 0.0 and np.isinf(flat[0, 0])


def _result(values, sd_z, free, identified=None, reasons=None):
    from hydromj.identify.fit import FitResult

    n = len(values)
    return FitResult(
        free=tuple(free),
        start=np.array(values, dtype=float),
        value=np.array(values, dtype=float),
        sd_z=np.array(sd_z, dtype=float),
        correlation=np.eye(n),
        identified=np.array([True] * n if identified is None else identified),
        reasons=[""] * n if reasons is None else list(reasons),
        loss_start=1.0,
        loss=1.0,
        evaluations=3,
        rigs=9,
        wall_s=0.1,
        history=[1.0],
    )


def test_the_step_share_widens_every_sd_and_flags_what_moves_beyond_the_noise():
    """sd = sqrt(noise^2 + (2 move)^2) in z; flagged step-sensitive only past 2 noise sds and 1 %; other flags and
    not-seen parameters kept."""
    from hydromj.identify.fit import FreeParameter
    from hydromj.identify.step_share import with_step_bias

    free = [
        FreeParameter("a.moves", 100.0, 10.0, 1000.0, None),  # 5 % against a 0.1 % noise sd: flagged
        FreeParameter("b.little", 100.0, 10.0, 1000.0, None),  # 0.5 %, 50 noise sds: under the 1 % floor
        FreeParameter("c.noisy", 100.0, 10.0, 1000.0, None),  # 1.5 % against 1 %: within 2 noise sds
        FreeParameter("d.linear", 40.0, 0.0, 200.0, None),  # z = value / 200: moves 0.03, noise 0.001
        FreeParameter("e.blind", 1.0, 0.5, 2.0, None),  # not seen: kept as it was
        FreeParameter("f.wide", 100.0, 10.0, 1000.0, None),  # 2.5 % against 1.26 %: sd 5.2 % >= max_sd 5 %
    ]
    z_fit = np.array([math.log(100.0)] * 3 + [40.0 / 200.0, 0.0, math.log(100.0)])
    shift = np.array([0.05, 0.005, 0.015, 0.03, 0.2, 0.025])
    noise = np.array([0.001, 1e-4, 0.01, 0.001, np.inf, 0.0126])
    before = _result([100.0, 100.0, 100.0, 40.0, 1.0, 100.0], noise, free, reasons=[""] * 4 + ["not seen by x"] + [""])
    before.identified[4] = False
    after = with_step_bias(before, z_fit - shift, 5e-4, max_sd=0.05)
    assert after.sd_z[:4] == pytest.approx(np.hypot(noise[:4], 2.0 * shift[:4]), rel=1e-12)
    assert after.identified.tolist() == [False, True, True, False, False, False], after.reasons
    assert after.reasons[0].startswith("step-sensitive: +5.1 % from sim.dt=0.001 s to 0.0005 s, 50 noise sds")
    assert after.reasons[3].startswith("step-sensitive: +6 from sim.dt=0.001 s"), after.reasons[3]
    assert after.reasons[4] == "not seen by x" and np.isinf(after.sd_z[4])
    assert after.reasons[5].startswith("sd 0.052 >= 0.05 in ln value"), after.reasons[5]
    assert after.sd(1) == pytest.approx(100.0 * math.hypot(1e-4, 0.01))
    assert after.step_shift_z == pytest.approx(shift) and after.noise_sd_z.tolist()[:4] == noise[:4].tolist()


def test_identified_yaml_names_the_step_it_was_fitted_under_and_another_step_warns_in_one_line(tmp_path):
    from hydromj.cli import expand_files, step_warnings
    from hydromj.identify.fit import FreeParameter
    from hydromj.identify.report import identified_yaml

    free = [FreeParameter("rig.cylinders.ram2_cylinder.spool_natural_frequency", 500.0, 100.0, 2000.0, None)]
    path = tmp_path / "identified.yaml"
    path.write_text(
        identified_yaml(_result([612.5], [0.01], free), {"sim.dt": 0.00125, "hydraulics.control_period": 0.0})
    )
    assert "# fitted under: sim.dt=0.00125 hydraulics.control_period=0.0\n" in path.read_text()
    assert expand_files([f"@{path}"]) == ["rig.cylinders.ram2_cylinder.spool_natural_frequency=612.5"]  # a comment
    same = config.compose(["rig=experimental", "task=chirp"])
    assert step_warnings([f"@{path}"], same) == []
    for override, named in (
        ("sim.dt=0.000625", "sim.dt=0.00125, this run has sim.dt=0.000625"),
        ("hydraulics.control_period=0.0025", "hydraulics.control_period=0, this run has"),
    ):
        other = config.compose(["rig=experimental", "task=chirp", override])
        lines = step_warnings(["rig=experimental", f"@{path}", override], other)
        assert len(lines) == 1 and "\n" not in lines[0] and lines[0].startswith(f"@{path} was fitted at "), lines
        assert named in lines[0], lines[0]


def test_a_recording_at_a_finer_step_gives_no_confidently_wrong_spool():
    """The issue's outside recording, made by hydromj itself at sim.dt 0.125 ms with ram 2's spool at 660 rad/s,
    fitted at the twin's 1.25 ms: the spool's lag absorbs the step (measured before the half-step check: 553
    rad/s at a 2.3 % sd, identified). It must come out within 5 % of the truth or not flagged identified, and its
    stated sd (the step's share in) must cover the truth."""
    (row,) = validation.finer_step(seconds=4.0, max_evaluations=10)
    assert row["flag"] == "identified" or row["flag"].startswith("step-sensitive"), row
    assert row["flag"] != "identified" or abs(row["fitted"] / row["truth"] - 1.0) < validation.TOLERANCE, row
    assert abs(row["fitted"] - row["truth"]) < 3.0 * row["sd"], row
    assert row["half_step"] == pytest.approx(row["truth"], rel=0.1), row  # halving the step closes the gap


# ------------------------------------------------------------------ recordings checked like inputs, usable bounds
REST = (0.485, 0.705)
"""The experimental twin's rams at rest [m] (where its recordings start)."""


def _synthetic_rows(rate_hz: float = 800.0, seconds: float = 2.0, top_hz: float = 2.0, pressure_every: int = 10):
    """A CSV table of the twin: a 0.2 -> ``top_hz`` chirp of 4 mm about the rest positions, positions lagging it
    by 20 ms from rest, zero load cells, pressures on every ``pressure_every``-th row, those whose time plus one
    row is a multiple of ``pressure_every`` rows (0: none; 800 Hz and 10: at the 80 Hz periods' last samples,
    a sim.dt of 1.25 ms before each period's end); ``(header, rows)``."""
    t = np.arange(int(round(seconds * rate_hz)) + 1) / rate_hz
    phase = 2 * np.pi * (0.2 * t + (top_hz - 0.2) * t**2 / (2 * seconds))
    header = ["t_s"]
    columns = [t]
    for k, rest in enumerate(REST, start=1):
        reference = rest + 0.004 * np.sin(phase)
        position = np.interp(t - 0.02, t, reference)  # left of 0: the first reference (at rest)
        header += [f"ram{k}_reference_m", f"ram{k}_position_m", f"ram{k}_load_cell_N"]
        columns += [reference, position, np.zeros_like(t)]
    table = np.stack(columns, axis=1)
    rows = [[repr(float(v)) for v in row] for row in table]
    if pressure_every:
        header += [f"{c}_{side}_pressure_Pa" for c in TWIN for side in ("cap", "rod")]
        for i, row in enumerate(rows):
            row += ["3e6", "2e6", "3e6", "2e6"] if (i + 1) % pressure_every == 0 else ["", "", "", ""]
    return header, rows


def _write(path: Path, header, rows) -> Path:
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n")
    return path


def _case(name: str):
    """``(header, rows)`` of each refused recording (issue 35's list)."""
    header, rows = _synthetic_rows()
    if name == "nan rows":
        for row in rows[100:150]:
            row[1:] = ["nan"] * (len(row) - 1)
    elif name == "empty rows":
        for row in rows[100:103]:
            row[1:] = [""] * (len(row) - 1)
    elif name == "aliased":
        header, rows = _synthetic_rows(rate_hz=20.0, seconds=4.0, top_hz=9.0, pressure_every=0)
    elif name == "milliseconds":
        for row in rows:
            row[0] = repr(float(row[0]) * 1000)
    elif name == "epoch":
        for row in rows:
            row[0] = repr(float(row[0]) + 1.7e9)
    elif name == "not at rest":
        header, rows = _synthetic_rows(seconds=4.0)
        rows = rows[800:]
        for row in rows:
            row[0] = repr(float(row[0]) - 1.0)
    elif name == "moving start":
        for k in (2, 5):  # the positions' columns: at the reference first, 1 mm off the next sample
            rows[1][k] = repr(float(rows[0][k]) + 1e-3)
    elif name == "ragged":
        rows[3] = rows[3][:-1]
    elif name == "header only":
        rows = []
    elif name == "partial row":
        rows[7][2] = ""
    elif name == "pressures between periods":
        header, rows = _synthetic_rows(pressure_every=4)  # 200 Hz: 4 in 5 of them off the 80 Hz periods' last samples
    return header, rows


RECORDING_CASES = [
    (
        "nan rows",
        "line 102: ram1_reference_m='nan' is not finite; .*identify.drop_nonfinite_rows=true drops the 50 rows",
    ),
    ("empty rows", "line 102: no sample: every cell but t_s is empty; .*identify.drop_nonfinite_rows=true"),
    (
        "aliased",
        "ram1_reference_m: 99 % of its velocity's power lies below 9.\\d* Hz, but it was sampled at 20 Hz; "
        "allowed: at least 10 x",
    ),
    (
        "milliseconds",
        "t_s: samples 1.25 s apart \\(median\\) over 2000 s; allowed: at most 0.05 s apart .*milliseconds",
    ),
    ("epoch", "line 2: t_s=1700000000.0 at the first sample; allowed: 0 .*identify.shift_time_origin=true"),
    (
        "not at rest",
        "line 2: ram1_position_m is [-+]\\d.*m from ram1_reference_m at the first sample; allowed: within 5 "
        "identify.sigma_position_m",
    ),
    ("moving start", "line 3: ram1_position_m moved 0.001.* m over the first interval"),
    ("ragged", "line 5: 10 fields; the header \\(line 1\\) has 11"),
    ("header only", "no samples: the file holds only its header \\(line 1\\)"),
    ("partial row", "line 9: ram1_position_m is empty but ram1_reference_m is not; a row holds all the ram columns"),
    (
        "pressures between periods",
        "line 5: a pressure sample at t=0.00375 s is not at a control period's last sample "
        "\\(learn.rate_hz=80: every 0.0125 s.*320 of 400 pressure samples are not.*drop_off_period_pressures=true "
        "compares the 80",
    ),
]


@pytest.mark.parametrize(("case", "message"), RECORDING_CASES, ids=[c for c, _ in RECORDING_CASES])
def test_a_bad_recording_exits_2_with_one_line_naming_its_line_or_column(tmp_path, capsys, case, message):
    """Each of issue 35's recordings: exit 2, one line naming the file's line, column or key and what is allowed,
    nothing written (run in process: the refusal comes before any simulation)."""
    import re

    from hydromj.identify.app import main
    from hydromj.identify.recording import check_replay

    path = _write(tmp_path / "log.csv", *_case(case))
    with pytest.raises(ConfigError, match=message):  # first the library's checks (a miss fails fast here)
        rec = load(path, n_rams=2, cylinders=TWIN)
        check_replay(rec, dt=1.25e-3, rate_hz=80.0, sigma_position_m=1e-5)
    out = tmp_path / "fit"
    status = main(
        [
            "rig=experimental",
            "task=chirp",
            f"recording={path}",
            "identify.params=[control.kp]",
            "identify.population=2",
            "identify.max_evaluations=2",
            f"outdir={out}",
        ]
    )
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2, lines
    assert len(lines) == 1 and lines[0].startswith(f"error: recording={path}: "), lines
    assert re.search(message, lines[0]), lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]  # nothing written


def test_explicit_keys_accept_what_they_name_with_a_note(tmp_path):
    """identify.drop_nonfinite_rows drops exactly the bad rows, identify.shift_time_origin moves t to 0 from the
    first row, identify.drop_off_period_pressures keeps exactly the samples at the periods' ends."""
    from hydromj.identify.recording import check_replay

    clean = load(_write(tmp_path / "clean.csv", *_synthetic_rows()), n_rams=2, cylinders=TWIN)
    dropped = load(_write(tmp_path / "nan.csv", *_case("nan rows")), n_rams=2, cylinders=TWIN, drop_nonfinite_rows=True)
    keep = np.r_[0:100, 150 : clean.t.size]  # rows 100-149 of the table (lines 102-151) gone
    assert np.array_equal(dropped.t, clean.t[keep]) and np.array_equal(dropped.position, clean.position[keep])
    assert dropped.notes[0].startswith("recording: 50 rows with a non-finite cell or no sample dropped (lines 102-151")
    shifted = load(_write(tmp_path / "epoch.csv", *_case("epoch")), n_rams=2, cylinders=TWIN, shift_time_origin=True)
    assert shifted.t[0] == 0.0 and np.allclose(shifted.t, clean.t, atol=1e-6) and "shifted" in shifted.notes[0]
    assert np.allclose(shifted.pressure_t, clean.pressure_t, atol=1e-6)
    half = load(_write(tmp_path / "p.csv", *_case("pressures between periods")), n_rams=2, cylinders=TWIN)
    assert half.pressure_t.size == 400
    kept = check_replay(half, dt=1.25e-3, rate_hz=80.0, sigma_position_m=1e-5, drop_off_period_pressures=True)
    assert np.allclose(kept.pressure_t, np.arange(1, 81) * 0.025 - 1.25e-3)  # every 25 ms, at a period's last sample
    assert kept.notes[0].startswith("recording: 320 of 400 pressure samples dropped")


def _quick_fit(path: Path, out: Path, *extra: str) -> dict:
    """The twin's load-cell pole fitted to ``path`` in two batched simulations with ``extra`` keys; its
    ``identify.json``."""
    from hydromj.identify.app import main

    common = ["rig=experimental", "task=chirp", f"recording={path}", "identify.params=[sensors.load_cell_filter_rad_s]"]
    status = main([*common, "identify.population=2", "identify.max_evaluations=2", *extra, f"outdir={out}"])
    assert status == 0
    return json.loads((out / "identify.json").read_text())


def test_the_report_counts_the_samples_of_each_signal_it_compared(tmp_path):
    """A 2 s recording at 800 Hz (1601 ram samples) whose pressures (every 4th row, 400) fall 4 in 5 off the
    80 Hz periods' last samples, accepted with identify.drop_off_period_pressures: identify.md and identify.json say
    how many of each were recorded, fitted, held out and not compared."""
    path = _write(tmp_path / "log.csv", *_case("pressures between periods"))
    out = tmp_path / "fit"
    summary = _quick_fit(path, out, "identify.drop_off_period_pressures=true")
    samples = summary["samples"]
    assert samples["position"]["recorded"] == 1601 and samples["pressure"]["recorded"] == 400
    for name in ("position", "load_cell"):
        n = samples[name]
        # 1200 before the split at 1.5 s, and those of the period that covers it (12.5 ms: 10); 401 from 1.5 s on
        assert 1200 <= n["fitted"] <= 1210 and n["validated"] == 401 and n["not_compared"] == 0, n
    p = samples["pressure"]
    assert p["fitted"] + p["validated"] in (80, 81) and p["not_compared"] == 320, p  # one at the split in both
    assert any("320 of 400 pressure samples dropped" in note for note in summary["notes"])
    table = (out / "identify.md").read_text()
    assert "| position | 2 | 1601 |" in table and "| pressure | 4 | 400 |" in table


@pytest.mark.parametrize("window, fitted", [("1", 800), ("0", 1200), ("60", 1200)])
def test_a_long_recording_is_fitted_on_its_first_window_and_validated_on_the_rest(tmp_path, window, fitted):
    """identify.fit_window_s bounds the seconds the fit replays: on a 2 s recording at 800 Hz a 1 s window
    compares the first 800 ram samples (and those of the period at the split) in the fit and validates the rest,
    with a note; 0 (no limit) and a window longer than the fit part leave the held-out quarter as it was."""
    path = _write(tmp_path / "log.csv", *_synthetic_rows())
    summary = _quick_fit(path, tmp_path / "fit", "identify.half_step_evaluations=0", f"identify.fit_window_s={window}")
    n = summary["samples"]["position"]
    assert fitted <= n["fitted"] <= fitted + 10 and n["validated"] == 1601 - fitted and n["not_compared"] == 0, n
    windowed = [note for note in summary["notes"] if "identify.fit_window_s" in note]
    assert len(windowed) == (window == "1"), summary["notes"]
    if window == "1":
        assert "first 1 s of 2 s" in windowed[0] and "the rest is validated" in windowed[0]


def test_default_bounds_are_narrowed_to_the_stable_step_and_explicit_ones_refused_naming_sim_dt(twin_recording):
    """rig=simulation (sim.dt 1 ms): the bulk modulus' default x/÷ 3 reaches past the stable step; the upper bound
    becomes the widest stable one (stable at it, not 0.1 % past it), the lower one stays; bounds given past it are
    refused naming sim.dt."""
    from hydromj.identify import run as run_mod

    config.register("identify_app", IdentifyConfig)
    base = ["rig=simulation", f"recording={twin_recording}"]
    run = config.load([*base, "identify.params=[hydraulics.bulk_modulus]"], "identify_app")
    run_mod.check(run.cfg)  # accepted
    candidates, notes = run_mod.candidates_of(run.cfg, run.rig)
    p = candidates.free[0]
    value = float(run.cfg.hydraulics.bulk_modulus)
    assert p.lower == pytest.approx(value / 3) and value < p.upper < 3 * value
    limit = run_mod.stable_step(run.cfg, run.rig, candidates)
    assert limit(candidates([p.upper])) >= 1e-3 > limit(candidates([p.upper * 1.001]))
    assert "narrowed" in notes[0] and "sim.dt=0.001" in notes[0]
    explicit = config.load([*base, "identify.params=[hydraulics.bulk_modulus:1e8:1e10]"], "identify_app")
    with pytest.raises(
        ConfigError, match="stable limit is .* below sim.dt=0.001; narrow the bounds, or shorten sim.dt"
    ):
        run_mod.check(explicit.cfg)


def _one_key_fit(optimum_fraction: float):
    """A fit of one log-coordinate key in [0.5, 2] whose loss is least ``optimum_fraction`` of the bounds' range
    (in ln value) above the lower bound: a made-up linear response, no simulation."""
    from hydromj.identify import fit as fit_mod
    from hydromj.identify.parameters import FreeParameter
    from hydromj.identify.replay import Prediction

    p = FreeParameter("x", 1.0, 0.5, 2.0, None)
    best = float(np.exp(np.log(0.5) + optimum_fraction * np.log(4.0)))
    basis = np.sin(np.linspace(0, 20, 400))[:, None]
    noise = 1e-3 * np.random.default_rng(0).standard_normal(basis.shape)

    def predict(machines):
        x = np.array([float(m[0]) for m in machines])
        zeros = np.zeros((x.size, 400, 1))
        return Prediction(x[:, None, None] * basis[None], zeros, zeros[:, :0], np.zeros(x.size, dtype=bool))

    signals = fit_mod.Signals({"position": best * basis + noise}, {"position": 1e-3})
    return fit_mod.fit(
        [p], lambda v: v, predict, signals, population=0, max_evaluations=20, step=0.1, max_sd=0.1, seed=0
    )


def test_at_a_bound_is_judged_relative_to_the_bounds_range():
    """Stopped 0.2 % of the range from the lower bound: at a bound, not identified; 5 % from it: identified."""
    near = _one_key_fit(0.002)
    assert near.converged and near.value[0] == pytest.approx(np.exp(np.log(0.5) + 0.002 * np.log(4.0)), rel=1e-3)
    assert not near.identified[0] and near.reasons[0] == "at a bound"
    inside = _one_key_fit(0.05)
    assert inside.identified[0], inside.reasons


def _product_fit(b_true: float):
    """A fit of a in [0.5, 2.5] and b in [0.5, 1] to a b (the flow gain's C_v k_v) plus a faint 0.02 b of
    its own, truth a = 1.5: a made-up linear response, no simulation."""
    from hydromj.identify import fit as fit_mod
    from hydromj.identify.parameters import FreeParameter
    from hydromj.identify.replay import Prediction

    free = [FreeParameter("a", 1.0, 0.5, 2.5, None), FreeParameter("b", 0.8, 0.5, 1.0, None)]
    t = np.linspace(0, 20, 400)
    shape, own = np.sin(t)[:, None], np.cos(3 * t)[:, None]
    response = lambda a, b: a * b * shape + 0.02 * b * own  # noqa: E731
    noise = 1e-3 * np.random.default_rng(0).standard_normal(shape.shape)

    def predict(machines):
        out = np.stack([response(float(m[0]), float(m[1])) for m in machines])
        zeros = np.zeros_like(out)
        return Prediction(out, zeros, zeros[:, :, :0], np.zeros(len(machines), dtype=bool))

    signals = fit_mod.Signals({"position": response(1.5, b_true) + noise}, {"position": 1e-3})
    return fit_mod.fit(free, lambda v: v, predict, signals, population=0, max_evaluations=30, step=0.1, max_sd=0.1)


def test_a_value_tied_to_a_parameter_at_its_bound_is_not_identified():
    """b's truth (1.2) lies past its bound (1): the fit stops b there and puts a at 1.8 to keep a b; a's sd is
    the noise's (tiny), its correlation with b -1: a holds only for b = 1 and is not identified. With b's
    truth inside its bounds both are."""
    beyond = _product_fit(1.2)
    assert beyond.reasons[1] == "at a bound" and beyond.value[0] == pytest.approx(1.8, rel=0.01)
    assert not beyond.identified[0] and beyond.reasons[0].startswith("correlated with b (-1.00) at a bound")
    inside = _product_fit(0.9)
    assert inside.identified.all() and inside.value == pytest.approx([1.5, 0.9], rel=0.01), inside.reasons


def test_a_long_recordings_replay_keeps_only_the_samples_it_compares(tmp_path):
    """The replay's memory is what it compares, not every physics step: 8 rigs over 10 s sampled at 40 Hz
    (8,000 steps of 1.25 ms) allocate well under the whole run's steps."""
    import tracemalloc

    config.register("identify_app", IdentifyConfig)
    path = _write(tmp_path / "slow.csv", *_synthetic_rows(rate_hz=40.0, seconds=10.0, top_hz=0.5, pressure_every=0))
    run = config.load(
        ["rig=experimental", "task=chirp", f"recording={path}", "identify.params=[control.kp]"], "identify_app"
    )
    rec = load(path, n_rams=2, cylinders=TWIN)
    replay = Replay(run.cfg, run.rig, rec)
    machine = validation_candidates(run.cfg)
    replay.predict([machine] * 8, until_s=0.5)  # built and compiled outside the measurement
    tracemalloc.start()
    prediction = replay.predict([machine] * 8)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    whole_run = 2 * 8 * replay.n_periods * replay.n_sub * 2 * 8  # forces and positions of every step [bytes]
    assert prediction.position.shape == (8, 401, 2)
    assert peak < 0.25 * whole_run, (peak, whole_run)
