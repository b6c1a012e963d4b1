"""The three validations of ``python -m hydromj.identify`` (docs/identification.md's tables).

* **recovery**: recordings hydromj makes of the experimental rig's twin on the
  chirp (``task=chirp``) with hidden parameter values *drawn* per seed, through
  realistic sensors (load-cell noise and ADC inside the run, encoder positions
  quantised to 25 um, pressure transducers with 20 kPa of noise); the fit must
  return the identifiable values within the stated tolerances and flag the
  parameters the recording cannot tell apart (the discharge coefficient against
  the two spool gains: the flow gain is their product);
* **mismatch**: recordings with an effect the fitted model leaves out (seal
  friction, piston-seal leakage, a laminar orifice region, a pump that sags);
  the fit must predict the held-out end better than the unfitted defaults, and
  its residuals must show what is missing: freeing the missing key cuts them;
* **peer**: a recording of a cylinder on a mass and spring made by another
  simulator, Exudyn's ``HydraulicActuatorSimple`` (its chambers, orifices and
  mass; the P loop and the spool run in its pre-step function), with known
  parameters; hydromj's fitted bulk modulus, orifice coefficient and piston
  areas must match Exudyn's.

Usage::

    python scripts/identify_validation.py                 # all three tables (~5 min)
    python scripts/identify_validation.py recovery --seeds 3
    python scripts/identify_validation.py finer           # the step's share: a recording at a tenth of the step

``tests/test_identify.py`` runs each at reduced sizes through the functions here.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hydromj import config
from hydromj.identify import fit as fit_mod
from hydromj.identify.app import IdentifyConfig
from hydromj.identify.parameters import Candidate, FreeParameter
from hydromj.identify.recording import Recording, load
from hydromj.identify.replay import Replay
from hydromj.identify.run import Identification, identify

RIG = ["rig=experimental", "task=chirp"]
SENSORS = ["sensors.load_cell_noise=0.2", "sensors.load_cell_resolution=0.05"]
"""The recordings' load cells: 0.2 N of white noise per sample and a 0.05 N ADC, inside the run (before the filter)."""
ENCODER_M = 2.5e-5
"""Logged positions are quantised to the experimental rig's encoder counts [m]."""
PRESSURE_NOISE_PA = 2.0e4
"""White noise of the logged pressures [Pa]."""
SIGMAS = ["identify.sigma_position_m=7.2e-6", "identify.sigma_load_cell_N=0.05", "identify.sigma_pressure_Pa=2e4"]
"""Each signal's sigma: the logged noise (25 um / sqrt(12) for the encoder; the filtered load-cell noise)."""

HIDDEN: dict[str, tuple[str, float, float]] = {
    "rig.cylinders.ram1_cylinder.spool_gain": ("log", 4.06e-5, 1.5),
    "rig.cylinders.ram2_cylinder.spool_gain": ("log", 2.64e-5, 1.5),
    "hydraulics.bulk_modulus": ("log", 689e6, 2.0),
    "hydraulics.coulomb_friction": ("uniform", 10.0, 80.0),
    "sensors.load_cell_filter_rad_s": ("log", 25.0, 1.6),
}
"""Each hidden parameter: drawn log-uniformly within [value / f, value x f], or uniformly in [low, high]."""
FIT = [*[k for k in HIDDEN if k != "hydraulics.coulomb_friction"], "hydraulics.coulomb_friction:0:200"]
CONFOUNDED = "hydraulics.discharge_coefficient:0.3:1"
"""Added to the fit in the second recovery: it scales both valves' flow exactly as the two spool gains do."""
TOLERANCE = 0.05
"""Recovery: an identified parameter within 5 % of its hidden value (relative; the friction within 5 % of 80 N)."""


def draw_hidden(seed: int) -> dict[str, float]:
    """The hidden values of recording ``seed`` (drawn, not chosen)."""
    rng = np.random.default_rng(np.random.SeedSequence((seed, 25)))
    out = {}
    for key, (kind, a, b) in HIDDEN.items():
        u = rng.uniform(-1.0, 1.0) if kind == "log" else rng.uniform(0.0, 1.0)
        out[key] = a * b**u if kind == "log" else a + (b - a) * u
    return out


def record(overrides: Sequence[str], folder: Path, seconds: float) -> Path:
    """A ``learn=false`` chirp run of the twin with ``overrides``; returns its ``recording.mcap``."""
    from hydromj.train import main as train

    out = folder / "run"
    args = [*RIG, *SENSORS, "learn=false", f"task.baseline_s={seconds}", "record.rate_hz=200", f"outdir={out}"]
    with contextlib.redirect_stdout(io.StringIO()):
        status = train([*args, *overrides])
    if status != 0:
        raise RuntimeError(f"recording with {overrides} failed ({status})")
    return out / "recording.mcap"


def logged(path: Path, seed: int) -> Recording:
    """The recording as its sensors log it: positions quantised to the encoder, pressures with noise."""
    rec = load(path, n_rams=2, cylinders=["ram1_cylinder", "ram2_cylinder"])
    return rec.with_noise(
        position_m=0.0, load_cell_N=0.0, pressure_Pa=PRESSURE_NOISE_PA, position_resolution_m=ENCODER_M, seed=seed
    )


def fit_recording(rec: Recording, params: Sequence[str], extra: Sequence[str] = ()) -> Identification:
    """``identify`` on the twin's config, fitting ``params``."""
    config.register("identify_app", IdentifyConfig)
    overrides = [*RIG, *SENSORS, *SIGMAS, f"identify.params=[{','.join(params)}]", *extra]
    run = config.load(overrides, "identify_app")
    assert run.rig is not None
    return identify(run.cfg, run.rig, rec, progress=False, log=lambda line: None)


def recovery(seeds: Sequence[int], seconds: float = 20.0, **fit_options: Any) -> list[dict[str, Any]]:
    """One row per (seed, parameter, fit): truth, fitted, sd, error, identified. The half-step check is off unless
    asked for (``half_step_evaluations``): the recordings are hydromj's at the fit's own step."""
    extra = [f"identify.{k}={v}" for k, v in {"half_step_evaluations": 0, **fit_options}.items()]
    rows = []
    for seed in seeds:
        hidden = draw_hidden(seed)
        with tempfile.TemporaryDirectory() as tmp:
            rec = logged(record([f"{k}={v!r}" for k, v in hidden.items()], Path(tmp), seconds), seed)
        for fit_name, params in (("5 keys", FIT), ("with C_v", [*FIT, CONFOUNDED])):
            found = fit_recording(rec, params, extra)
            truth = {**hidden, CONFOUNDED.split(":")[0]: 0.6}
            for row in found.result.table():
                value, true = row["value"], truth[row["key"].split(":")[0]]
                scale = 80.0 if "friction" in row["key"] else abs(true)
                rows.append(
                    {
                        "seed": seed,
                        "fit": fit_name,
                        "key": row["key"],
                        "truth": true,
                        "fitted": value,
                        "sd": row["sd"],
                        "error": (value - true) / scale,
                        "z": (value - true) / row["sd"] if row["sd"] > 0 and math.isfinite(row["sd"]) else math.nan,
                        "identified": row["identified"],
                        "reason": row["reason"],
                        "wall_s": found.result.wall_s,
                        "evaluations": found.result.evaluations,
                        "held_out": found.validation["held_out"]["fitted"],
                    }
                )
    return rows


MISMATCH: dict[str, tuple[list[str], str | None]] = {
    "seal friction (60 N)": (["hydraulics.coulomb_friction=60"], "hydraulics.coulomb_friction:0:200"),
    "piston-seal leakage": (["hydraulics.internal_leakage=5e-12"], "hydraulics.internal_leakage:0:2e-11"),
    "laminar orifice (20 bar)": (["hydraulics.laminar_pressure=2e6"], "hydraulics.laminar_pressure:2e4:5e6"),
    "pump sags (6 L/min)": (
        ["supply.pump_flow=1e-4", "supply.accumulator_volume=2e-4", "supply.accumulator_precharge=5e6"],
        None,
    ),
}
"""Each case: what the recording has that the fit leaves out, and the key that would model it (None: no
fittable key: the power unit is not a cylinder parameter)."""
MISMATCH_FIT = [k for k in FIT if "friction" not in k]


def mismatch(cases: Sequence[str], seconds: float = 20.0, **fit_options: Any) -> list[dict[str, Any]]:
    """One row per case: held-out rms per signal of the defaults, the fit, and the fit with the missing key (the
    half-step check off unless asked for, as in :func:`recovery`)."""
    extra = [f"identify.{k}={v}" for k, v in {"half_step_evaluations": 0, **fit_options}.items()]
    rows = []
    for seed, case in enumerate(cases):
        effect, missing = MISMATCH[case]
        with tempfile.TemporaryDirectory() as tmp:
            rec = logged(record(effect, Path(tmp), seconds), seed)
        found = fit_recording(rec, MISMATCH_FIT, extra)
        freed = fit_recording(rec, [*MISMATCH_FIT, missing], extra) if missing else None
        rows.append(
            {
                "case": case,
                "start": found.validation["held_out"]["start"],
                "fitted": found.validation["held_out"]["fitted"],
                "with_missing": None if freed is None else freed.validation["held_out"]["fitted"],
                "missing_key": missing,
                "missing_value": None if freed is None else float(freed.result.value[-1]),
                "missing_identified": None if freed is None else bool(freed.result.identified[-1]),
                "missing_reason": None if freed is None else freed.result.reasons[-1],
                "missing_truth": float(effect[0].split("=")[1]),
                "signature": signature(found),
                "sigma": found.sigma,
                "wall_s": found.result.wall_s,
            }
        )
    return rows


def signature(found: Identification) -> dict[str, tuple[float, float]]:
    """Per signal, the fitted machine's held-out residual: (rms, mean) in units of its sigma. A signal whose rms
    stays well above 1 holds what the model misses; a mean far from 0 is a bias (a sagging supply lowers
    every pressure)."""
    out = {}
    for name, (t, values) in found.observed.items():
        assert found.split_s is not None
        held = t >= found.split_s
        residual = (found.predicted["fitted"][name] - values)[held] / found.sigma[name]
        out[name] = (float(np.sqrt(np.mean(residual**2))), float(np.mean(residual)))
    return out


# ------------------------------------------------------------------ a finer step's recording: the step's share
FINER_KEY = "rig.cylinders.ram2_cylinder.spool_natural_frequency"
FINER_TRUTH = 660.0
"""Ram 2's spool natural frequency [rad/s] in the finer-step recording (the twin's is 502.655)."""
FINER_DT = 1.25e-4
"""The finer recording's physics step [s]: a tenth of the twin's 1.25 ms, which the fit uses."""


def finer_step(seconds: float = 6.0, params: Sequence[str] = (FINER_KEY,), **fit_options: Any) -> list[dict[str, Any]]:
    """The twin recorded at ``FINER_DT`` with ram 2's spool at ``FINER_TRUTH``, fitted at the twin's step with the
    half-step check: one row per key (truth where known, fitted, at half the step, noise sd, sd, flag)."""
    # Its pressures are logged at its own periods' last samples, a finer step before each period's end: not
    # where the fit's run loop reads them (a coarser step before it), so only positions and load cells compare.
    options = {"population": 8, "max_evaluations": 15, "drop_off_period_pressures": "true", **fit_options}
    extra = [f"identify.{k}={v}" for k, v in options.items()]
    with tempfile.TemporaryDirectory() as tmp:
        rec = logged(record([f"{FINER_KEY}={FINER_TRUTH}", f"sim.dt={FINER_DT}"], Path(tmp), seconds), 0)
    found = fit_recording(rec, params, extra)
    return [
        {
            "key": row["key"],
            "truth": FINER_TRUTH if row["key"] == FINER_KEY else math.nan,
            "fitted": row["value"],
            "half_step": row["value_half_step"],
            "noise_sd": row["noise_sd"],
            "sd": row["sd"],
            "flag": "identified" if row["identified"] else row["reason"],
        }
        for row in found.result.table()
    ]


# ------------------------------------------------------------------ the peer: Exudyn's hydraulic actuator
PEER_FIT = ("bulk_modulus", "discharge_coefficient", "piston_area", "annulus_area")
PEER_DT = 2.5e-4
"""hydromj's physics step for the peer [s]: stable over the whole box of bounds (its control period is 2 ms)."""
PEER_TOLERANCE = 0.001
"""Peer: each fitted value within 0.1 % of Exudyn's at hydromj's 0.25 and 0.125 ms steps (measured <= 0.015 %
and <= 0.032 %, the fit's floor; with the first-order coupling they were 0.8-1.2 % and 0.4-0.6 %)."""
PEER_EXUDYN_STEP = 5.0e-5
"""Exudyn's RK4 step [s]; its P loop and spool are updated every step."""


def peer_recording(seconds: float = 4.0, sample_hz: float = 500.0):
    """Exudyn's recording of the peer cylinder on a chirp, and the rig it was made with.

    The cylinder of ``scripts/peer_exudyn.py`` (Table 1, 10 kg, 350 N s/m, 10 kN/m spring) with its
    own P loop u = K_p (ref - y) (clipped at +/- max_command) and a second-order spool
    x_v'' = omega^2 (k_v u - x_v) - 2 zeta omega x_v', advanced in the pre-step function by RK4 with
    u held; Exudyn integrates the chambers and the mass. The reference is a 5 mm chirp from 0.5 to
    12 Hz about the start stroke. Logged: reference, stroke, the cylinder force A1 P1 - A2 P2 (the
    load cell) and both pressures at ``sample_hz``.
    """
    import exudyn
    from exudyn import itemInterface as exi
    from peer_exudyn import Rig, build_exudyn, solve_rk4, spool_scale

    from hydromj.reference import chirp

    rig = Rig()
    prm = rig.parameters
    scale = spool_scale(prm)
    plan = lambda t: chirp(  # noqa: E731
        np.atleast_1d(t),
        amplitude=0.005,
        sweep_start_hz=0.5,
        sweep_end_hz=12.0,
        baseline_s=seconds,
        offsets=[rig.start_stroke],
    )[:, 0]
    load = rig.static_load()
    total = prm.supply_pressure + prm.return_pressure
    p1 = (prm.annulus_area * total + load) / (prm.piston_area + prm.annulus_area)  # balanced, A1 P1 - A2 P2 = load
    system, mbs, node, chambers, actuator = build_exudyn(rig, (p1, total - p1))
    spool = np.zeros(2)
    w, zeta = prm.spool_natural_frequency, prm.spool_damping_ratio

    def spool_rate(s: np.ndarray, target: float) -> np.ndarray:
        return np.array([s[1], w * w * (target - s[0]) - 2.0 * zeta * w * s[1]])

    def pre_step(mbs, t: float) -> bool:  # t: the end of the step about to be taken
        y = mbs.GetNodeOutput(node, exudyn.OutputVariableType.Position)[0]
        u = float(
            np.clip(prm.proportional_gain * (plan(t - PEER_EXUDYN_STEP)[0] - y), -prm.max_command, prm.max_command)
        )
        h, target = PEER_EXUDYN_STEP, prm.spool_gain * u
        k1 = spool_rate(spool, target)
        k2 = spool_rate(spool + 0.5 * h * k1, target)
        k3 = spool_rate(spool + 0.5 * h * k2, target)
        k4 = spool_rate(spool + h * k3, target)
        spool[:] = spool + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        mbs.SetObjectParameter(actuator, "valveOpening0", spool[0] / scale)
        mbs.SetObjectParameter(actuator, "valveOpening1", -spool[0] / scale)
        return True

    mbs.SetPreStepUserFunction(pre_step)
    sensors = [
        mbs.AddSensor(
            exi.SensorNode(
                nodeNumber=chambers, storeInternal=True, outputVariableType=exudyn.OutputVariableType.Coordinates
            )
        ),
        mbs.AddSensor(
            exi.SensorNode(nodeNumber=node, storeInternal=True, outputVariableType=exudyn.OutputVariableType.Position)
        ),
    ]
    solve_rk4(mbs, seconds, PEER_EXUDYN_STEP)
    t = np.arange(int(round(seconds * sample_hz)) + 1) / sample_hz
    index = np.rint(t / PEER_EXUDYN_STEP).astype(np.int64)
    stroke = mbs.GetSensorStoredData(sensors[1])[index, 1]
    chambers_log = mbs.GetSensorStoredData(sensors[0])
    force = prm.piston_area * chambers_log[index, 1] - prm.annulus_area * chambers_log[index, 2]
    # The pressures where the run loop reads them: a control period's last sample, one physics step before its end.
    pressure_t = np.r_[0.0, t[1:] - PEER_DT]
    pressure = chambers_log[np.rint(pressure_t / PEER_EXUDYN_STEP).astype(np.int64), 1:3]
    rec = Recording(
        t=t,
        reference=plan(t)[:, None],
        correction=np.zeros((t.size, 1)),
        position=stroke[:, None],
        load_cell=force[:, None],
        pressure_t=pressure_t,
        pressure=pressure[:, None, :],
        source="exudyn",
    )
    return rec, rig


def peer_model(rig):
    """hydromj's side: the peer's MJCF as a one-cylinder rig (``hydromj.rig.RigDescription``)."""
    import mujoco
    from peer_exudyn import ACTUATOR, mjcf

    from hydromj.hydraulics.cylinder import Cylinder, ForceProbe, make_force_actuators
    from hydromj.rig import LinearKinematics, RigDescription

    spec = mujoco.MjSpec.from_string(mjcf(rig, PEER_DT))
    make_force_actuators(spec, [ACTUATOR])
    return RigDescription(
        name="peer",
        spec=spec,
        cylinders=(Cylinder(ACTUATOR, rig.parameters),),
        load_cells=(ForceProbe("cylinder force", ((ACTUATOR, 1.0),)),),
        springs=(),
        spring_tendons=(),
        kinematics=LinearKinematics(base_x=np.zeros(1), direction=np.ones(1), qpos_index=(0,), nq=1),
        home=np.array([rig.start_stroke]),
        cell_springs=(1,),
    )


def peer(seconds: float = 4.0, factor: float = 1.5, **fit_options: Any) -> dict[str, Any]:
    """Fit the peer's bulk modulus, discharge coefficient and areas, each started ``factor`` off its value."""
    rec, rig = peer_recording(seconds)
    model = peer_model(rig)
    cfg = config.compose([f"sim.dt={PEER_DT}", "learn.rate_hz=500", "task.baseline_s=1"])
    truth = rig.parameters
    start = [getattr(truth, f) * (factor if i % 2 == 0 else 1.0 / factor) for i, f in enumerate(PEER_FIT)]
    bounds = {"discharge_coefficient": (0.2, 1.0)}  # an orifice passes at most its ideal flow
    free = tuple(
        FreeParameter(f"hydraulics.{f}", s, *bounds.get(f, (getattr(truth, f) / 2.0, getattr(truth, f) * 2.0)), f)
        for f, s in zip(PEER_FIT, start)
    )

    def machine(values: np.ndarray) -> Candidate:
        return Candidate((dataclasses.replace(truth, **dict(zip(PEER_FIT, map(float, values)))),), None)

    replay = Replay(cfg, model, rec)
    split = 0.75 * rec.duration_s
    observed = replay.observed(split)
    sigma = {"position": 1e-5, "load_cell": 5.0, "pressure": 2e4}
    signals = fit_mod.Signals({k: observed[k][1] for k in sigma}, sigma)
    result = fit_mod.fit(free, machine, lambda m: replay.predict(m, until_s=split), signals, **fit_options)
    rows = [
        {
            "key": p.key,
            "exudyn": getattr(truth, p.field or ""),
            "start": s,
            "fitted": v,
            "sd": result.sd(i),
            "error": v / getattr(truth, p.field or "") - 1.0,
            "identified": bool(result.identified[i]),
        }
        for i, (p, s, v) in enumerate(zip(free, start, result.value))
    ]
    both = replay.predict([machine(result.start), machine(result.value)])
    every = replay.observed()
    held = {
        machine_name: {
            k: float(np.sqrt(np.mean((both.signal(k)[b] - every[k][1])[every[k][0] >= split] ** 2))) for k in sigma
        }
        for b, machine_name in enumerate(("start", "fitted"))
    }
    return {"rows": rows, "held_out": held, "wall_s": result.wall_s, "evaluations": result.evaluations}


# ------------------------------------------------------------------ tables
def _g(v: float, digits: int = 4) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def recovery_table(rows: Sequence[dict[str, Any]]) -> str:
    out = ["| seed | fit | key | hidden | fitted | sd | error | identified |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        flag = "yes" if r["identified"] else f"no: {r['reason']}"
        out.append(
            f"| {r['seed']} | {r['fit']} | {r['key'].split(':')[0]} | {_g(r['truth'])} | {_g(r['fitted'])} | "
            f"{_g(r['sd'], 2)} | {100 * r['error']:+.2f} % | {flag} |"
        )
    return "\n".join(out)


def mismatch_table(rows: Sequence[dict[str, Any]]) -> str:
    out = [
        "| recording has | signal | defaults | fitted | fitted: rms, mean / sigma | fitted + missing key |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        for i, name in enumerate(r["fitted"]):
            freed = "-" if r["with_missing"] is None else _g(r["with_missing"][name], 3)
            case = r["case"] if i == 0 else ""
            rms, mean = r["signature"][name]
            start, fitted = _g(r["start"][name], 3), _g(r["fitted"][name], 3)
            out.append(f"| {case} | {name} | {start} | {fitted} | {rms:.1f}, {mean:+.1f} | {freed} |")
        if r["missing_key"]:
            flag = "identified" if r["missing_identified"] else f"not identified: {r['missing_reason']}"
            out.append(
                f"| | {r['missing_key'].split(':')[0]} fitted | | | | {_g(r['missing_value'], 3)} "
                f"(true {_g(r['missing_truth'], 3)}; {flag}) |"
            )
    return "\n".join(out)


def peer_table(result: dict[str, Any]) -> str:
    out = ["| key | Exudyn | start | fitted | sd | error |", "|---|---|---|---|---|---|"]
    for r in result["rows"]:
        out.append(
            f"| {r['key']} | {_g(r['exudyn'])} | {_g(r['start'])} | {_g(r['fitted'])} | {_g(r['sd'], 2)} | "
            f"{100 * r['error']:+.3f} % |"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("which", nargs="*", default=["recovery", "mismatch", "peer"])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args(argv)
    for which in args.which:
        began = time.perf_counter()
        if which == "recovery":
            print(recovery_table(recovery(range(args.seeds))))
        elif which == "mismatch":
            print(mismatch_table(mismatch(list(MISMATCH))))
        elif which == "finer":
            for params in (
                (FINER_KEY,),
                (FINER_KEY, "rig.cylinders.ram2_cylinder.spool_gain", "hydraulics.bulk_modulus"),
            ):
                for r in finer_step(params=params):
                    print(
                        f"| {r['key']} | {_g(r['truth'])} | {_g(r['fitted'])} | {_g(r['half_step'])} | "
                        f"{_g(r['noise_sd'], 2)} | {_g(r['sd'], 2)} | {r['flag']} |"
                    )
        elif which == "peer":
            global PEER_DT
            for step in (2.5e-4, 1.25e-4):
                PEER_DT = step
                result = peer()
                print(f"hydromj's step {1e3 * step:g} ms:")
                print(peer_table(result))
                print(f"held out rms: {result['held_out']}; fit {result['wall_s']:.1f} s, {result['evaluations']} sims")
        print(f"[{which}: {time.perf_counter() - began:.0f} s]\n", flush=True)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))  # peer_exudyn beside this script
    sys.exit(main())
