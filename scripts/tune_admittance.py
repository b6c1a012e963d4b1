"""Tune the admittance comparator once, on seeds not used for evaluation (docs/compare.md).

Grid over K_f (``admittance.gain``) x tau (``admittance.time_constant_s``) on
the simulation rig's sine task, 10 trials of tuning seed 1000 (evaluation
uses seed 0); the score is the median exploit rms of the internal force. A
candidate is eligible only with a gain margin of 2: it and the same filter at
twice its gain run without runaways and below the P-only benchmark's p-p (a
stiffer object, as in the stiffness task, raises the loop gain). Prints the grid and the chosen pair, the
defaults in ``hydromj/agents/settings.py`` (``AdmittanceSettings``).

    python scripts/tune_admittance.py            # ~1 min on 2 cores
"""

from __future__ import annotations

import argparse
import concurrent.futures
import itertools
import sys

import numpy as np

GAINS = tuple(1e-4 * 2.0**k for k in range(10))  # 0.1 to 51 mm/N, doubling
TIME_CONSTANTS = (0.0, 0.01, 0.03, 0.1, 0.3)
TUNING_SEED = 1000


def score(gain: float, tau: float, trials: int, overrides: tuple[str, ...]) -> tuple[float, float, int]:
    """(median exploit internal rms [N], median exploit p-p [N], runaways) of one candidate."""
    from hydromj import config
    from hydromj.runner import run

    cfg = config.compose(
        [
            "agent=admittance",
            f"admittance.gain={gain}",
            f"admittance.time_constant_s={tau}",
            f"seed={TUNING_SEED}",
            f"trials={trials}",
            "record.mcap=false",
            *overrides,
        ]
    )
    try:
        result = run(cfg, progress=False, trace_rigs=())
    except Exception:  # noqa: BLE001 - a diverging candidate is simply out
        return float("inf"), float("inf"), trials
    exploit = result.phases["exploit"]
    return (
        float(np.median(exploit["internal_rms_force_N"])),
        float(np.median(exploit["p2p_force_N"])),
        int(np.sum(result.extra["runaway"])),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("overrides", nargs="*", default=["task=sine"], help="rig/task overrides (default task=sine)")
    args = parser.parse_args(argv)
    grid = list(itertools.product(GAINS, TIME_CONSTANTS))
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        scores = list(
            pool.map(score, *zip(*grid), itertools.repeat(args.trials), itertools.repeat(tuple(args.overrides)))
        )
    print(f"{'K_f [m/N]':>10} {'tau [s]':>8} {'rms [N]':>9} {'p-p [N]':>9} {'runaways':>9}")
    for (gain, tau), (rms, p2p, runaways) in zip(grid, scores):
        print(f"{gain:10.0e} {tau:8.2f} {rms:9.3f} {p2p:9.3f} {runaways:9d}")
    table = dict(zip(grid, scores))
    benchmark = score(0.0, 0.0, args.trials, tuple(args.overrides))[1]
    print(f"P-only benchmark p-p: {benchmark:.3f} N")

    def stable(key) -> bool:
        s = table.get(key)
        return s is not None and s[2] == 0 and np.isfinite(s[0]) and s[1] < benchmark

    valid = [(table[(g, t)][0], (g, t)) for g, t in grid if stable((g, t)) and stable((2 * g, t))]
    if not valid:
        print("no candidate without runaways", file=sys.stderr)
        return 1
    best = min(valid)
    print(f"chosen: admittance.gain={best[1][0]:g} admittance.time_constant_s={best[1][1]:g} (rms {best[0]:.3f} N)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
