"""Wall time of a learning run against the floor of bare MuJoCo stepping.

What is measured, for each trial count B (``--trials``, default 1 and 500):

* **run**: the full :func:`hydromj.runner.run` loop of one learning run of the
  default protocol (10 s P control, 30 s learning, 10 s exploit = 50 s
  simulated), composed exactly like the CLI does:
  ``compose(["task=sine", "record.mcap=false", f"trials={B}"])``,
  ``progress=False``. ``--seconds T`` other than 50 scales the three phases
  1 : 3 : 1 (each rounded to the learning period). ``run()`` builds its own
  MjModel; that build (``RigSimulator.__init__``) is timed on its own and
  *subtracted*, so "run loop" is everything else ``run()`` does: planning,
  the SRV learners (torch), reward, safety, hydraulics, ``mj_step``, metrics,
  trace.
* **floor (py)** and **floor (numba)**: the *same* model (the one ``run()``
  just built, reset to the run's initial state with the motor forces held at
  their static balance) stepped the same number of physics steps with no
  controller, by a Python loop over ``mujoco.mj_step`` and by a numba loop
  calling MuJoCo's C ``mj_step`` (``benchmarks/common.py``, shared with
  ``bench_pcontrol.py``).

Targets, printed next to the ratios run loop / floor: one trial within 10x its
floor, 500 trials within 2x. The verdict is given against both floors; the
numba floor (no interpreter per step) is the strict one.

Model compilation and numba JIT compilation are kept out of every timing:
short warm-up learning runs (B = 1, and B = 2 if any B > 1: the simulator's
kernel compiles separate signatures for them; they also take torch's first-call
costs) come first, the script warns if a kernel signature gets compiled during
a timed run, the numba floor function is called once before it is timed, and
each model is built before its floors are timed.

Unless ``--no-breakdown`` is given, each run is repeated once more with
``time.perf_counter`` timers around ``LearningLoop.step``, ``SRVTeam.act``,
``SRVTeam.learn``, ``torch.autograd.grad`` (the backward pass inside
``learn``), ``RigSimulator.step`` and the numba kernel it calls, to show where
the wall time goes (exclusive shares):

* act: ``SRVTeam.act`` (forward passes of both networks, noise, signals);
* learn backward: ``torch.autograd.grad`` inside ``SRVTeam.learn``;
* learn other: the rest of ``SRVTeam.learn`` (SRV error, objective, weight updates);
* learning other: the rest of ``LearningLoop.step`` (reward, communication,
  safety rule: triggers, save windows, restores);
* kernel: numba ``_run_steps`` (hydraulics RK4 + ``mj_step``);
* step glue: the rest of ``RigSimulator.step`` (allocation, finiteness checks);
* runner glue: the rest of ``runner.run`` (plan, references, corrections to
  strokes, records, metrics, runaway watch, trace, learner construction).

The headline numbers come from the un-instrumented run; the instrumented loop
time is printed too, so the timers' own cost is visible. ``--cprofile`` adds a
cProfile run per B and prints its top functions by own time.

The 1-minute load average before and after each B is printed (and kept in the
JSON): on a busy machine every number is slower, and torch's OpenMP threads
(which spin-wait for each other) far more than the rest, so a breakdown taken
under load can put seconds into "learning other" that a quiet machine does not
show.

Run from the repository root, in the project's environment::

    python benchmarks/bench_learning.py                        # B = 1 and 500, 50 s
    python benchmarks/bench_learning.py --trials 1 10 --seconds 10
    python benchmarks/bench_learning.py --json bench.json      # also write numbers
    python benchmarks/bench_learning.py --repeat 3             # best of 3 (noisy machines)

With the defaults it takes two to three minutes on a 2-core machine (most of it B = 500).
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import io
import math
import pstats
import sys
import time
from pathlib import Path
from typing import Any

# Run as a script from a source checkout (the package need not be installed);
# the shared benchmark machinery lives next to this file.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from common import (
    best_run,
    environment,
    floor_numba,
    load_average,
    print_table,
    print_us_per_step_rig,
    run_against_floors,
    timed_run,
    write_results_json,
)  # noqa: E402

from hydromj import config as config_mod  # noqa: E402
from hydromj import runner  # noqa: E402

DEFAULT_SECONDS = 50.0
TARGETS = {1: 10.0, 500: 2.0}
"""B -> the largest allowed ratio run loop / floor."""

_BREAKDOWN_POINTS = ("learning_step", "act", "learn", "autograd", "sim_step", "kernel")


def _phase_overrides(seconds: float, period: float) -> list[str]:
    """``task.*_s`` overrides that scale the default 10 + 30 + 10 s protocol to ``seconds``."""
    if seconds == DEFAULT_SECONDS:
        return []
    shares = {"baseline_s": 1.0, "learn_s": 3.0, "exploit_s": 1.0}
    total = sum(shares.values())
    out = []
    for key, share in shares.items():
        value = max(1, round(seconds * share / total / period)) * period
        out.append(f"task.{key}={value:.9g}")
    return out


RIG: list[str] = []
"""Overrides choosing the rig (``--rig``), appended to every composed config."""


def _compose(seconds: float, n_trials: int, *, phases: list[str] | None = None, learn: bool = True):
    base = ["task=sine", "record.mcap=false", f"trials={n_trials}", *RIG]
    if phases is None:
        period = config_mod.learning_period(config_mod.compose(base))
        phases = _phase_overrides(seconds, period)
    cfg = config_mod.compose(base + phases)
    if learn:
        return cfg
    # P control only over the same simulated time (learn=false runs the baseline phase alone).
    total = float(cfg.task.baseline_s) + float(cfg.task.learn_s) + float(cfg.task.exploit_s)
    return config_mod.compose(base + phases + ["learn=false", f"task.baseline_s={total:.9g}"])


def _learning_overhead(cfg_learn, cfg_plain, row: dict[str, Any], repeat: int) -> dict[str, Any]:
    """What learning adds: the learning run loop less the same protocol's P-only run loop, per trial-step of the
    phases with learners (learning + exploit), against the floor's cost per rig-step.

    Timed in rounds (learning run, P-only run, floor of the learning run's model, one after another), the
    ratio taken within each round and the median over ``max(repeat, 3)`` rounds: the difference of two runs
    timed minutes apart on this machine is mostly its drift.
    """
    trials, dt = row["trials"], row["dt"]
    plain_steps = int(round(sum(p.t_end_s - p.t_start_s for p in runner.protocol(cfg_plain)) / dt))
    if plain_steps != row["steps"]:
        raise RuntimeError(f"the P-only run has {plain_steps} steps, the learning run {row['steps']}")
    learner_steps = int(round((row["learn_s"] + row["exploit_s"]) / dt))
    extra, ratios, plain_loops = [], [], []
    for _ in range(max(repeat, 3)):
        learn_wall, probe = timed_run(cfg_learn)
        learn_loop, sim = learn_wall - probe.build_s, probe.sim
        del probe
        plain_wall, probe = timed_run(cfg_plain)
        plain_loop = plain_wall - probe.build_s
        del probe
        floor = floor_numba(sim, cfg_learn, row["steps"])
        del sim
        extra_us = 1e6 * (learn_loop - plain_loop) / (trials * learner_steps)
        extra.append(extra_us)
        ratios.append(extra_us / (1e6 * floor / (trials * row["steps"])))
        plain_loops.append(plain_loop)
    return {
        "p_only_run_loop_s": float(np.median(plain_loops)),
        "learning_overhead_us_per_trial_step": float(np.median(extra)),
        "learning_overhead_over_floor": float(np.median(ratios)),
        "learning_overhead_over_floor_rounds": ratios,
    }


def _protocol_numbers(cfg) -> dict[str, Any]:
    dt = float(cfg.sim.dt)
    period = config_mod.learning_period(cfg)
    b, l, e = (float(cfg.task[k]) for k in ("baseline_s", "learn_s", "exploit_s"))
    total = b + l + e
    n_steps = int(round(total / dt))
    return {
        "sim_seconds": total,
        "baseline_s": b,
        "learn_s": l,
        "exploit_s": e,
        "dt": dt,
        "steps": n_steps,
        "periods": n_steps // config_mod.substeps(cfg),
        "learning_instants": int(round((l + e) / period)),
        "updates": int(round(l / period)),
    }


def _breakdown(cfg, repeat: int) -> dict[str, Any]:
    wall, probe = best_run(cfg, repeat, timed=_BREAKDOWN_POINTS)
    loop = wall - probe.build_s
    s = probe.seconds
    parts = {
        "act_s": s("act"),
        "learn_backward_s": s("autograd"),
        "learn_other_s": s("learn") - s("autograd"),
        "learning_other_s": s("learning_step") - s("act") - s("learn"),
        "kernel_s": s("kernel"),
        "step_glue_s": s("sim_step") - s("kernel"),
        "runner_glue_s": loop - s("learning_step") - s("sim_step"),
    }
    out: dict[str, Any] = {
        "run_loop_s": loop,
        "learning_step_s": s("learning_step"),
        "learn_s": s("learn"),
        "sim_step_s": s("sim_step"),
        **parts,
        "calls": {name: probe.calls(name) for name in _BREAKDOWN_POINTS},
    }
    out["percent"] = {k[:-2]: 100.0 * v / loop for k, v in parts.items()}
    instants = max(probe.calls("learning_step"), 1)
    periods = max(probe.calls("sim_step"), 1)
    out["us_per_learning_instant"] = {
        "learning_step": 1e6 * s("learning_step") / instants,
        "act": 1e6 * s("act") / max(probe.calls("act"), 1),
        "learn": 1e6 * s("learn") / max(probe.calls("learn"), 1),
        "backward": 1e6 * s("autograd") / max(probe.calls("autograd"), 1),
    }
    out["us_per_period"] = {
        "kernel": 1e6 * s("kernel") / periods,
        "step_glue": 1e6 * parts["step_glue_s"] / periods,
        "runner_glue": 1e6 * parts["runner_glue_s"] / periods,
    }
    del probe
    return out


def _cprofile(cfg, top: int) -> str:
    gc.collect()
    prof = cProfile.Profile()
    prof.enable()
    runner.run(cfg, progress=False)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    return buf.getvalue().rstrip()


def bench_one(n_trials: int, seconds: float, breakdown: bool, repeat: int = 1, cprofile_top: int = 0) -> dict[str, Any]:
    """All numbers for one trial count (best of ``repeat`` for run and floors)."""
    cfg = _compose(seconds, n_trials)
    proto = _protocol_numbers(cfg)
    n_steps = proto["steps"]

    row: dict[str, Any] = {
        "trials": n_trials,
        **proto,
        **run_against_floors(cfg, n_steps=n_steps, n_rigs=n_trials, sim_seconds=proto["sim_seconds"], repeat=repeat),
    }
    row.update(_learning_overhead(cfg, _compose(seconds, n_trials, learn=False), row, repeat))
    target = TARGETS.get(n_trials)
    row["target_ratio"] = target
    if target is not None:
        row["target_met_numba"] = bool(row["ratio_run_over_numba"] <= target)
        row["target_met_python"] = bool(row["ratio_run_over_python"] <= target)

    if breakdown:
        row["breakdown"] = _breakdown(cfg, repeat)
    if cprofile_top > 0:
        row["cprofile"] = _cprofile(cfg, cprofile_top)
    gc.collect()
    return row


def _verdict(r: dict[str, Any], key: str) -> str:
    if r.get("target_ratio") is None:
        return "-"
    return "met" if r[key] else "MISSED"


def _print_tables(rows: list[dict[str, Any]]) -> None:
    r0 = rows[0]
    print()
    print(
        f"learning run of {r0['sim_seconds']:g} s simulated ({r0['baseline_s']:g} s P + {r0['learn_s']:g} s learning "
        f"+ {r0['exploit_s']:g} s exploit) = {r0['steps']} physics steps of {r0['dt'] * 1e3:g} ms "
        f"({r0['periods']} control periods, {r0['learning_instants']} learning instants, {r0['updates']} updates)"
    )
    print("run loop = runner.run wall time minus its model build; floors step the same model n times, no controller")
    print()
    head = (
        f"{'B':>5} {'build[s]':>9} {'run loop[s]':>11} {'floor py[s]':>11} {'floor nb[s]':>11} "
        f"{'run/py':>7} {'run/nb':>7} {'target':>7} {'vs nb':>7} {'vs py':>7} {'x realtime':>10}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        target = "-" if r["target_ratio"] is None else f"<={r['target_ratio']:g}x"
        print(
            f"{r['trials']:>5} {r['model_build_s']:>9.3f} {r['run_loop_s']:>11.3f} {r['floor_python_s']:>11.3f} "
            f"{r['floor_numba_s']:>11.3f} {r['ratio_run_over_python']:>7.2f} {r['ratio_run_over_numba']:>7.2f} "
            f"{target:>7} {_verdict(r, 'target_met_numba'):>7} {_verdict(r, 'target_met_python'):>7} "
            f"{r['realtime_factor']:>10.2f}"
        )
    print()
    print_us_per_step_rig(rows, "trials")
    print()
    print_table(
        f"{'B':>5} {'P-only loop[s]':>15} {'learning adds us/trial-step':>28} {'floor us/rig-step':>18} "
        f"{'ratio':>6} {'target':>7}",
        (
            f"{r['trials']:>5} {r['p_only_run_loop_s']:>15.3f} {r['learning_overhead_us_per_trial_step']:>28.3f} "
            f"{r['floor_numba_us_per_step_rig']:>18.3f} {r['learning_overhead_over_floor']:>6.2f} "
            f"{'< 0.5' if r['trials'] >= 125 else '-':>7}"
            for r in rows
        ),
    )
    print("learning adds = (learning run loop - P-only run loop of the same protocol) / (B x steps with learners);")
    print("ratio = that over the numba floor per rig-step, timed in rounds (learning, P only, floor), median")
    if any("breakdown" in r for r in rows):
        print()
        print("where the run loop goes (separate, instrumented run; seconds and % of its loop):")
        cols = [
            ("act", "act_s"),
            ("backward", "learn_backward_s"),
            ("learn oth", "learn_other_s"),
            ("loop oth", "learning_other_s"),
            ("kernel", "kernel_s"),
            ("step glue", "step_glue_s"),
            ("runner glue", "runner_glue_s"),
        ]
        broken = [(r, r["breakdown"]) for r in rows if r.get("breakdown") is not None]
        print_table(
            f"{'B':>5} {'loop[s]':>8} " + " ".join(f"{name:>15}" for name, _ in cols),
            (
                f"{r['trials']:>5} {b['run_loop_s']:>8.3f} "
                + " ".join(f"{b[key]:7.3f} {100 * b[key] / b['run_loop_s']:5.1f}%".rjust(15) for _, key in cols)
                for r, b in broken
            ),
        )
        print()
        print_table(
            f"{'B':>5} {'LearningLoop.step[s]':>21} {'= act':>8} {'+ learn':>8} {'(bwd)':>8} {'+ other':>8} "
            f"{'us/instant':>11} {'act us':>8} {'learn us':>9} {'bwd us':>8}",
            (
                f"{r['trials']:>5} {b['learning_step_s']:>21.3f} {b['act_s']:>8.3f} {b['learn_s']:>8.3f} "
                f"{b['learn_backward_s']:>8.3f} {b['learning_other_s']:>8.3f} {u['learning_step']:>11.1f} "
                f"{u['act']:>8.1f} {u['learn']:>9.1f} {u['backward']:>8.1f}"
                for r, b in broken
                for u in [b["us_per_learning_instant"]]
            ),
        )
        print()
        print_table(
            f"{'B':>5} {'kernel us/period':>17} {'step glue us/period':>20} {'runner glue us/period':>22}",
            (
                f"{r['trials']:>5} {u['kernel']:>17.1f} {u['step_glue']:>20.1f} {u['runner_glue']:>22.1f}"
                for r, b in broken
                for u in [b["us_per_period"]]
            ),
        )
        print()
        print("act = SRVTeam.act; backward = torch.autograd.grad in SRVTeam.learn; learn oth = rest of SRVTeam.learn;")
        print("loop oth = rest of LearningLoop.step (reward, comm, safety); kernel = numba _run_steps (hydraulics RK4")
        print("+ mj_step); step glue = rest of RigSimulator.step; runner glue = rest of runner.run (plan, references,")
        print("records, metrics, runaway watch, trace, learner construction)")
    for r in rows:
        if "cprofile" in r:
            print()
            print(f"cProfile, B={r['trials']} (top by own time):")
            print(r["cprofile"])
    print()


def _print_load(rows: list[dict[str, Any]], cpu_count: int | None) -> None:
    loads = [(r["trials"], r["load_average"]) for r in rows if r.get("load_average", {}).get("before") is not None]
    if not loads:
        return
    text = ", ".join(f"B={b}: {la['before']:.2f} -> {la['after']:.2f}" for b, la in loads)
    print(f"1-min load average over each B (this benchmark itself adds ~1): {text}")
    worst = max(max(la["before"], la["after"]) for _, la in loads)
    if cpu_count and worst > cpu_count:
        print(
            f"note: the machine was busy (load {worst:.1f} > {cpu_count} cpus): other processes slow every "
            "timing, torch's OpenMP threads most; rerun on a quiet machine for clean numbers"
        )
    print()


def main(argv: list[str] | None = None) -> int:
    torch.set_num_threads(1)  # as the entry points (hydromj.train, hydromj.study) do
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, nargs="+", default=[1, 500], help="trial counts B (default: 1 500)")
    parser.add_argument(
        "--seconds",
        type=float,
        default=DEFAULT_SECONDS,
        help="simulated seconds per run, phases 1 : 3 : 1 (default: 50 = 10 + 30 + 10)",
    )
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the numbers as JSON")
    parser.add_argument(
        "--repeat", type=int, default=1, help="time run and floors this many times each and keep the best (default: 1)"
    )
    parser.add_argument(
        "--no-breakdown",
        dest="breakdown",
        action="store_false",
        help="skip the instrumented run that splits the wall time",
    )
    parser.add_argument(
        "--rig",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="overrides choosing the rig (e.g. rig=chain rig.n_rams=3; rig=two_arms task=carry)",
    )
    parser.add_argument(
        "--cprofile",
        type=int,
        default=0,
        metavar="TOP",
        help="also run each B under cProfile and print its TOP functions by own time (default: off)",
    )
    args = parser.parse_args(argv)
    RIG[:] = args.rig
    if any(b < 1 for b in args.trials):
        parser.error("--trials: every B must be >= 1")
    if args.repeat < 1:
        parser.error("--repeat: must be >= 1")
    if not math.isfinite(args.seconds) or args.seconds <= 0:
        parser.error("--seconds: must be a number > 0")
    try:
        _compose(args.seconds, 1)
    except config_mod.ConfigError as exc:
        parser.error(f"--seconds {args.seconds:g}: {exc}")

    env = environment()
    env["torch"] = torch.__version__
    env["torch_threads"] = torch.get_num_threads()
    print(
        f"mujoco {env['mujoco']}, numba {env['numba']}, numpy {env['numpy']}, torch {env['torch']} "
        f"({env['torch_threads']} threads), python {env['python']}; {env['cpu']} ({env['cpu_count']} cpus)"
    )

    # Warm-up: compile the simulator's numba kernel and take torch's first-call
    # costs. B = 1 and B > 1 compile separate kernel signatures, so warm up both;
    # 1.1 s of learning completes a rollback save window.
    t0 = time.perf_counter()
    warm_phases = ["task.baseline_s=0.1", "task.learn_s=1.1", "task.exploit_s=0.1"]
    for n_trials in sorted({min(b, 2) for b in args.trials}):
        runner.run(_compose(0.0, n_trials, phases=warm_phases), progress=False)
    print(f"warm-up (JIT compile) runs: {time.perf_counter() - t0:.2f} s")

    rows = []
    for n_trials in args.trials:
        t0 = time.perf_counter()
        load_before = load_average()
        rows.append(bench_one(n_trials, args.seconds, args.breakdown, args.repeat, args.cprofile))
        rows[-1]["load_average"] = {"before": load_before, "after": load_average()}
        print(f"B={n_trials}: done in {time.perf_counter() - t0:.1f} s", flush=True)
    _print_tables(rows)
    _print_load(rows, env["cpu_count"])

    write_results_json(
        args.json,
        {
            "environment": env,
            "args": {
                "trials": args.trials,
                "seconds": args.seconds,
                "repeat": args.repeat,
                "breakdown": args.breakdown,
                "cprofile": args.cprofile,
            },
            "targets": {str(k): v for k, v in TARGETS.items()},
            "results": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
