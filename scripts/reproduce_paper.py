"""Run every figure of the paper as a user does, time it, and print the table of the reproduction tutorial.

Each row: the paper's figure, the command (its own process, from a scratch folder), the file it writes, the
wall time on this machine, the paper's number, and hydromj's mean and median of the same statistic over the
trials (the paper reports means; the README reports medians). ~15 minutes on a 2-core CPU::

    python scripts/reproduce_paper.py [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

# (figure, command, output file, paper, statistic): statistic is (phase, metric) of metrics.json, or
# ("study", metric) of summary.json's first condition, or ("sweep", metric): one value per condition.
ROWS = [
    (
        "Fig. 5, P control 0-10 s",
        "python -m hydromj.train task=sine learn=false task.baseline_s=10",
        "run.png",
        "rms F 16.9 N",
        ("baseline", "rms_force_N"),
    ),
    (
        "Fig. 6, 500 trials, no communication",
        "python -m hydromj.study study=fig6",
        "fig6.png",
        "rms F mean 1.1 N",
        ("study", "exploit.rms_force_N"),
    ),
    (
        "Fig. 7, one trial learning, no communication",
        "python -m hydromj.train task=sine comm=false",
        "run.png",
        "rms F falls to ~1 N",
        ("exploit", "rms_force_N"),
    ),
    (
        "Fig. 8, 500 trials, communication",
        "python -m hydromj.study study=fig8",
        "fig8.png",
        "c1 in [0.3, 0.7]",
        ("study", "exploit.c1"),
    ),
    (
        "Sec. 4.1 hidden sweep (10 neurons)",
        "python -m hydromj.study study=hidden_sweep",
        "hidden_sweep.png",
        ">= 65 % rms reduction at 10",
        ("sweep", "rms_reduction_pct"),
    ),
    (
        "Fig. 10, twin benchmark, P only 50 s",
        "python -m hydromj.train rig=experimental task=sine_rig learn=false task.baseline_s=50",
        "run.png",
        "p-p F ~40 N",
        ("baseline", "p2p_force_N"),
    ),
    (
        "Fig. 11, twin, no communication, 20 trials",
        "python -m hydromj.train rig=experimental task=sine_rig comm=false trials=20",
        "run.png",
        "p-p F ~10 N",
        ("exploit", "p2p_force_N"),
    ),
    (
        "Fig. 12, twin, communication, 20 trials",
        "python -m hydromj.train rig=experimental task=sine_rig comm=true trials=20 outdir=sine_rig_comm",
        "run.png",
        "p-p F ~20 N",
        ("exploit", "p2p_force_N"),
    ),
    (
        "Fig. 13, twin, stiffer object, communication",
        "python -m hydromj.train rig=experimental task=stiffness comm=true trials=20",
        "run.png",
        "p-p F 30 N (60 N benchmark)",
        ("exploit", "p2p_force_N"),
    ),
    (
        "Fig. 14, twin, stop-start benchmark",
        "python -m hydromj.train rig=experimental task=stopstart learn=false task.baseline_s=48",
        "run.png",
        "+/- 20 N",
        ("baseline", "p2p_force_N"),
    ),
    (
        "Fig. 15, stop-start after sine pretraining, no learning",
        "python -m hydromj.train rig=experimental task=stopstart comm=true trials=20 "
        "init_from=sine_rig_comm/checkpoint.pt",
        "run.png",
        "p-p F ~10 N",
        ("exploit", "p2p_force_N"),
    ),
]


def _values(outdir: Path, statistic: tuple[str, str]) -> list[float]:
    kind, metric = statistic
    if kind == "study":
        summary = json.loads((outdir / "summary.json").read_text())
        return [float(v) for v in summary["conditions"][0]["per_trial"][metric]]
    if kind == "sweep":  # the 10-neuron condition (sizes 2, 4, 6, 8, 10, ...)
        summary = json.loads((outdir / "summary.json").read_text())
        ten = next(c for c in summary["conditions"] if 10 in (c.get("values") or {}).values())
        return [float(v) for v in ten["per_trial"][metric]]
    value = json.loads((outdir / "metrics.json").read_text())["phases"][kind][metric]
    return [float(v) for v in np.atleast_1d(value)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="folder for the runs (default: a temporary one)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(args.out or scratch)
        root.mkdir(parents=True, exist_ok=True)
        print("| figure | command | writes | wall [s] | paper | hydromj mean | hydromj median |")
        print("|---|---|---|---|---|---|---|")
        for i, (figure, command, output, paper, statistic) in enumerate(ROWS):
            words = shlex.split(command)
            outdir = next((w.split("=", 1)[1] for w in words if w.startswith("outdir=")), f"row{i}")
            if not any(w.startswith("outdir=") for w in words):
                words.append(f"outdir={outdir}")
            began = time.perf_counter()
            subprocess.run([sys.executable, *words[1:]], cwd=root, check=True, capture_output=True)
            wall = time.perf_counter() - began
            values = _values(root / outdir, statistic)
            mean, median = float(np.mean(values)), float(np.median(values))
            print(
                f"| {figure} | `{command}` | `{output}` | {wall:.0f} | {paper} | {mean:.4g} | {median:.4g} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
