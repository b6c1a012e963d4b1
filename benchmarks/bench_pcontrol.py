"""Wall time of a P-control run against the floor of bare MuJoCo stepping.

What is measured, for each batch size B (``--rigs``, default 1 and 500):

* **run**: the full :func:`hydromj.runner.run` loop of a P-control-only run of
  ``--seconds`` (default 50 s) simulated time, composed exactly like the CLI
  does: ``compose(["task=sine", "learn=false", f"task.baseline_s={T}",
  f"trials={B}"])``, ``progress=False``. ``run()`` builds its own MjModel; that
  build (``RigSimulator.__init__``: MjSpec attach + compile, MjData, name
  resolution) is timed on its own and *subtracted*, so "run loop" is everything
  else ``run()`` does: planning, hydraulics, ``mj_step``, metrics, trace, etc.
* **floor (py)**: the *same* model (the one that ``run()`` just built, reset
  to the run's initial state, with the motor forces held at their static
  balance) stepped the same number of times by a plain Python loop
  ``for _ in range(n): mujoco.mj_step(model, data)``.
* **floor (numba)**: the same loop inside a numba function calling MuJoCo's C
  ``mj_step`` through :data:`hydromj.mujoco_c.mj_step` on
  ``model._address, data._address``; no hydraulics, no interpreter per step.

The ratios run/floor say how much the hydraulics + the Python driving code
cost on top of the rigid-body physics alone. Per-step costs are reported in
microseconds per rig (wall time / steps / B).

Model compilation and numba JIT compilation are kept out of every timing: a
short warm-up run (B = 1, and B = 2 if any B > 1: the two compile separate
kernel signatures) compiles the simulator's kernel first (the script checks
that no new kernel signature gets compiled during a timed run), the numba
floor function is called once before it is timed, and each model is built
before its floors are timed.

Unless ``--no-breakdown`` is given, each run is repeated once more with timers
around ``RigSimulator.step`` and the numba kernel it calls, to show where the
wall time goes: numba kernel (hydraulics + mj_step), Python glue in
``RigSimulator.step`` (allocation, finiteness checks), and the rest of
``runner.run`` (planning, references, records, metrics, trace). The headline
numbers come from the un-instrumented run.

Run from the repository root, in the project's environment::

    python benchmarks/bench_pcontrol.py                      # B = 1 and 500, 50 s
    python benchmarks/bench_pcontrol.py --rigs 1 10 100 --seconds 10
    python benchmarks/bench_pcontrol.py --json bench.json    # also write numbers
    python benchmarks/bench_pcontrol.py --repeat 3           # best of 3 (noisy machines)
    python benchmarks/bench_pcontrol.py --rig rig=chain rig.n_rams=3   # N = 3 rams

With the defaults it takes one to two minutes (most of it B = 500).
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path
from typing import Any

# Run as a script from a source checkout (the package need not be installed);
# the shared benchmark machinery lives next to this file.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import best_run, environment, print_table, print_us_per_step_rig, run_against_floors, write_results_json  # noqa: E402

from hydromj import config as config_mod  # noqa: E402
from hydromj import runner  # noqa: E402

RIG_OVERRIDES: list[str] = []
"""Extra overrides choosing the rig (``--rig rig=chain rig.n_rams=3``)."""


def _compose(seconds: float, n_rigs: int):
    return config_mod.compose(
        ["task=sine", "learn=false", f"task.baseline_s={seconds}", f"trials={n_rigs}", *RIG_OVERRIDES]
    )


def bench_one(n_rigs: int, seconds: float, breakdown: bool, repeat: int = 1) -> dict[str, Any]:
    """All numbers for one batch size (best of ``repeat`` for run and floors)."""
    cfg = _compose(seconds, n_rigs)
    dt = float(cfg.sim.dt)
    n_steps = int(round(float(cfg.task.baseline_s) / dt))
    n_periods = n_steps // config_mod.substeps(cfg)

    row: dict[str, Any] = {
        "rigs": n_rigs,
        "sim_seconds": seconds,
        "dt": dt,
        "steps": n_steps,
        "periods": n_periods,
        **run_against_floors(cfg, n_steps=n_steps, n_rigs=n_rigs, sim_seconds=seconds, repeat=repeat),
    }

    if breakdown:
        wall, probe = best_run(cfg, repeat, timed=("sim_step", "kernel"))
        loop = wall - probe.build_s
        step_s, kernel_s, calls = probe.seconds("sim_step"), probe.seconds("kernel"), probe.calls("sim_step")
        row["breakdown"] = {
            "run_loop_s": loop,
            "kernel_s": kernel_s,
            "step_glue_s": step_s - kernel_s,
            "runner_glue_s": loop - step_s,
            "step_calls": calls,
            "kernel_us_per_period": 1e6 * kernel_s / max(calls, 1),
            "step_glue_us_per_period": 1e6 * (step_s - kernel_s) / max(calls, 1),
            "runner_glue_us_per_period": 1e6 * (loop - step_s) / max(calls, 1),
        }
        del probe
    gc.collect()
    return row


def _print_tables(rows: list[dict[str, Any]], seconds: float) -> None:
    n = rows[0]["steps"]
    print()
    print(
        f"P-control run of {seconds:g} s simulated = {n} physics steps of {rows[0]['dt'] * 1e3:g} ms "
        f"({rows[0]['periods']} control periods)"
    )
    print("run loop = runner.run wall time minus its model build; floors step the same model n times")
    print()
    head = (
        f"{'B':>5} {'build[s]':>9} {'run loop[s]':>11} {'floor py[s]':>11} {'floor nb[s]':>11} "
        f"{'run/py':>7} {'run/nb':>7} {'x realtime':>10}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        print(
            f"{r['rigs']:>5} {r['model_build_s']:>9.3f} {r['run_loop_s']:>11.3f} {r['floor_python_s']:>11.3f} "
            f"{r['floor_numba_s']:>11.3f} {r['ratio_run_over_python']:>7.2f} {r['ratio_run_over_numba']:>7.2f} "
            f"{r['realtime_factor']:>10.2f}"
        )
    print()
    print_us_per_step_rig(rows, "rigs")
    if any("breakdown" in r for r in rows):
        print()
        print("where the run loop goes (separate, instrumented run):")
        print_table(
            f"{'B':>5} {'loop[s]':>8} {'kernel[s]':>10} {'step glue[s]':>13} {'runner glue[s]':>15} "
            f"{'kernel %':>9} {'glue us/period':>15}",
            (
                f"{r['rigs']:>5} {b['run_loop_s']:>8.3f} {b['kernel_s']:>10.3f} {b['step_glue_s']:>13.3f} "
                f"{b['runner_glue_s']:>15.3f} {100 * b['kernel_s'] / b['run_loop_s']:>8.1f}% "
                f"{b['step_glue_us_per_period'] + b['runner_glue_us_per_period']:>15.1f}"
                for r in rows
                if (b := r.get("breakdown")) is not None
            ),
        )
        print("kernel = numba run_steps (hydraulics RK4 + mj_step1/2); step glue = rest of RigSimulator.step;")
        print("runner glue = rest of runner.run (plan, references, records, metrics, trace)")
    print()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, nargs="+", default=[1, 500], help="batch sizes B (default: 1 500)")
    parser.add_argument("--seconds", type=float, default=50.0, help="simulated seconds per run (default: 50)")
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
    parser.add_argument("--rig", nargs="*", default=[], metavar="KEY=VALUE", help="overrides choosing the rig")
    args = parser.parse_args(argv)
    RIG_OVERRIDES[:] = args.rig
    if any(b < 1 for b in args.rigs):
        parser.error("--rigs: every B must be >= 1")
    if args.repeat < 1:
        parser.error("--repeat: must be >= 1")
    try:
        _compose(args.seconds, 1)
    except config_mod.ConfigError as exc:
        parser.error(f"--seconds {args.seconds:g}: {exc}")

    env = environment()
    print(
        f"mujoco {env['mujoco']}, numba {env['numba']}, numpy {env['numpy']}, python {env['python']}; "
        f"{env['cpu']} ({env['cpu_count']} cpus)"
    )

    # Warm-up: compile the simulator's numba kernel (and import/compose paths).
    # B = 1 and B > 1 compile separate kernel signatures (for B = 1 the packed
    # parameter array is a read-only broadcast view), so warm up both.
    t0 = time.perf_counter()
    for n_rigs in sorted({min(b, 2) for b in args.rigs}):
        runner.run(_compose(0.1, n_rigs), progress=False)
    print(f"warm-up (JIT compile) runs: {time.perf_counter() - t0:.2f} s")

    rows = []
    for n_rigs in args.rigs:
        t0 = time.perf_counter()
        rows.append(bench_one(n_rigs, args.seconds, args.breakdown, args.repeat))
        print(f"B={n_rigs}: done in {time.perf_counter() - t0:.1f} s", flush=True)
    _print_tables(rows, args.seconds)

    write_results_json(
        args.json,
        {
            "environment": env,
            "args": {
                "rigs": args.rigs,
                "seconds": args.seconds,
                "repeat": args.repeat,
                "breakdown": args.breakdown,
                "rig": args.rig,
            },
            "results": rows,
        },
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
