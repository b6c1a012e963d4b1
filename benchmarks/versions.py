"""Time one whole command on the working tree and on older git revisions, in alternation.

Each revision is checked out into a temporary worktree and the command runs from there (``python -m`` puts
the cwd first on ``sys.path``, so that revision's sources and numba cache are used). Every version runs
once first (numba caches, imports warmed); then the versions alternate, ``runs`` times each, so that a
machine that slows down or speeds up during the benchmark affects all of them alike. Reported: each
version's median and range, and its median as a ratio to the first revision's (the reference). The machine's
speed varies from day to day: compare ratios within one run.

Used by ``bench_startup.py`` (the start-up of a short run) and ``bench_study_versions.py`` (a whole study).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def time_command(source: Path, command: Sequence[str], outdir: Path) -> float:
    """Wall time [s] of ``python COMMAND outdir=OUTDIR`` run from ``source`` (its ``hydromj`` first on the path)."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, *command, f"outdir={outdir}"], cwd=source, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{source}: the command failed:\n{proc.stderr[-3000:]}")
    return wall


def compare_versions(
    command: Sequence[str], against: Sequence[str], runs: int, json_path: Path | None = None
) -> list[dict]:
    """Time ``command`` on each revision of ``against`` and on the working tree; print and return the rows."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        versions: dict[str, Path] = {}
        for rev in against:
            tree = tmp_path / f"tree-{len(versions)}"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(tree), rev], check=True)
            versions[rev] = tree
        versions["working tree"] = ROOT
        try:
            times: dict[str, list[float]] = {name: [] for name in versions}
            for name, source in versions.items():  # fills each version's numba cache
                time_command(source, command, tmp_path / f"warm-up-{len(name)}-{abs(hash(name))}")
            for i in range(runs):
                for name, source in versions.items():
                    times[name].append(time_command(source, command, tmp_path / f"run-{i}-{abs(hash(name))}"))
                print(f"run {i + 1}/{runs}: " + ", ".join(f"{n} {t[-1]:.2f} s" for n, t in times.items()), flush=True)
        finally:
            for tree in versions.values():
                if tree != ROOT:
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)], check=False)
    reference = statistics.median(times[against[0]]) if against else None
    print(f"\n{' '.join(['python', *command])}, whole command, {runs} runs each")
    rows = []
    for name, values in times.items():
        median = statistics.median(values)
        ratio = f", {median / reference:.3f} x the reference" if reference else ""
        print(f"  {name:>14}: median {median:.2f} s [{min(values):.2f}-{max(values):.2f}]{ratio}")
        rows.append({"version": name, "median_s": median, "min_s": min(values), "max_s": max(values), "runs_s": values})
    if json_path is not None:
        json_path.write_text(json.dumps({"command": list(command), "rows": rows}, indent=2))
    return rows
