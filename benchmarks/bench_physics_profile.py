"""Where the P-only physics loop spends its time beyond MuJoCo: ``python benchmarks/bench_physics_profile.py``.

For each B (``--rigs``, default 125 and 500) it builds the run's own batch
(:class:`hydromj.runner.Episode` of ``task=sine learn=false``) and times, on
that one model, for ``--seconds`` of simulated time, each part once per round
(``--repeat`` rounds; the table shows each part's median over the rounds of its
ratio to bare stepping in the same round, so a drift of the machine's speed
between rounds cancels):

* **mj_step**: bare MuJoCo stepping in a numba loop (the floor);
* **mj_step1 + mj_step2**: MuJoCo's own split of the step, which the coupled
  loop needs to put the cylinder forces in between (at rest, as the floor);
* **moving**: the same split stepping with the actuator controls set, period by
  period, to the forces the run's cylinders produced: MuJoCo moving the rigs as
  the run does, without the hydraulics (at rest MuJoCo has less to do);
* **hydraulics**: the kernel's batched RK4 of every cylinder (``servo.rk4_ram_steps``
  with its constants), strokes and commands held, no MuJoCo: the valve and
  chamber arithmetic alone;
* **kernel**: the whole compiled loop (``RigSimulator.step`` one control
  period at a time, as the run calls it): moving + hydraulics + the rest
  (sampling and holding the commands, encoder readings, fault checks, forces
  into MuJoCo, force probes, pressure sensors), which is what is left after
  the two above;
* **run loop**: ``Episode.advance`` over the same periods; less the time
  inside ``RigSimulator.step`` that is the Python glue per period (plan,
  references, kinematics, metrics, trace copies, records).

Friction loss, the extended model's sub-steps and the supply are off in this
rig (their branches cost a comparison per cylinder-step). Numbers on a busy
machine are noisy: compare within one run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import environment, floor_numba, print_table, reset_like_run, write_results_json  # noqa: E402

from hydromj import config, mujoco_c, runner  # noqa: E402
from hydromj.hydraulics import servo  # noqa: E402

_STEP1, _STEP2 = mujoco_c.mj_step1, mujoco_c.mj_step2


@numba.njit(nogil=True)
def _split_steps(model_ptr: int, data_ptr: int, n: int) -> None:
    for _ in range(n):
        _STEP1(model_ptr, data_ptr)
        _STEP2(model_ptr, data_ptr)


@numba.njit(nogil=True)
def _replay(model_ptr: int, data_ptr: int, ctrl: np.ndarray, held_ctrl: np.ndarray, steps_per_row: int) -> None:
    """mj_step1 + mj_step2 with the actuator controls set from ``held_ctrl`` row by row (one row per period)."""
    for k in range(held_ctrl.shape[0]):
        for i in range(ctrl.shape[0]):
            ctrl[i] = held_ctrl[k, i]
        for _ in range(steps_per_row):
            _STEP1(model_ptr, data_ptr)
            _STEP2(model_ptr, data_ptr)


@numba.njit(nogil=True)
def _hydraulics_alone(constants, rows, x, y, v, u, dt: float, work, n: int) -> None:
    for _ in range(n):
        servo.rk4_ram_steps(constants, rows, x, y, v, u, dt, work)


def profile(n_rigs: int, seconds: float, repeat: int) -> dict[str, float]:
    """Median seconds of each part (``<part>_x``: median ratio to mj_step) at B = ``n_rigs`` over ``repeat`` rounds."""
    cfg = config.compose(["task=sine", "learn=false", f"task.baseline_s={seconds}", f"trials={n_rigs}"])
    episode = runner.Episode(cfg, trace_rigs=(0,))
    sim = episode.sim
    n_steps = int(round(seconds / float(cfg.sim.dt)))
    periods = episode.n_periods
    model, data = sim.model, sim.data
    correction = np.zeros((n_rigs, episode.n_rams))
    # Inputs of the hydraulics alone: the run's own cylinders at its start.
    params = sim.hydraulics.params
    rigs, cyls = np.divmod(np.arange(params.shape[0] * params.shape[1]), params.shape[1])
    constants = servo.ram_constants(params, rigs, cyls)
    rows = servo.packed_rows(params, rigs, cyls)
    x0 = np.ascontiguousarray(sim.hydraulics.states.reshape(-1, 4).T)
    y = np.full(rigs.size, 0.24)
    v = np.zeros(rigs.size)
    u = np.full(rigs.size, 0.5)
    work = np.empty((21, rigs.size))
    _split_steps(model._address, data._address, 1)  # compile
    _hydraulics_alone(constants, rows, x0.copy(), y, v, u, 1e-3, work, 1)
    # The run's own cylinder forces, one row per control period: replayed into MuJoCo they move the rigs
    # as the run does (MuJoCo's cost while moving), with no hydraulics.
    episode.reset()
    held_ctrl = np.empty((periods, model.nu))
    for k in range(periods):
        episode.advance(correction)
        held_ctrl[k] = data.ctrl
    _replay(model._address, data._address, data.ctrl, held_ctrl[:1], 1)
    rounds: list[dict[str, float]] = []
    for _ in range(repeat):
        best: dict[str, float] = {}
        rounds.append(best)

        def keep(name: str, value: float) -> None:
            best[name] = value

        keep("mj_step", floor_numba(sim, cfg, n_steps))
        reset_like_run(sim, cfg)
        t = time.perf_counter()
        _split_steps(model._address, data._address, n_steps)
        keep("split", time.perf_counter() - t)
        episode.reset()
        t = time.perf_counter()
        _replay(model._address, data._address, data.ctrl, held_ctrl, episode.n_sub)
        keep("moving", time.perf_counter() - t)
        t = time.perf_counter()
        _hydraulics_alone(constants, rows, x0.copy(), y, v, u, 1e-3, work, n_steps)
        keep("hydraulics", time.perf_counter() - t)
        episode.reset()
        inside = [0.0]
        step = sim.step

        def timed_step(*args, **kwargs):
            t0 = time.perf_counter()
            out = step(*args, **kwargs)
            inside[0] += time.perf_counter() - t0
            return out

        sim.step = timed_step
        t = time.perf_counter()
        for _ in range(periods):
            episode.advance(correction)
        keep("run_loop", time.perf_counter() - t)
        keep("kernel", inside[0])
        del sim.step
        best["rest_of_kernel"] = best["kernel"] - best["moving"] - best["hydraulics"]
        best["python_glue"] = best["run_loop"] - best["kernel"]
    # Each part as a multiple of mj_step in the same round (the machine's speed drifts between rounds),
    # then the median over the rounds.
    out = {k: float(np.median([r[k] for r in rounds])) for k in rounds[0]}
    for k in rounds[0]:
        out[f"{k}_x"] = float(np.median([r[k] / r["mj_step"] for r in rounds]))
    out["periods"] = periods
    out["steps"] = n_steps
    out["rounds"] = repeat
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rigs", type=int, nargs="+", default=[125, 500])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    env = environment()
    print(f"mujoco {env['mujoco']}, numba {env['numba']}, {env['cpu']} ({env['cpu_count']} cpus)")
    rows = {}
    for n in args.rigs:
        rows[n] = profile(n, args.seconds, args.repeat)
        print(f"B = {n} done", flush=True)
    parts = ("split", "moving", "hydraulics", "rest_of_kernel", "kernel", "python_glue", "run_loop")
    print_table(
        f"{'B':>5} {'mj_step[s]':>10} " + " ".join(f"{p:>15}" for p in parts),
        (
            f"{n:>5} {r['mj_step']:>10.3f} " + " ".join(f"{r[p]:7.3f} {r[p + '_x']:5.2f}x".rjust(15) for p in parts)
            for n, r in rows.items()
        ),
    )
    print("each part: median seconds, and the median over rounds of its multiple of bare mj_step over the same")
    print("steps of the same model in the same round (every part is timed once per round, --repeat rounds);")
    print("kernel = moving + hydraulics + rest (commands, encoders, faults, forces, probes, sensors); run loop =")
    print("kernel + python glue (plan, references, kinematics, metrics, trace, records)")
    write_results_json(args.json, {"environment": env, "rows": {str(k): v for k, v in rows.items()}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
