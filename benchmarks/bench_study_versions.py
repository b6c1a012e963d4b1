"""A whole study on the working tree against older revisions, in alternation: a slowdown shows as a ratio.

    python benchmarks/bench_study_versions.py --against 4958c43            # study=fig6, 500 trials, 3 runs each
    python benchmarks/bench_study_versions.py --against 4958c43 --trials 125 --runs 5 --extra rig=chain rig.n_rams=3

Each run is ``python -m hydromj.study study=STUDY trials=N [extra]`` in its own process into a fresh outdir,
as a user runs it (workers, blocks, merge, figure). See ``versions.py`` for the alternation.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # versions.py beside this script

from versions import compare_versions  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", nargs="+", required=True, help="git revisions; the first is the reference")
    parser.add_argument("--study", default="fig6", help="the study (studies/*.yaml; default fig6)")
    parser.add_argument("--trials", type=int, default=500, help="trials of the study (default 500)")
    parser.add_argument("--runs", type=int, default=3, help="timed runs per version (default 3)")
    parser.add_argument("--extra", nargs="*", default=[], metavar="KEY=VALUE", help="more overrides")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    command = ["-m", "hydromj.study", f"study={args.study}", f"trials={args.trials}", *args.extra]
    compare_versions(command, args.against, args.runs, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
