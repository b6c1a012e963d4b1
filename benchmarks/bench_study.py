"""Speed and memory of Monte Carlo studies: ``python benchmarks/bench_study.py``.

Runs ``python -m hydromj.study study=fig6 trials=T`` (or ``--study arms``) as a user would (fresh
process, default two workers) for each T in ``--trials``, and reports:

* wall time of the whole command (imports, JIT compilation and model builds
  included), and per trial;
* peak memory of the process tree (main + workers, summed over the processes
  alive at each poll, every 0.1 s): proportional set size (PSS: each shared
  page, such as the libraries both workers map, counted once in all) and
  resident set size (RSS: shared pages counted in every process that maps
  them, an overestimate), and the RSS of its largest process;
* for T = ``--floor-trials`` (500), the ratio to the bare-MuJoCo floors of the
  same blocks: each block's batched model (``study.block_trials`` rigs)
  stepped for the same simulated time (50 s) with no controller, by MuJoCo's
  C ``mj_step`` in a numba loop, (a) by as many processes as the study has
  workers (``study.workers``, 2), each stepping its share of the blocks at the
  same moment as the others (models built first, untimed; the floor is the
  slowest process's stepping time), and (b) all blocks one after another on
  one core; with ``--rounds R`` the study and its 2-process floor are timed
  R times one after the other and the median of the R ratios is the verdict
  (target 1.8x): this machine's speed drifts by tens of percent over minutes.
  Each round also shows its slowest block's own run (``wall_s`` in the block
  files: model build, run loop, metrics) over the same floor; what is left of
  the whole command is its start-up (imports, config, workers), the merge and
  the figure.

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

import numpy as np  # noqa: E402
from common import environment, floor_numba  # noqa: E402

from hydromj import config  # noqa: E402
from hydromj.montecarlo import blocks, condition_config, conditions  # noqa: E402
from hydromj.simulator import RigSimulator  # noqa: E402


def _pss_kib(pid: int) -> int:
    """Proportional set size [KiB] of one process (0 if it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _tree_memory_kib(root: int) -> tuple[int, int, int]:
    """(sum of VmRSS, max VmRSS, sum of PSS) [KiB] over ``root`` and its descendants."""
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
    total, biggest, pss, stack = 0, 0, 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        biggest = max(biggest, rss.get(pid, 0))
        pss += _pss_kib(pid)
        stack.extend(children.get(pid, []))
    return total, biggest, pss


STUDY = ["fig6"]
"""The study benchmarked (``--study``)."""


def run_study(trials: int, workdir: Path, extra: list[str]) -> dict:
    """Time one study command and watch its memory."""
    out = workdir / f"{STUDY[0]}-{trials}"
    cmd = [sys.executable, "-m", "hydromj.study", f"study={STUDY[0]}", f"trials={trials}", f"outdir={out}", *extra]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peak_total = peak_single = peak_pss = 0
    while proc.poll() is None:
        total, single, pss = _tree_memory_kib(proc.pid)
        peak_total, peak_single, peak_pss = max(peak_total, total), max(peak_single, single), max(peak_pss, pss)
        time.sleep(0.1)
    wall = time.perf_counter() - start
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{stderr}")
    summary = json.loads((out / "summary.json").read_text())
    rms = summary["conditions"][0]["statistics"]["exploit.rms_force_N"]["median"]
    block_walls = [json.loads(path.read_text())["wall_s"] for path in (out / "blocks").glob("*.json")]
    return {
        "trials": trials,
        "wall_s": wall,
        "slowest_block_s": max(block_walls),
        "per_trial_s": wall / trials,
        "peak_rss_total_MiB": peak_total / 1024,
        "peak_rss_process_MiB": peak_single / 1024,
        "peak_pss_total_MiB": peak_pss / 1024,
        "median_exploit_rms_N": rms,
    }


def _study_config(study: str, trials: int, extra: list[str]):
    return config.compose([f"study={study}", f"trials={trials}", *extra], "study_app")


def _block_models(study: str, trials: int, extra: list[str], block_indices: list[int]) -> tuple[list, int]:
    """The study's blocks ``block_indices`` as built simulators (reset like a run), and the steps of one run."""
    cfg = _study_config(study, trials, extra)
    conds, all_blocks = conditions(cfg), blocks(cfg)
    sims = []
    for i in block_indices:
        block = all_blocks[i]
        run_cfg = condition_config(cfg, conds[block.condition], trials=block.count)
        sim = RigSimulator(config.rig_description(run_cfg), block.count, timestep=float(run_cfg.sim.dt))
        floor_numba(sim, run_cfg, 100)  # compiles the floor loop once per process
        sims.append((sim, run_cfg))
    duration = cfg.task.baseline_s + cfg.task.learn_s + cfg.task.exploit_s
    return sims, int(round(duration / cfg.sim.dt))


def _floor_worker(study: str, trials: int, extra: list[str], block_indices: list[int], barrier, results) -> None:
    """One floor process: build its blocks' models, wait for the others, then time stepping them all."""
    sims, n = _block_models(study, trials, extra, block_indices)
    barrier.wait()
    results.put(sum(floor_numba(sim, run_cfg, n) for sim, run_cfg in sims))


def floor_seconds(trials: int, extra: list[str]) -> dict[str, float]:
    """Bare stepping of the study's blocks: in ``study.workers`` parallel processes, and on one core."""
    import multiprocessing as mp

    cfg = _study_config(STUDY[0], trials, extra)
    n_blocks, workers = len(blocks(cfg)), int(cfg.study.workers)
    shares = [list(range(w, n_blocks, workers)) for w in range(min(workers, n_blocks))]
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(len(shares)), ctx.Queue()
    procs = [
        ctx.Process(target=_floor_worker, args=(STUDY[0], trials, extra, share, barrier, results)) for share in shares
    ]
    for p in procs:
        p.start()
    parallel = max(results.get() for _ in procs)
    for p in procs:
        p.join()
    sims, n = _block_models(STUDY[0], trials, extra, list(range(n_blocks)))
    serial = sum(floor_numba(sim, run_cfg, n) for sim, run_cfg in sims)
    return {"parallel_s": parallel, "one_core_s": serial, "processes": len(shares), "blocks": n_blocks}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[1, 10, 100, 500, 1000])
    parser.add_argument("--floor-trials", type=int, default=500)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--study", default="fig6", help="the study to run (default fig6; e.g. arms)")
    parser.add_argument("--extra", nargs="*", default=[], help="more study overrides")
    parser.add_argument("--rounds", type=int, default=1, help="study + floor this many times for the ratio (median)")
    args = parser.parse_args(argv)
    STUDY[0] = args.study
    env = environment()
    print(f"{env}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for t in args.trials:
            row = run_study(t, Path(tmp), args.extra)
            rows.append(row)
            print(
                f"trials={t:5d}: wall {row['wall_s']:7.2f} s ({1e3 * row['per_trial_s']:7.1f} ms/trial), peak RSS "
                f"{row['peak_rss_total_MiB']:7.1f} MiB total (PSS {row['peak_pss_total_MiB']:7.1f} MiB), "
                f"{row['peak_rss_process_MiB']:6.1f} MiB largest process, "
                f"median exploit rms {row['median_exploit_rms_N']:.3f} N",
                flush=True,
            )
    floor = floor_seconds(args.floor_trials, args.extra)
    study = next((r for r in rows if r["trials"] == args.floor_trials), None)
    rounds, block_rounds = [], []
    if study:
        rounds.append(study["wall_s"] / floor["parallel_s"])
        block_rounds.append(study["slowest_block_s"] / floor["parallel_s"])
        for _ in range(args.rounds - 1):  # study (in a fresh folder: no resuming) and floor again, one after the other
            with tempfile.TemporaryDirectory() as tmp:
                again = run_study(args.floor_trials, Path(tmp), args.extra)
            parallel = floor_seconds(args.floor_trials, args.extra)["parallel_s"]
            rounds.append(again["wall_s"] / parallel)
            block_rounds.append(again["slowest_block_s"] / parallel)
        print(f"study / 2-process floor in {len(rounds)} rounds: " + ", ".join(f"{r:.2f}x" for r in rounds))
        print(
            "of which its slowest block's run (build, run loop, metrics; from the block files): "
            + ", ".join(f"{r:.2f}x" for r in block_rounds)
            + "; the rest is start-up (imports, config, workers), merge and figure"
        )
    print(
        f"\nfloor: bare mj_step of the study's {floor['blocks']} blocks ({args.floor_trials} trials) for its simulated "
        f"time: {floor['parallel_s']:.2f} s in {floor['processes']} processes at once, "
        f"{floor['one_core_s']:.2f} s on one core"
    )
    if study:
        ratio = float(np.median(rounds))
        print(
            f"{args.study} study with {args.floor_trials} trials: {study['wall_s']:.2f} s; median {ratio:.2f} x the "
            f"{floor['processes']}-process floor (target <= 1.8x: {'met' if ratio <= 1.8 else 'MISSED'}), "
            f"{study['wall_s'] / floor['one_core_s']:.2f} x the one-core floor"
        )
    big_memory = [r for r in rows if r["trials"] >= 1000]
    for r in big_memory:
        print(
            f"{r['trials']} trials: peak PSS {r['peak_pss_total_MiB']:.0f} MiB (target <= 1024 MiB: "
            f"{'met' if r['peak_pss_total_MiB'] <= 1024 else 'MISSED'}), "
            f"peak RSS summed {r['peak_rss_total_MiB']:.0f} MiB"
        )
    big = [r for r in rows if r["trials"] >= 100]
    if len(big) >= 2:
        a, b = big[0], big[-1]
        slope = (b["wall_s"] - a["wall_s"]) / (b["trials"] - a["trials"])
        print(
            f"marginal cost between {a['trials']} and {b['trials']} trials: {1e3 * slope:.1f} ms/trial; "
            f"fixed cost ~ {a['wall_s'] - slope * a['trials']:.1f} s"
        )
    if args.json:
        args.json.write_text(
            json.dumps(
                {"environment": env, "rows": rows, "floor_s": floor, "ratios": rounds, "block_ratios": block_rounds},
                indent=2,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
