"""Two runs of the same studies side by side: each metric's median with its 95 % interval, and their difference.

    python scripts/compare_studies.py BEFORE_DIR AFTER_DIR fig6 fig8 chain arms

Each ``DIR/<study>/trials.csv`` is a study's per-trial table (``python -m hydromj.study ... outdir=DIR/<study>``).
The intervals are bootstrap intervals of the median (4000 resamples, seed 0); a change of the code that moves
a learning study's numbers only by its chaos leaves the difference's interval around 0.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

METRICS = ("exploit.rms_force_N", "exploit.internal_rms_force_N", "exploit.c1")


def load(path: Path) -> dict[str, np.ndarray]:
    """``column -> (trials,)`` of a study's trials.csv (non-numeric columns skipped)."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    out = {}
    for key in rows[0]:
        try:
            out[key] = np.array([float(r[key]) if r[key] else np.nan for r in rows])
        except ValueError:
            continue
    return out


def median_interval(x: np.ndarray, rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    """``(n,)`` bootstrap medians of the finite values of ``x``."""
    x = x[np.isfinite(x)]
    return np.median(rng.choice(x, (n, x.size)), axis=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("studies", nargs="+")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print("| study | metric | before: median [95 %], range | after: median [95 %], range | after - before [95 %] |")
    print("|---|---|---|---|---|")
    for study in args.studies:
        b, a = load(args.before / study / "trials.csv"), load(args.after / study / "trials.csv")
        for key in METRICS:
            if key not in b or key not in a:
                continue
            cells = []
            boots = []
            for x in (b[key], a[key]):
                boot = median_interval(x, rng)
                boots.append(boot)
                lo, hi = np.percentile(boot, [2.5, 97.5])
                cells.append(f"{np.nanmedian(x):.4f} [{lo:.4f}, {hi:.4f}], {np.nanmin(x):.3f}-{np.nanmax(x):.3f}")
            diff = boots[1] - boots[0]
            lo, hi = np.percentile(diff, [2.5, 97.5])
            change = np.nanmedian(a[key]) - np.nanmedian(b[key])
            cells.append(f"{change:+.4f} [{lo:+.4f}, {hi:+.4f}]")
            print(f"| {study} | {key} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
