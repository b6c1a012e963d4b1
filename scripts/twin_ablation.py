"""Ablations of the experimental-rig twin's learning (docs/experimental.md, "Closing the learning gap").

Each row is one set of config overrides on ``rig=experimental task=sine_rig``,
run for the same fixed trials (seed 0, trials 0..19 unless ``--trials``); the
row reports the exploit phase of ram 1's load cell as measured (after the
twin's 25 rad/s filter, which is also what the 100 N re-initialisation rule
reads):

* p-p F median (q1-q3) [N];
* the share of trials whose exploit p-p is <= 0.8 x that trial's own P-only
  benchmark (the 4 s baseline phase);
* re-initialisations: trials with any, and the total;
* c1 median and the share of trials with c1 in [0.3, 0.7].

Usage::

    python scripts/twin_ablation.py                      # every row, 2 processes
    python scripts/twin_ablation.py --only friction --trials 20
    python scripts/twin_ablation.py --trials 100 --markdown table.md --plot docs/twin_ablation.png
    python scripts/twin_ablation.py --from-json out.json --plot docs/twin_ablation.png  # redraw only
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import sys
import time
from pathlib import Path

import numpy as np

BASE = ["rig=experimental", "task=sine_rig", "record.mcap=false"]

# name -> overrides (on top of BASE). Grouped by the question each answers.
ROWS: dict[str, list[str]] = {
    "twin (defaults), no comm": [],
    "as first landed (lambda 1 mm, drift in time)": [
        "learn.exploration_scale=1.0",
        "imperfections.encoder_slip=[]",
        "imperfections.encoder_drift=[0.0,-2e-5]",
    ],
    "lambda 1 mm (the simulation's value)": ["learn.exploration_scale=1.0"],
    "encoder drift in time instead of slip": [
        "imperfections.encoder_slip=[]",
        "imperfections.encoder_drift=[0.0,-2e-5]",
    ],
    "no encoder error": ["imperfections.encoder_slip=[]"],
    "no exploration while exploiting": ["learn.exploit_noise=false"],
    "safety rule: none": ["learn.safety=none"],
    "safety rule: rollback": ["learn.safety=rollback"],
    "raw load cell (no filter; diagnostic)": ["sensors.load_cell_filter_rad_s=null"],
    "filter poles at 25 Hz (157 rad/s) reading": ["sensors.load_cell_filter_rad_s=157.08"],
    "learning at 100 Hz": ["learn.rate_hz=100", "sim.dt=0.001"],
    "learning at 50 Hz": ["learn.rate_hz=50", "sim.dt=0.001"],
    "half the correction gain K_n": ["learn.correction_gain=5e-4"],
    "lambda 0.3 mm": ["learn.exploration_scale=0.3"],
    "force inputs in units of 10 N": ["learn.input_scale=0.1"],
    "seal friction 100 N (Stribeck 150 N, 10 mm/s)": [
        "hydraulics.coulomb_friction=100",
        "hydraulics.static_friction=150",
    ],
    "load-cell noise 0.5 N + 12-bit ADC": ["sensors.load_cell_noise=0.5", "sensors.load_cell_resolution=0.1"],
    "matched valves (both Table 1)": [
        "rig.cylinders.ram2_cylinder.spool_gain=4.06e-5",
        "rig.cylinders.ram2_cylinder.spool_natural_frequency=942.478",
        "rig.cylinders.ram2_cylinder.spool_damping_ratio=0.5",
    ],
    "laminar orifice 2 bar + cavitation floor": [
        "hydraulics.laminar_pressure=2e5",
        "hydraulics.cavitation_pressure=-9e4",
    ],
    "softer object 3 kN/m (diagnostic)": ["object.stiffness=3000", "object.tension_stiffness=3000"],
    "twin (defaults), comm": ["comm=true"],
    "comm, as first landed": [
        "comm=true",
        "learn.exploration_scale=1.0",
        "imperfections.encoder_slip=[]",
        "imperfections.encoder_drift=[0.0,-2e-5]",
    ],
    "comm, lambda 1 mm": ["comm=true", "learn.exploration_scale=1.0"],
    "comm, filter poles at 25 Hz": ["comm=true", "sensors.load_cell_filter_rad_s=157.08"],
    "comm, raw load cell (diagnostic)": ["comm=true", "sensors.load_cell_filter_rad_s=null"],
    "stiffness 6.6 kN/m (sigma x 0.6), comm": ["task=stiffness", "comm=true"],
}


def measure(name: str, overrides: list[str], trials: int, seed: int) -> dict:
    """Run one row; return its per-trial arrays and summary."""
    from hydromj import config
    from hydromj.runner import run

    cfg = config.compose([*BASE, *overrides, f"trials={trials}", f"seed={seed}"])
    start = time.perf_counter()
    result = run(cfg, progress=False)
    exploit, baseline = result.phases["exploit"], result.phases["baseline"]
    p2p = np.asarray(exploit["p2p_force_N"], dtype=float)
    bench = np.asarray(baseline["p2p_force_N"], dtype=float)
    c1 = np.asarray(exploit["c1"], dtype=float)
    reinits = np.asarray(result.extra["reinits"]).reshape(trials, -1).sum(axis=1)
    q1, med, q3 = np.percentile(p2p, [25, 50, 75])
    return {
        "name": name,
        "overrides": overrides,
        "trials": trials,
        "p2p_median_N": float(med),
        "p2p_q1_N": float(q1),
        "p2p_q3_N": float(q3),
        "benchmark_median_N": float(np.median(bench)),
        "share_below_0p8_benchmark": float(np.mean(p2p <= 0.8 * bench)),
        "trials_with_reinits": int((reinits > 0).sum()),
        "reinits_total": int(reinits.sum()),
        "c1_median": float(np.nanmedian(c1)),
        "c1_in_band": float(np.mean((c1 >= 0.3) & (c1 <= 0.7))),
        "exploit_p2p_N": p2p.tolist(),
        "wall_s": time.perf_counter() - start,
    }


def markdown(rows: list[dict]) -> str:
    """The rows as a markdown table."""
    lines = [
        "| case | overrides | p-p F median (q1-q3) [N] | <= 0.8 x benchmark | re-inits: trials (total) | "
        "c1 median; in [0.3, 0.7] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        over = " ".join(f"`{o}`" for o in r["overrides"]) or "-"
        lines.append(
            f"| {r['name']} | {over} | {r['p2p_median_N']:.1f} ({r['p2p_q1_N']:.1f}-{r['p2p_q3_N']:.1f}) | "
            f"{100 * r['share_below_0p8_benchmark']:.0f} % | {r['trials_with_reinits']} of {r['trials']} "
            f"({r['reinits_total']}) | {r['c1_median']:.3f}; {100 * r['c1_in_band']:.0f} % |"
        )
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], path: Path) -> None:
    """Each row's exploit p-p median with its q1-q3 bar, and the share of trials re-initialised."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 0.32 * len(rows) + 1.2), layout="constrained")
    ax = fig.add_subplot()
    y = np.arange(len(rows))[::-1]
    med = np.array([r["p2p_median_N"] for r in rows])
    err = np.array([[r["p2p_median_N"] - r["p2p_q1_N"], r["p2p_q3_N"] - r["p2p_median_N"]] for r in rows]).T
    colours = ["tab:orange" if "comm=true" in r["overrides"] else "tab:blue" for r in rows]
    ax.barh(y, med, xerr=err, color=colours, alpha=0.8, capsize=2)
    for yi, r in zip(y, rows):
        ax.text(
            r["p2p_q3_N"] + 0.5, yi, f"re-init in {r['trials_with_reinits']}/{r['trials']}", va="center", fontsize=7
        )
    ax.set_yticks(y, [r["name"] for r in rows], fontsize=8)
    ax.axvline(15.0, color="k", ls=":", lw=1)
    ax.axvline(20.0, color="k", ls="--", lw=1)
    ax.set_xlabel(
        "exploit p-p of ram 1's filtered load cell [N]: median, q1-q3 (blue no comm, orange comm; "
        "dotted: 15 N, dashed: 20 N targets)",
        fontsize=8,
    )
    ax.set_title(f"Twin ablations, {rows[0]['trials']} trials each", fontsize=10)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", default="", help="comma-separated substrings of row names")
    parser.add_argument("--extra", action="append", default=[], help="NAME=override1,override2 (an extra row)")
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--plot", type=Path, help="bar chart of the rows (png)")
    parser.add_argument("--from-json", type=Path, help="redraw the table and plot of an earlier --json; run nothing")
    args = parser.parse_args(argv)
    if args.from_json:
        ordered = json.loads(args.from_json.read_text())
        return report(ordered, args)
    rows = dict(ROWS)
    if args.only:
        keys = [k.strip() for k in args.only.split(",") if k.strip()]
        rows = {n: o for n, o in rows.items() if any(k in n for k in keys)}
    for item in args.extra:
        name, _, overrides = item.partition("=")
        rows[name] = [o for o in overrides.split(",") if o]
    if not rows:
        print("--only: no row matches; rows: " + "; ".join(ROWS), file=sys.stderr)
        return 2
    results = {}
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(measure, n, o, args.trials, args.seed): n for n, o in rows.items()}
        for k, future in enumerate(concurrent.futures.as_completed(futures), 1):
            r = future.result()
            results[r["name"]] = r
            print(
                f"[{k}/{len(rows)}] {r['name']}: p-p {r['p2p_median_N']:.1f} N "
                f"({r['p2p_q1_N']:.1f}-{r['p2p_q3_N']:.1f}), "
                f"<=0.8 bench {100 * r['share_below_0p8_benchmark']:.0f} %, re-inits {r['trials_with_reinits']} trials "
                f"({r['reinits_total']}), c1 {r['c1_median']:.3f} ({100 * r['c1_in_band']:.0f} % in band) "
                f"[{r['wall_s']:.0f} s]",
                file=sys.stderr,
                flush=True,
            )
    return report([results[n] for n in rows], args)


def report(ordered: list[dict], args: argparse.Namespace) -> int:
    """Print the table; write the markdown, json and plot the arguments ask for."""
    table = markdown(ordered)
    print(table)
    if args.markdown:
        args.markdown.write_text(table)
    if args.json:
        args.json.write_text(json.dumps(ordered, indent=1))
    if args.plot:
        plot(ordered, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
