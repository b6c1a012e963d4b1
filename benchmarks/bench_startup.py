"""Start-up of a whole command: ``python benchmarks/bench_startup.py``.

Times the P-only run of 0.01 s simulated, as a user types it::

    python -m hydromj.train task=sine learn=false task.baseline_s=0.01 record.mcap=false

(fresh process each time, wall clock of the whole command: interpreter,
imports, config composition, model build, loading the cached physics loop,
the run, ``metrics.json`` and ``run.png``), for the working tree and for each
git revision given with ``--against`` (checked out into a temporary worktree
and run from there, so its own sources and numba cache are used). Each
version runs once first to fill its numba cache; then the versions alternate,
``--runs`` times each, so that a machine that slows down or speeds up during
the benchmark affects all of them alike. Reported: median and range per
version, and each version's median as a ratio to the first ``--against``
revision's (the reference).

The machine's speed varies from day to day (a virtual machine on shared
hardware): ratios within one run are what to compare; for an absolute figure,
the same command on the reference revision is printed alongside.

Run from the repository root, in the project's environment::

    python benchmarks/bench_startup.py                          # the working tree only
    python benchmarks/bench_startup.py --against fcf0430 HEAD   # vs an older revision and the last commit
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = ["-m", "hydromj.train", "task=sine", "learn=false", "task.baseline_s=0.01", "record.mcap=false"]


def time_command(source: Path, outdir: Path, extra: list[str]) -> float:
    """Wall time [s] of one whole P-only command run from ``source`` (its ``hydromj`` first on the path)."""
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, *COMMAND, *extra, f"outdir={outdir}"], cwd=source, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{source}: the command failed:\n{proc.stderr}")
    return wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per version (default 5)")
    parser.add_argument(
        "--against", nargs="*", default=[], help="git revisions to time too; the first is the reference"
    )
    parser.add_argument(
        "--rig",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="overrides added to the command (e.g. rig=chain rig.n_rams=3; rig=two_arms task=carry)",
    )
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        versions: dict[str, Path] = {}
        for rev in args.against:
            tree = tmp_path / f"tree-{len(versions)}"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
            versions[rev] = tree
        versions["working tree"] = ROOT
        try:
            times: dict[str, list[float]] = {name: [] for name in versions}
            for _name, source in versions.items():  # fills each version's numba cache
                time_command(source, tmp_path / "warm-up", args.rig)
            for i in range(args.runs):
                for name, source in versions.items():
                    times[name].append(time_command(source, tmp_path / f"run-{i}", args.rig))
                print(
                    f"run {i + 1}/{args.runs}: " + ", ".join(f"{n} {t[-1]:.2f} s" for n, t in times.items()), flush=True
                )
        finally:
            for _rev, tree in versions.items():
                if tree != ROOT:
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    reference = statistics.median(times[args.against[0]]) if args.against else None
    print(f"\n{' '.join(['python', *COMMAND, *args.rig])}, whole command, {args.runs} runs each")
    rows = []
    for name, values in times.items():
        median = statistics.median(values)
        ratio = f", {median / reference:.3f} x the reference" if reference else ""
        print(f"  {name:>14}: median {median:.2f} s [{min(values):.2f}-{max(values):.2f}]{ratio}")
        rows.append({"version": name, "median_s": median, "min_s": min(values), "max_s": max(values), "runs_s": values})
    if args.json:
        args.json.write_text(json.dumps({"command": COMMAND + args.rig, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
