"""Shared machinery of the benchmarks: model capture, timers, bare-MuJoCo floors.

One implementation, used by ``bench_pcontrol.py`` and ``bench_learning.py``:

* :func:`timed_run` runs :func:`hydromj.runner.run` once with
  ``runner.RigSimulator`` patched so that its construction (MjSpec attach +
  compile, MjData, name resolution) is timed on its own and the simulator it
  built is kept (:class:`Probe`). Optionally, named *timing points*
  (:data:`TIMING_POINTS`: ``RigSimulator.step``, the numba kernel it calls,
  ``LearningLoop.step``, ``SRVTeam.act``, ``SRVTeam.learn``,
  ``torch.autograd.grad``) are wrapped with ``time.perf_counter`` timers for
  that run only. Timers are inclusive (a timer around a function includes
  every timer nested inside it); the benchmarks subtract to get exclusive
  shares.
* :func:`floor_python` and :func:`floor_numba` step *the same* model (the one
  the run just built), reset to the run's initial state with the motor forces
  held at their static balance, ``n`` times with no controller: a plain
  Python loop over ``mujoco.mj_step``, and a numba loop calling MuJoCo's C
  ``mj_step`` on ``model._address, data._address`` (no interpreter per step).
* :func:`best_run` repeats :func:`timed_run` and keeps the run with the least
  wall time net of its model build.

Model compilation and numba JIT compilation stay out of every timing: the
benchmarks do short warm-up runs first, :func:`timed_run` warns if the
simulator's kernel compiled a new signature during a timed run, the numba
floor function is called once before it is timed, and floors are timed on a
model that is already built.

Importable both as ``benchmarks.common`` and, from a script in this folder, as
``common``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import gc
import os
import platform
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import mujoco
import numba
import numpy as np
from omegaconf import DictConfig

# Run as a script from a source checkout (the package need not be installed).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hydromj import mujoco_c, runner  # noqa: E402
from hydromj import simulator as simulator_mod  # noqa: E402
from hydromj.hydraulics import cylinder as cylinder_mod  # noqa: E402

_MJ_STEP = mujoco_c.mj_step


@numba.njit(nogil=True, cache=False)
def _numba_steps(model_ptr: int, data_ptr: int, n: int) -> None:
    for _ in range(n):
        _MJ_STEP(model_ptr, data_ptr)


# ------------------------------------------------------------------ timing points
def _learning_module():
    from hydromj import learning

    return learning


def _srv_module():
    from hydromj.agents import srv

    return srv


def _torch_autograd():
    import torch.autograd

    return torch.autograd


TIMING_POINTS: dict[str, tuple[Callable[[], Any], str]] = {
    "sim_step": (lambda: simulator_mod.RigSimulator, "step"),
    "kernel": (lambda: cylinder_mod, "run_steps"),
    "learning_step": (lambda: _learning_module().LearningLoop, "step"),
    "act": (lambda: _srv_module().SRVTeam, "act"),
    "learn": (lambda: _srv_module().SRVTeam, "learn"),
    "autograd": (_torch_autograd, "grad"),
}
"""``name -> (owner getter, attribute)`` of what :func:`probed` can time:

* ``sim_step``: ``hydromj.simulator.RigSimulator.step`` (one control period);
* ``kernel``: ``hydromj.hydraulics.cylinder.run_steps``, the numba kernel it
  calls (hydraulics RK4 + ``mj_step1``/``mj_step2``), looked up as a module
  global at call time;
* ``learning_step``: ``hydromj.learning.LearningLoop.step`` (one learning instant);
* ``act`` / ``learn``: ``hydromj.agents.srv.SRVTeam.act`` / ``.learn``;
* ``autograd``: ``torch.autograd.grad`` (the backward pass ``SRVTeam.learn``
  calls; patched on ``torch.autograd``, which ``srv.py`` reads at call time).
"""


@dataclasses.dataclass
class Timer:
    """Accumulated wall time and calls of one timing point."""

    seconds: float = 0.0
    calls: int = 0


@dataclasses.dataclass
class Probe:
    """What happened inside one ``runner.run`` call."""

    sim: Any = None
    """The :class:`~hydromj.simulator.RigSimulator` that run() built (its model and data)."""
    build_s: float = 0.0
    """Wall time of ``RigSimulator.__init__`` inside run()."""
    timers: dict[str, Timer] = dataclasses.field(default_factory=dict)

    def seconds(self, name: str) -> float:
        """Inclusive seconds of timing point ``name`` (0 if it was not timed or never called)."""
        timer = self.timers.get(name)
        return 0.0 if timer is None else timer.seconds

    def calls(self, name: str) -> int:
        """Calls of timing point ``name``."""
        timer = self.timers.get(name)
        return 0 if timer is None else timer.calls


def _timed(fn: Callable[..., Any], timer: Timer) -> Callable[..., Any]:
    clock = time.perf_counter

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            timer.seconds += clock() - t0
            timer.calls += 1

    return wrapper


@contextlib.contextmanager
def probed(timed: Iterable[str] = ()) -> Iterator[Probe]:
    """Patch ``runner.RigSimulator`` to time its construction and keep it.

    Also wrap each timing point named in ``timed`` (keys of
    :data:`TIMING_POINTS`) with a timer. Everything is restored on exit.
    """
    probe = Probe()
    base = runner.RigSimulator

    class Probed(base):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            t0 = time.perf_counter()
            super().__init__(*args, **kwargs)
            probe.build_s += time.perf_counter() - t0
            probe.sim = self

    restore: list[tuple[Any, str, Any, bool]] = []
    try:
        for name in timed:
            owner_of, attr = TIMING_POINTS[name]
            owner = owner_of()
            # Restore exactly what was there: the owner's own attribute (a class's
            # __dict__ entry), or nothing if it was inherited.
            own = attr in vars(owner)
            original = vars(owner)[attr] if own else getattr(owner, attr)
            if isinstance(original, (staticmethod, classmethod)):
                raise TypeError(f"timing point {name}: {attr} is a {type(original).__name__}; not supported")
            probe.timers[name] = Timer()
            setattr(owner, attr, _timed(original, probe.timers[name]))
            restore.append((owner, attr, original, own))
        runner.RigSimulator = Probed
        yield probe
    finally:
        runner.RigSimulator = base
        for owner, attr, original, own in reversed(restore):
            if own:
                setattr(owner, attr, original)
            else:
                delattr(owner, attr)


def n_signatures() -> int:
    """Number of compiled signatures of the simulator's numba kernel."""
    kernel = getattr(cylinder_mod, "run_steps", None)
    return len(getattr(kernel, "signatures", ()))


def timed_run(cfg: DictConfig, timed: Iterable[str] = ()) -> tuple[float, Probe]:
    """Wall time of ``runner.run(cfg, progress=False)`` and its :class:`Probe`."""
    gc.collect()
    before = n_signatures()
    with probed(timed) as probe:
        t0 = time.perf_counter()
        runner.run(cfg, progress=False)
        wall = time.perf_counter() - t0
    if n_signatures() != before:
        print(f"warning: the simulator kernel was JIT-compiled during a timed run (B={cfg.trials})", file=sys.stderr)
    return wall, probe


def best_run(cfg: DictConfig, repeat: int, timed: Iterable[str] = ()) -> tuple[float, Probe]:
    """Best of ``repeat`` :func:`timed_run` calls (least wall time net of the model build)."""
    timed = tuple(timed)
    best: tuple[float, Probe] | None = None
    for _ in range(repeat):
        wall, probe = timed_run(cfg, timed)
        if best is None or wall - probe.build_s < best[0] - best[1].build_s:
            best = (wall, probe)
        del probe  # keep at most two simulators (two models) alive
    assert best is not None
    return best


# ------------------------------------------------------------------------ floors
def reset_like_run(sim, cfg: DictConfig) -> None:
    """Put ``sim`` where ``runner.run`` starts it (same call as in Episode.reset)."""
    sim.reset(sim.rig.initial_qpos(runner.Plan(cfg, sim.rig)(np.zeros(1))[0]))


def _check_floor_state(sim, label: str) -> None:
    data = sim.data
    if not np.isfinite(data.qpos).all() or data.warning.number.any():
        warned = [mujoco.mjtWarning(i).name for i in np.flatnonzero(data.warning.number)]
        print(f"warning: {label} floor ended non-finite or with MuJoCo warnings {warned}", file=sys.stderr)


def floor_python(sim, cfg: DictConfig, n: int) -> float:
    """Wall time of ``n`` ``mujoco.mj_step`` calls from Python on ``sim``'s model."""
    model, data = sim.model, sim.data
    reset_like_run(sim, cfg)
    for _ in range(10):  # warm caches
        mujoco.mj_step(model, data)
    reset_like_run(sim, cfg)
    step = mujoco.mj_step
    gc.collect()
    t0 = time.perf_counter()
    for _ in range(n):
        step(model, data)
    wall = time.perf_counter() - t0
    _check_floor_state(sim, "python")
    return wall


def floor_numba(sim, cfg: DictConfig, n: int) -> float:
    """Wall time of ``n`` C ``mj_step`` calls from one numba function on ``sim``'s model."""
    model, data = sim.model, sim.data
    reset_like_run(sim, cfg)
    _numba_steps(model._address, data._address, 10)  # JIT compile + warm caches
    reset_like_run(sim, cfg)
    gc.collect()
    t0 = time.perf_counter()
    _numba_steps(model._address, data._address, n)
    wall = time.perf_counter() - t0
    _check_floor_state(sim, "numba")
    return wall


def floors(sim, cfg: DictConfig, n: int, repeat: int) -> dict[str, float]:
    """Best-of-``repeat`` Python and numba floors: ``floor_python_s``, ``floor_numba_s``."""
    return {
        "floor_python_s": min(floor_python(sim, cfg, n) for _ in range(repeat)),
        "floor_numba_s": min(floor_numba(sim, cfg, n) for _ in range(repeat)),
    }


def model_size(sim) -> dict[str, int]:
    """``nq``, ``nv``, ``nu`` of ``sim``'s model."""
    return {"nq": int(sim.model.nq), "nv": int(sim.model.nv), "nu": int(sim.model.nu)}


def us_per_step_rig(wall: float, n_steps: int, n_rigs: int) -> float:
    """Microseconds per physics step per rig."""
    return 1e6 * wall / n_steps / n_rigs


# ------------------------------------------------------------------- environment
def load_average() -> float | None:
    """1-minute load average of this machine (None where the OS does not tell).

    Other processes on a small machine slow every timing down, and torch's
    OpenMP threads much more than the rest (they spin-wait for each other), so
    a benchmark should say how loaded the machine was.
    """
    with contextlib.suppress(OSError, AttributeError):
        return os.getloadavg()[0]
    return None


def environment() -> dict[str, Any]:
    """Versions and CPU of this machine."""
    cpu = platform.processor()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
    }


def run_against_floors(
    cfg: DictConfig, *, n_steps: int, n_rigs: int, sim_seconds: float, repeat: int
) -> dict[str, Any]:
    """Time ``runner.run(cfg)`` (best of ``repeat``, build excluded) and both floors of its model.

    Returns the row fields shared by the benchmarks: model size, build, run
    wall and loop times, floors, ratios run/floor, microseconds per step and
    rig, and the real-time factor.
    """
    run_wall, probe = best_run(cfg, repeat)
    sim = probe.sim
    run_loop = run_wall - probe.build_s
    row: dict[str, Any] = {
        **model_size(sim),
        "model_build_s": probe.build_s,
        "repeat": repeat,
        "run_wall_s": run_wall,
        "run_loop_s": run_loop,
    }
    del probe
    row.update(floors(sim, cfg, n_steps, repeat))
    del sim
    row["ratio_run_over_python"] = run_loop / row["floor_python_s"]
    row["ratio_run_over_numba"] = run_loop / row["floor_numba_s"]
    for key in ("run_loop", "floor_python", "floor_numba"):
        row[f"{key}_us_per_step_rig"] = us_per_step_rig(row[f"{key}_s"], n_steps, n_rigs)
    row["realtime_factor"] = sim_seconds / run_loop
    return row


def print_table(head: str, lines: Iterable[str]) -> None:
    """Print a header, a rule under it, and the lines."""
    print(head)
    print("-" * len(head))
    for line in lines:
        print(line)


def print_us_per_step_rig(rows: list[dict[str, Any]], size_key: str) -> None:
    """Print the run and both floors in microseconds per physics step and rig."""
    print_table(
        f"{'B':>5} {'run us/step/rig':>16} {'floor py us/step/rig':>21} {'floor nb us/step/rig':>21}",
        (
            f"{r[size_key]:>5} {r['run_loop_us_per_step_rig']:>16.3f} {r['floor_python_us_per_step_rig']:>21.3f} "
            f"{r['floor_numba_us_per_step_rig']:>21.3f}"
            for r in rows
        ),
    )


def write_results_json(path: Path | None, payload: dict[str, Any]) -> None:
    """Write a benchmark's numbers as JSON (nothing if ``path`` is None)."""
    if path is None:
        return
    import json

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"wrote {path}")
