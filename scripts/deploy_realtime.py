"""Real-time deployment against the in-process learners: medians, confidence intervals, degradation with the network.

Runs ``python -m hydromj.train task=sine comm=true trials=T seed=S`` once (the
in-process reference, with a bootstrap 95 % confidence interval of the median
exploit rms force and c1), then ``python -m hydromj.deploy ... deploy.mode=realtime``
with the same trials and seed under each network condition (added loss, added
delay), and writes ``deploy_realtime.md`` / ``.json`` to ``--outdir``: the
medians, whether they lie in the in-process interval, and the learners' step
time and message latency (99th percentiles), the physics' overruns of its
real-time slot and the corrections that came too late for their period.

Usage::

    python scripts/deploy_realtime.py                       # 20 trials, 6 conditions, ~7 min
    python scripts/deploy_realtime.py --trials 4 --conditions clean
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CONDITIONS = {
    "clean": [],
    "loss 10 %": ["net.loss=0.1"],
    "loss 30 %": ["net.loss=0.3"],
    "delay 5 ms": ["net.delay_s=0.005"],
    "delay 20 ms": ["net.delay_s=0.02"],
    "delay 10 ms + jitter 10 ms + loss 10 %": ["net.delay_s=0.01", "net.jitter_s=0.01", "net.loss=0.1"],
}


def _run(module: str, args: list[str]) -> tuple[dict, float]:
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{module} {' '.join(args)}: exit {proc.returncode}: {proc.stderr.strip()[-400:]}")
    outdir = next(a.split("=", 1)[1] for a in args if a.startswith("outdir="))
    return json.loads((Path(outdir) / "metrics.json").read_text()), time.perf_counter() - start


def _per_trial(metrics: dict, key: str) -> np.ndarray:
    return np.asarray([np.nan if v is None else v for v in np.ravel(metrics["phases"]["exploit"][key])], float)


def _median_ci(values: np.ndarray, rng: np.random.Generator, n: int = 4000) -> tuple[float, float, float]:
    v = values[np.isfinite(values)]
    boots = np.median(rng.choice(v, size=(n, v.size), replace=True), axis=1)
    return float(np.median(v)), float(np.percentile(boots, 2.5)), float(np.percentile(boots, 97.5))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--conditions", default=",".join(CONDITIONS), help="comma-separated names of CONDITIONS")
    parser.add_argument("--outdir", type=Path, default=Path("outputs/deploy_realtime"))
    args = parser.parse_args(argv)
    chosen = [c.strip() for c in args.conditions.split(",") if c.strip()]
    bad = [c for c in chosen if c not in CONDITIONS]
    if bad:
        print(f"error: --conditions {bad[0]!r}: allowed: {', '.join(CONDITIONS)}", file=sys.stderr)
        return 2
    base = ["task=sine", "comm=true", f"trials={args.trials}", f"seed={args.seed}", "record.mcap=false"]
    rng = np.random.default_rng(12345)
    ref, wall = _run("hydromj.train", [*base, f"outdir={args.outdir / 'in_process'}"])
    ref_rms, ref_c1 = _per_trial(ref, "rms_force_N"), _per_trial(ref, "c1")
    rows = [
        {
            "condition": "in-process (hydromj.train)",
            "rms": _median_ci(ref_rms, rng),
            "c1": _median_ci(ref_c1, rng),
            "wall_s": wall,
            "runaways": int(np.sum(ref["runaway"])),
            "interventions": int(np.sum(ref["reinits"])),
        }
    ]
    print(f"in-process: rms {rows[0]['rms']}, c1 {rows[0]['c1']} ({wall:.0f} s)", file=sys.stderr)
    for name in chosen:
        slug = name.replace(" ", "_").replace("%", "pct").replace(",", "").replace("+", "and")
        metrics, wall = _run(
            "hydromj.deploy", [*base, "deploy.mode=realtime", *CONDITIONS[name], f"outdir={args.outdir / slug}"]
        )
        d = metrics["deploy"]
        learners = d["learners"]
        row = {
            "condition": name,
            "overrides": CONDITIONS[name],
            "rms": _median_ci(_per_trial(metrics, "rms_force_N"), rng),
            "c1": _median_ci(_per_trial(metrics, "c1"), rng),
            "wall_s": wall,
            "step_p99_ms": 1e3 * max(s["step_p99_s"] for s in learners),
            "compute_p99_ms": 1e3 * max(s["compute_p99_s"] for s in learners),
            "latency_p99_ms": 1e3 * max(s["latency_p99_s"] for s in learners),
            "round_trip_p99_ms": 1e3 * d["round_trip_p99_s"],
            "late": d["late_corrections"],
            "overruns": d["realtime_overruns"],
            "lost": sum(s["messages_lost_by_net"] for s in learners),
            "runaways": int(np.sum(metrics["runaway"])),
            "interventions": int(np.sum(metrics["reinits"])),
        }
        rows.append(row)
        print(f"{name}: {row}", file=sys.stderr)
    lo_rms, hi_rms = rows[0]["rms"][1:]
    lo_c1, hi_c1 = rows[0]["c1"][1:]
    lines = [
        f"{args.trials} trials (seeds ({args.seed}, 0..{args.trials - 1})), task=sine comm=true; exploit phase "
        f"40-50 s; medians with bootstrap 95 % intervals; 'in CI': the median lies in the in-process interval.",
        "",
        "| condition | rms F [N] | in CI | c1 | in CI | runaways | interventions | learner step p99 (compute) "
        "| message latency p99 (until read) | physics round trip p99 | late corrections | overruns | messages lost |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rms, c1 = r["rms"], r["c1"]
        cells = [r["condition"], f"{rms[0]:.3f} [{rms[1]:.3f}-{rms[2]:.3f}]"]
        if "step_p99_ms" not in r:
            cells += [
                "-",
                f"{c1[0]:.3f} [{c1[1]:.3f}-{c1[2]:.3f}]",
                "-",
                str(r["runaways"]),
                str(r["interventions"]),
            ] + [""] * 6
        else:
            cells += [
                "yes" if lo_rms <= rms[0] <= hi_rms else "no",
                f"{c1[0]:.3f} [{c1[1]:.3f}-{c1[2]:.3f}]",
                "yes" if lo_c1 <= c1[0] <= hi_c1 else "no",
                str(r["runaways"]),
                str(r["interventions"]),
                f"{r['step_p99_ms']:.2f} ms ({r['compute_p99_ms']:.2f} ms)",
                f"{r['latency_p99_ms']:.2f} ms",
                f"{r['round_trip_p99_ms']:.2f} ms",
                str(r["late"]),
                str(r["overruns"]),
                str(r["lost"]),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    args.outdir.mkdir(parents=True, exist_ok=True)
    (args.outdir / "deploy_realtime.md").write_text("\n".join(lines) + "\n")
    (args.outdir / "deploy_realtime.json").write_text(json.dumps(rows, indent=1))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
