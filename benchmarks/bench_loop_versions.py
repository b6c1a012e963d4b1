"""The P-only physics loop of B paper rigs on the working tree against an older revision, in alternation.

    python benchmarks/bench_loop_versions.py --against c1c7dcb            # B = 125, 10 s, 5 runs each

Each version runs once first (its numba cache). Each run is a fresh process that builds B paper rigs
(``tests/support.py``), steps 0.1 s to warm, resets, then times 10 s of the paper's sine under P control in
chunks of 10 physics steps (a control period, as the run loop steps it). Only that loop is timed (no
start-up); the versions alternate so that the machine's drift affects both alike. Reported: each version's
median, and the working tree's as a ratio to the revision's (per pair too).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LOOP = """
import math, sys, time
import numpy as np
from support import paper_simulator, reset_at
B = int(sys.argv[1])
sim = paper_simulator(B, dt=1e-3)
t = np.arange(10000) * 1e-3
s = 0.2 * np.sin(0.5 * math.pi * t)
refs = np.ascontiguousarray(np.broadcast_to(np.stack([0.24 + s, 0.24 - s], axis=1)[:, None, :], (10000, B, 2)))
reset_at(sim, np.tile([0.24, 0.36], (B, 1)))
sim.step(refs[:100])
reset_at(sim, np.tile([0.24, 0.36], (B, 1)))
begin = time.perf_counter()
for k in range(0, 10000, 10):
    sim.step(refs[k : k + 10])
print(time.perf_counter() - begin)
"""


def time_loop(tree: Path, rigs: int) -> float:
    """Seconds of the timed loop on the sources of ``tree``."""
    env = {**os.environ, "PYTHONPATH": f"{tree}{os.pathsep}{tree / 'tests'}"}
    out = subprocess.run([sys.executable, "-c", LOOP, str(rigs)], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, help="the git revision to compare with")
    parser.add_argument("--rigs", type=int, default=125)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        add = ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(old), args.against]
        subprocess.run(add, check=True)
        try:
            times: dict[str, list[float]] = {"old": [], "new": []}
            for tree in (old, ROOT):  # each version's numba cache filled first
                time_loop(tree, args.rigs)
            for _ in range(args.runs):
                times["old"].append(time_loop(old, args.rigs))
                times["new"].append(time_loop(ROOT, args.rigs))
                print(f"{args.against} {times['old'][-1]:.3f} s, working tree {times['new'][-1]:.3f} s", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
    ratio = statistics.median(times["new"]) / statistics.median(times["old"])
    pairs = ", ".join(f"{n / o:.3f}" for o, n in zip(times["old"], times["new"]))
    print(f"B = {args.rigs}, 10 s P-only: working tree / {args.against} = {ratio:.3f} (medians; pairs {pairs})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
