"""How long ``python -m hydromj.identify`` takes: a 20 s chirp of the experimental twin, 4 and 6 parameters.

Records ``task=chirp`` (20 s, 0.2-8 Hz) with hidden values off the config's, then runs the command as a user
does (its own process, the default screen and refinement) and prints each fit's wall time, the batched
simulations and rigs it ran, and how close it came. The issue's budget: <= 2 minutes for 4-6 parameters.

    python benchmarks/bench_identify.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HIDDEN = {
    "rig.cylinders.ram1_cylinder.spool_gain": 3.6e-5,
    "rig.cylinders.ram2_cylinder.spool_gain": 2.9e-5,
    "hydraulics.bulk_modulus": 9.0e8,
    "hydraulics.coulomb_friction": 35.0,
    "sensors.load_cell_filter_rad_s": 30.0,
    "hydraulics.internal_leakage": 5.0e-12,
}
"""The recording's values of the fitted keys (each fit's recording sets only its own; the rest stay the config's)."""
FITS = {
    "4 parameters": [
        "rig.cylinders.ram2_cylinder.spool_gain",
        "hydraulics.bulk_modulus",
        "hydraulics.coulomb_friction:0:200",
        "sensors.load_cell_filter_rad_s",
    ],
    "6 parameters": [
        "rig.cylinders.ram1_cylinder.spool_gain",
        "rig.cylinders.ram2_cylinder.spool_gain",
        "hydraulics.bulk_modulus",
        "hydraulics.coulomb_friction:0:200",
        "sensors.load_cell_filter_rad_s",
        "hydraulics.internal_leakage:0:2e-11",
    ],
}


def main() -> int:
    rig = ["rig=experimental", "task=chirp"]
    print("| fit | wall [s] (whole command) | fit [s] | batched sims | rigs | worst error | identified |")
    print("|---|---|---|---|---|---|---|")
    for name, params in FITS.items():
        keys = [p.split(":")[0] for p in params]
        with tempfile.TemporaryDirectory() as tmp:
            run, out = Path(tmp) / "run", Path(tmp) / "fit"
            record = [*rig, "learn=false", "record.rate_hz=200", f"outdir={run}", *[f"{k}={HIDDEN[k]!r}" for k in keys]]
            subprocess.run([sys.executable, "-m", "hydromj.train", *record], check=True, capture_output=True)
            fit = [
                *rig,
                f"recording={run / 'recording.mcap'}",
                f"identify.params=[{','.join(params)}]",
                f"outdir={out}",
            ]
            began = time.perf_counter()
            subprocess.run([sys.executable, "-m", "hydromj.identify", *fit], check=True, capture_output=True)
            wall = time.perf_counter() - began
            summary = json.loads((out / "identify.json").read_text())
        worst = max(abs(r["value"] / HIDDEN[r["key"]] - 1.0) for r in summary["parameters"])
        flags = sum(r["identified"] for r in summary["parameters"])
        print(
            f"| {name} | {wall:.1f} | {summary['fit_wall_s']:.1f} | {summary['evaluations']} | "
            f"{summary['rigs_simulated']} | {100 * worst:.2f} % | {flags} of {len(params)} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
