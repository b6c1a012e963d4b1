"""Speed and memory of Monte Carlo studies: ``python benchmarks/bench_study.py``.

Runs ``python -m hydromj.study study=fig6 trials=T`` (or ``--study arms``) as a user would (fresh
process, default two workers) for each T in ``--trials``, and reports:

* wall time of the whole command (imports, JIT compilation and model builds
  included), and per trial;
* peak resident memory of the process tree (main + workers, summed over the
  processes alive at each poll, every 0.1 s) and of its largest process;
* for T = ``--floor-trials`` (500), the ratio to the bare-MuJoCo floor: one
  batched model of T rigs stepped for the same simulated time (50 s) with no
  controller, by MuJoCo's C ``mj_step`` in a numba loop, on one core.

Linear growth past the fixed costs shows as a constant per-trial time for
large T. Numbers on a loaded machine are noisy: compare within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import environment, floor_numba  # noqa: E402

from hydromj import config  # noqa: E402
from hydromj.montecarlo import condition_config, conditions  # noqa: E402
from hydromj.simulator import RigSimulator  # noqa: E402


def _tree_rss_kib(root: int) -> tuple[int, int]:
    """(sum, max) VmRSS [KiB] over ``root`` and its descendants."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        pid, ppid = int(entry), int(fields.get("PPid", "0").strip())
        children.setdefault(ppid, []).append(pid)
        rss[pid] = int(fields.get("VmRSS", "0 kB").split()[0])
    total, biggest, stack = 0, 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        biggest = max(biggest, rss.get(pid, 0))
        stack.extend(children.get(pid, []))
    return total, biggest


STUDY = ["fig6"]
"""The study benchmarked (``--study``)."""


def run_study(trials: int, workdir: Path, extra: list[str]) -> dict:
    """Time one study command and watch its memory."""
    out = workdir / f"{STUDY[0]}-{trials}"
    cmd = [sys.executable, "-m", "hydromj.study", f"study={STUDY[0]}", f"trials={trials}", f"outdir={out}", *extra]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peak_total = peak_single = 0
    while proc.poll() is None:
        total, single = _tree_rss_kib(proc.pid)
        peak_total, peak_single = max(peak_total, total), max(peak_single, single)
        time.sleep(0.1)
    wall = time.perf_counter() - start
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{stderr}")
    summary = json.loads((out / "summary.json").read_text())
    rms = summary["conditions"][0]["statistics"]["exploit.rms_force_N"]["median"]
    return {"trials": trials, "wall_s": wall, "per_trial_s": wall / trials, "peak_rss_total_MiB": peak_total / 1024,
            "peak_rss_process_MiB": peak_single / 1024, "median_exploit_rms_N": rms}


def floor_seconds(trials: int) -> float:
    """Bare stepping of one T-rig model for the study's simulated time (numba loop, one core)."""
    cfg = config.compose([f"study={STUDY[0]}", f"trials={trials}"], "study_app")
    run_cfg = condition_config(cfg, conditions(cfg)[0], trials=trials)
    sim = RigSimulator(config.rig_description(run_cfg), trials, timestep=float(run_cfg.sim.dt))
    duration = run_cfg.task.baseline_s + run_cfg.task.learn_s + run_cfg.task.exploit_s
    n = int(round(duration / run_cfg.sim.dt))
    floor_numba(sim, run_cfg, 100)  # compile
    return floor_numba(sim, run_cfg, n)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[1, 10, 100, 500, 1000])
    parser.add_argument("--floor-trials", type=int, default=500)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--study", default="fig6", help="the study to run (default fig6; e.g. arms)")
    parser.add_argument("--extra", nargs="*", default=[], help="more study overrides")
    args = parser.parse_args(argv)
    STUDY[0] = args.study
    env = environment()
    print(f"{env}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for t in args.trials:
            row = run_study(t, Path(tmp), args.extra)
            rows.append(row)
            print(f"trials={t:5d}: wall {row['wall_s']:7.2f} s ({1e3 * row['per_trial_s']:7.1f} ms/trial), peak RSS "
                  f"{row['peak_rss_total_MiB']:7.1f} MiB total, {row['peak_rss_process_MiB']:6.1f} MiB largest process, "
                  f"median exploit rms {row['median_exploit_rms_N']:.3f} N", flush=True)
    floor = floor_seconds(args.floor_trials)
    study = next((r for r in rows if r["trials"] == args.floor_trials), None)
    print(f"\nfloor: bare mj_step of one {args.floor_trials}-rig model for the study's simulated time, one core: {floor:.2f} s")
    if study:
        ratio = study["wall_s"] / floor
        print(f"{args.study} study with {args.floor_trials} trials: {study['wall_s']:.2f} s = {ratio:.2f} x floor "
              f"(target <= 2x: {'met' if ratio <= 2 else 'MISSED'})")
    big = [r for r in rows if r["trials"] >= 100]
    if len(big) >= 2:
        a, b = big[0], big[-1]
        slope = (b["wall_s"] - a["wall_s"]) / (b["trials"] - a["trials"])
        print(f"marginal cost between {a['trials']} and {b['trials']} trials: {1e3 * slope:.1f} ms/trial; "
              f"fixed cost ~ {a['wall_s'] - slope * a['trials']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps({"environment": env, "rows": rows, "floor_s": floor}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
