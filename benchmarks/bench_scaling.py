"""Load cells that scale linearly with the batch: cost per rig-step at B = 100 and B = 1000.

Every rig's load cells and spring forces are ``ForceProbe``s: a few actuator
forces summed inside the compiled loop, O(1) per rig. MuJoCo's
``tendonactuatorfrc`` sensor (what the rig once used) sums over every actuator
of the model, so B rigs in one model paid O(B^2). This script times a P-only
run of each rig at B = 100 and B = 1000 (model build excluded) against bare
MuJoCo stepping of the same model, and, for comparison, the same model with one
``tendonactuatorfrc`` sensor per rig added back::

    python benchmarks/bench_scaling.py                       # paper rig and N = 3, 5 s simulated, best of 3
    python benchmarks/bench_scaling.py --rigs 100 1000 --seconds 2 --json scaling.json

Target: per rig-step cost at B = 1000 within 1.2x of B = 100 for every rig.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import environment, floor_numba, print_table, run_against_floors, write_results_json  # noqa: E402

from hydromj import config as config_mod  # noqa: E402
from hydromj import runner  # noqa: E402
from hydromj.simulator import RigSimulator  # noqa: E402

RIGS = {"paper rig (N = 2)": ["task=sine"], "chain N = 3": ["task=sine", "rig=chain", "rig.n_rams=3"]}


def _sensor_floor(overrides: list[str], n_rigs: int, n_steps: int) -> float:  # noqa: D103
    """Bare stepping of the same batch with one tendonactuatorfrc sensor per rig added (the old load cell)."""
    cfg = config_mod.compose([*overrides, "learn=false", f"trials={n_rigs}"])
    rig = config_mod.rig_description(cfg)
    spec = rig.spec.copy()
    spec.add_sensor(
        name="tendon_load_cell",
        type=mujoco.mjtSensor.mjSENS_TENDONACTFRC,
        objtype=mujoco.mjtObj.mjOBJ_TENDON,
        objname="spring1_length",
    )
    sim = RigSimulator(rig.__class__(**{**rig.__dict__, "spec": spec}), n_rigs, timestep=float(cfg.sim.dt))
    floor_numba(sim, cfg, 10)
    return floor_numba(sim, cfg, n_steps)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, nargs=2, default=[100, 1000], metavar=("SMALL", "LARGE"))
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs and floors (default: 3)")
    args = parser.parse_args(argv)
    env = environment()
    print(f"mujoco {env['mujoco']}, numba {env['numba']}; {env['cpu']} ({env['cpu_count']} cpus)")
    for overrides in RIGS.values():  # JIT warm-up
        runner.run(config_mod.compose([*overrides, "learn=false", "task.baseline_s=0.1", "trials=2"]), progress=False)
    rows = []
    for name, overrides in RIGS.items():
        for n_rigs in args.rigs:
            cfg = config_mod.compose(
                [*overrides, "learn=false", f"task.baseline_s={args.seconds:g}", f"trials={n_rigs}"]
            )
            n_steps = int(round(args.seconds / float(cfg.sim.dt)))
            t0 = time.perf_counter()
            row = run_against_floors(cfg, n_steps=n_steps, n_rigs=n_rigs, sim_seconds=args.seconds, repeat=args.repeat)
            sensor = min(_sensor_floor(overrides, n_rigs, n_steps) for _ in range(args.repeat))
            row.update(rig=name, rigs=n_rigs, sensor_floor_us_per_step_rig=1e6 * sensor / n_steps / n_rigs)
            rows.append(row)
            print(f"{name}, B = {n_rigs}: {time.perf_counter() - t0:.1f} s", flush=True)
    print()
    print_table(
        f"{'rig':<18} {'B':>5} {'run us/step/rig':>16} {'floor us/step/rig':>18} {'run/floor':>10} "
        f"{'floor + tendonactuatorfrc':>26}",
        (
            f"{r['rig']:<18} {r['rigs']:>5} {r['run_loop_us_per_step_rig']:>16.3f} "
            f"{r['floor_numba_us_per_step_rig']:>18.3f} "
            f"{r['ratio_run_over_numba']:>10.2f} {r['sensor_floor_us_per_step_rig']:>26.3f}"
            for r in rows
        ),
    )
    print()
    for name in RIGS:
        small, large = [r for r in rows if r["rig"] == name]
        growth = large["run_loop_us_per_step_rig"] / small["run_loop_us_per_step_rig"]
        sensor_growth = large["sensor_floor_us_per_step_rig"] / small["sensor_floor_us_per_step_rig"]
        print(
            f"{name}: per rig-step cost B = {large['rigs']} / B = {small['rigs']}: {growth:.2f}x "
            f"(target <= 1.2x, {'met' if growth <= 1.2 else 'MISSED'}); with the tendonactuatorfrc sensor the "
            f"floor alone grows {sensor_growth:.2f}x"
        )
    write_results_json(args.json, {"environment": env, "args": vars(args) | {"json": str(args.json)}, "results": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
