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
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # versions.py beside this script

from versions import compare_versions  # noqa: E402

COMMAND = ["-m", "hydromj.train", "task=sine", "learn=false", "task.baseline_s=0.01", "record.mcap=false"]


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
    compare_versions([*COMMAND, *args.rig], args.against, args.runs, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
