"""Soak: many learning trials of each rig under random valid overrides, in one study per rig.

For each rig, ``--conditions`` sets of overrides are drawn at random (a fixed
seed: reproducible) from physically sensible ranges — object stiffness, loop
gain, supply pressure, the task's amplitude and frequency, the learning
phase's length, communication and message loss, the safety rule, load-cell
noise, and one scheduled fault of a random kind at a random time — each
checked by the config's own validation (a draw it rejects is drawn again).
Every condition runs ``--trials`` trials, as one study (``hydromj.study``'s
blocks, workers, resume). The script then checks every trial: all metrics
finite, runaways and interventions counted, no crash, and writes
``soak.json`` and ``soak.md`` (one row per rig) to ``--outdir``.

Usage::

    python scripts/soak.py                                  # 4 rigs x 40 conditions x 25 trials
    python scripts/soak.py --rigs simulation --conditions 4 --trials 5 --outdir /tmp/soak
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from hydromj import config as config_mod
from hydromj import faults as faults_mod
from hydromj import montecarlo

RIGS = {
    "simulation": ["rig=simulation", "task=sine"],
    "experimental": ["rig=experimental", "task=sine_rig"],
    "chain3": ["rig=chain", "rig.n_rams=3", "task=sine"],
    "two_arms": ["rig=two_arms", "task=carry"],
}


def draw(rng: np.random.Generator, rig: str) -> dict[str, object]:
    """One random set of overrides (values, not yet validated)."""
    arms = rig == "two_arms"
    values: dict[str, object] = {
        "object.stiffness": float(np.round(np.exp(rng.uniform(np.log(1000.0), np.log(6000.0))), 1)),
        "control.kp": float(np.round(rng.uniform(150.0, 400.0), 1)),
        "hydraulics.supply_pressure": float(np.round(rng.uniform(0.8, 1.15) * (10.0e6 if arms else 6.9e6), -3)),
        "task.frequency_hz": float(np.round(rng.uniform(0.1, 0.4), 3)),
        "task.amplitude": float(np.round(rng.uniform(0.03, 0.15 if arms else 0.2), 3)),
        "task.learn_s": float(rng.choice([10.0, 20.0, 30.0])),
        "comm.enabled": bool(rng.random() < 0.5),
        "learn.safety": str(rng.choice(["rollback", "reinit", "none"], p=[0.6, 0.3, 0.1])),
        "sensors.load_cell_noise": float(np.round(rng.choice([0.0, rng.uniform(0.0, 0.5)]), 3)),
    }
    if values["comm.enabled"]:
        values["comm.drop_prob"] = float(np.round(rng.uniform(0.0, 0.5), 2))
    kinds = [k for k in faults_mod.FAULT_KINDS if values["comm.enabled"] or k not in faults_mod.COMM_KINDS]
    kind = str(rng.choice(kinds + ["none"] * 3))
    if kind != "none":
        learn_end = 10.0 + float(values["task.learn_s"])
        values[f"faults.{kind}.enabled"] = True
        values[f"faults.{kind}.start_s"] = float(np.round(rng.uniform(10.0, learn_end + 5.0), 2))
        n = 6 if arms and kind in faults_mod.CYLINDER_KINDS else (3 if rig == "chain3" else 2)
        values[f"faults.{kind}.ram"] = int(rng.integers(1, n + 1))
    return values


def conditions_for(rig: str, n: int, seed: int) -> dict[str, dict[str, object]]:
    """``n`` validated random conditions for ``rig``."""
    rng = np.random.default_rng([seed, sorted(RIGS).index(rig)])
    out: dict[str, dict[str, object]] = {}
    rejected = 0
    while len(out) < n:
        values = draw(rng, rig)
        overrides = [f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in values.items()]
        try:
            config_mod.compose([*RIGS[rig], *overrides])
        except config_mod.ConfigError:
            rejected += 1
            continue
        out[f"c{len(out):03d}"] = values
    print(f"{rig}: {n} conditions drawn ({rejected} draws rejected by validation)", file=sys.stderr)
    return out


def soak(rig: str, n_conditions: int, trials: int, outdir: Path, seed: int, workers: int) -> dict:
    """Run one rig's soak study and check its trials."""
    cfg = config_mod.compose(
        [
            *RIGS[rig],
            f"trials={trials}",
            f"study.block_trials={trials}",
            f"study.workers={workers}",
            "study.name=soak",
            "study.figure=table",
            f"seed={seed}",
        ],
        "study_app",
    )
    cfg = OmegaConf.to_container(cfg)
    cfg["study"]["conditions"] = conditions_for(rig, n_conditions, seed)
    cfg = OmegaConf.create(cfg)
    montecarlo.validate_study(cfg)
    start = time.perf_counter()
    crash = None
    try:
        summary = montecarlo.run_study(cfg, outdir / rig)
    except Exception as exc:  # a crash is a finding, reported
        summary, crash = None, f"{type(exc).__name__}: {exc}"
    wall = time.perf_counter() - start
    row = {"rig": rig, "conditions": n_conditions, "trials": n_conditions * trials, "wall_s": wall, "crash": crash}
    if summary is None:
        return row
    nonfinite = 0
    keys_checked = 0
    for cond in summary["conditions"]:
        for key, values in cond["per_trial"].items():
            if key.endswith(("c1", "sharing", "runaway_time_s")) or key == "rms_reduction_pct":
                continue  # NaN is how these say "not defined" (no corrections, no runaway)
            arr = np.asarray([np.nan if v is None else v for v in np.ravel(np.asarray(values, dtype=object))], float)
            nonfinite += int((~np.isfinite(arr)).sum())
            keys_checked += 1
    per = lambda key: [v for c in summary["conditions"] for v in c["per_trial"].get(key, [])]  # noqa: E731
    rms = np.asarray(per("exploit.internal_rms_force_N"), float)
    base = np.asarray(per("baseline.internal_rms_force_N"), float)
    row.update(
        {
            "nonfinite_values": nonfinite,
            "metric_columns_checked": keys_checked,
            "runaways": int(np.sum(per("runaway"))),
            "interventions": int(np.sum(per("reinits"))),
            "nonfinite_resets": int(np.sum(per("nonfinite_resets"))),
            "comm_timeouts": int(np.sum(per("comm_timeouts"))),
            "faults_scheduled": sum(
                1
                for v in cfg.study.conditions.values()
                for k in v
                if k.startswith("faults.") and k.endswith(".enabled")
            ),
            "exploit_rms_median_N": float(np.median(rms)),
            "baseline_rms_median_N": float(np.median(base)),
            "reduction_median_pct": float(np.median(100 * (1 - rms / base))),
        }
    )
    return row


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", default=",".join(RIGS), help=f"comma-separated, of {', '.join(RIGS)}")
    parser.add_argument("--conditions", type=int, default=40)
    parser.add_argument("--trials", type=int, default=25, help="trials per condition")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--outdir", type=Path, default=Path("outputs/soak"))
    args = parser.parse_args(argv)
    rigs = [r.strip() for r in args.rigs.split(",") if r.strip()]
    bad = [r for r in rigs if r not in RIGS]
    if bad:
        print(f"error: --rigs {bad[0]}: allowed: {', '.join(RIGS)}", file=sys.stderr)
        return 2
    rows = []
    for rig in rigs:
        row = soak(rig, args.conditions, args.trials, args.outdir, args.seed, args.workers)
        print(json.dumps(row), file=sys.stderr)
        rows.append(row)
    args.outdir.mkdir(parents=True, exist_ok=True)
    (args.outdir / "soak.json").write_text(json.dumps(rows, indent=1))
    lines = [
        "| rig | trials (conditions) | crashes | non-finite values | runaways | interventions | non-finite resets "
        "| faults scheduled | exploit rms median [N] (baseline) | wall |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["crash"]:
            lines.append(
                f"| {r['rig']} | {r['trials']} ({r['conditions']}) | 1: {r['crash']} | | | | | | | "
                f"{r['wall_s']:.0f} s |"
            )
            continue
        lines.append(
            f"| {r['rig']} | {r['trials']} ({r['conditions']}) | 0 | {r['nonfinite_values']} | {r['runaways']} "
            f"| {r['interventions']} | {r['nonfinite_resets']} | {r['faults_scheduled']} "
            f"| {r['exploit_rms_median_N']:.3f} ({r['baseline_rms_median_N']:.2f}) | {r['wall_s']:.0f} s |"
        )
    (args.outdir / "soak.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if all(not r["crash"] and r.get("nonfinite_values", 1) == 0 for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
