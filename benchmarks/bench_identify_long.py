"""A long recording's fit: 10 minutes logged at 1 kHz, the docs' 4 keys, its wall time and peak memory.

Records the experimental twin on ``task=chirp`` swept 0.2 -> 8 Hz over 10 minutes (``sim.dt`` 1 ms, control at
100 Hz so that a 1 kHz log lands on physics steps), with hidden values off the config's, the load cells' noise
inside the run, and the pressures' noise added to the log; writes it as a CSV (the outside layout, 600,000 rows),
then runs ``python -m hydromj.identify`` on it as a user does (its own process, every default: the fit replays
the recording's first ``identify.fit_window_s`` and validates the rest) and prints the command's wall time, its
peak resident memory and each key's error and flag. The issue's budget: <= 1 GB and <= 2 minutes.

    python benchmarks/bench_identify_long.py [--minutes 10]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HIDDEN = {
    "rig.cylinders.ram2_cylinder.spool_gain": 2.9e-5,
    "hydraulics.bulk_modulus": 9.0e8,
    "hydraulics.coulomb_friction": 35.0,
    "sensors.load_cell_filter_rad_s": 30.0,
}
"""The recording's values of the fitted keys (the config's: 2.64e-5, 6.89e8, 0, 25)."""
FIT = [
    "rig.cylinders.ram2_cylinder.spool_gain",
    "hydraulics.bulk_modulus",
    "hydraulics.coulomb_friction:0:200",
    "sensors.load_cell_filter_rad_s",
]
RIG = ["rig=experimental", "task=chirp", "sim.dt=0.001", "learn.rate_hz=100"]
NOISE = ["sensors.load_cell_noise=0.2", "sensors.load_cell_resolution=0.05"]
SIGMAS = ["identify.sigma_position_m=7.2e-6", "identify.sigma_load_cell_N=0.05", "identify.sigma_pressure_Pa=2e4"]
MEASURED = """
import resource, runpy, sys
sys.argv = ["hydromj.identify", *sys.argv[1:]]
try:
    runpy.run_module("hydromj.identify", run_name="__main__")
finally:
    print(f"peak_rss_kib={resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}", file=sys.stderr)
"""
"""The command in a process that reports its own peak resident memory (Linux: KiB) as it exits."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    args = parser.parse_args(argv)
    seconds = 60.0 * args.minutes
    from hydromj.identify.recording import load, write_csv

    with tempfile.TemporaryDirectory() as tmp:
        run, out, csv = Path(tmp) / "run", Path(tmp) / "fit", Path(tmp) / "long.csv"
        began = time.perf_counter()
        subprocess.run(
            [
                sys.executable, "-m", "hydromj.train", *RIG, *NOISE, "learn=false", "record.rate_hz=1000",
                f"task.baseline_s={seconds}", f"outdir={run}", *[f"{k}={v!r}" for k, v in HIDDEN.items()],
            ],
            check=True,
            capture_output=True,
        )  # fmt: skip
        cylinders = ["ram1_cylinder", "ram2_cylinder"]
        logged = load(run / "recording.mcap", n_rams=2, cylinders=cylinders).with_noise(
            position_m=0.0, load_cell_N=0.0, pressure_Pa=2e4, position_resolution_m=2.5e-5, seed=0
        )
        write_csv(logged, csv, cylinders)
        print(f"recorded {seconds:g} s at 1 kHz ({logged.t.size} rows) in {time.perf_counter() - began:.0f} s")
        command = [*RIG, *SIGMAS, f"recording={csv}", f"identify.params=[{','.join(FIT)}]", f"outdir={out}"]
        began = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", MEASURED, *command], capture_output=True, text=True)
        wall = time.perf_counter() - began
        if done.returncode != 0:
            print(done.stderr[-3000:])
            return 1
        peak_kib = int(done.stderr.rsplit("peak_rss_kib=", 1)[1].split()[0])
        summary = json.loads((out / "identify.json").read_text())
    print(f"identify: {wall:.1f} s wall, peak {peak_kib / 2**20:.2f} GiB resident, fit {summary['fit_wall_s']:.1f} s")
    print("| key | hidden | fitted | error | identified |")
    print("|---|---|---|---|---|")
    for row in summary["parameters"]:
        truth = HIDDEN[row["key"]]
        flag = "yes" if row["identified"] else f"no: {row.get('reason', '')}"
        error = 100 * (row["value"] / truth - 1)
        print(f"| {row['key']} | {truth:.4g} | {row['value']:.4g} | {error:+.2f} % | {flag} |")
    held_out = summary["validation"]["held_out"]["fitted"]
    sigma = summary["sigma"]
    print("held out, fitted: " + ", ".join(f"{k} {v:.3g} ({v / sigma[k]:.2f} sigma)" for k, v in held_out.items()))
    for line in summary.get("notes", []):
        print(f"note: {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
