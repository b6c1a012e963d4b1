"""``python -m hydromj.compare [key=value ...]``: every method on the same rigs, tasks and seeds.

Methods (each an agent of :mod:`hydromj.agents.registry` on the same rig,
sensors and protocol): ``p_only``, ``admittance``, ``oracle``, ``srv`` (no
communication), ``srv_comm``, and the deep-RL ``ppo`` and ``sac``
(Stable-Baselines3, one central policy through the Gymnasium vector env,
trained for a fixed budget on training seeds 100 + s of the rig's first task,
then frozen and evaluated like the others). Cases: the simulation rig's
``sine``, ``stiffness`` and ``stopstart`` tasks, the N = 3 chain (``sine``)
and the two arms (``carry``). Every task runs baseline -> learning ->
exploit (stop-start included, so that every method learns before it is
judged).

Writes ``outdir/compare.csv`` (method, rig, task, seeds,
exploit_rms_force_N_median, exploit_p2p_force_N_median, sharing, runaways,
wall_s, learning_time_s), ``compare.md`` and ``compare.png``, and the trained
policies under ``outdir/policies/``. Its keys are :class:`CompareConfig`'s
(``--help`` lists them; one-line error and exit 2 on anything else), e.g.
``methods=p_only,oracle cases=sine trials=20``.
"""

from __future__ import annotations

import concurrent.futures
import csv
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from hydromj import cli, config

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

METHODS = ("p_only", "admittance", "oracle", "srv", "srv_comm", "ppo", "sac")
DEEP_RL = ("ppo", "sac")
METHOD_OVERRIDES: dict[str, list[str]] = {
    "p_only": ["agent=p_only"],
    "admittance": ["agent=admittance"],
    "oracle": ["agent=oracle"],
    "srv": ["agent=srv", "comm=false"],
    "srv_comm": ["agent=srv", "comm=true"],
    "ppo": ["agent=ppo", "comm=false"],
    "sac": ["agent=sac", "comm=false"],
}


@dataclass(frozen=True)
class Case:
    """One rig and task of the comparison."""

    name: str
    rig: str
    task: str
    overrides: tuple[str, ...]
    training_case: str
    """The case whose task the deep-RL policies of this rig are trained on."""


CASES: dict[str, Case] = {
    "sine": Case("sine", "simulation", "sine", ("rig=simulation", "task=sine"), "sine"),
    "stiffness": Case("stiffness", "simulation", "stiffness", ("rig=simulation", "task=stiffness"), "sine"),
    "stopstart": Case(
        "stopstart",
        "simulation",
        "stopstart",
        ("rig=simulation", "task=stopstart", "task.phase_order=[baseline,learning,exploit]"),
        "sine",
    ),
    "chain3": Case("chain3", "chain", "sine", ("rig=chain", "rig.n_rams=3", "task=sine"), "chain3"),
    "two_arms": Case("two_arms", "two_arms", "carry", ("rig=two_arms", "task=carry"), "two_arms"),
}


@dataclass
class CompareConfig:
    """``python -m hydromj.compare`` configuration (its schema: ``--help`` lists these keys)."""

    trials: int = 100
    """Evaluation trials (seed 0) per method and case."""
    rl_seeds: int = 5
    """Deep-RL training seeds per algorithm and rig."""
    ppo_steps: int = 200_000
    """PPO budget per training seed [control periods]."""
    sac_steps: int = 32_000
    """SAC budget per training seed [control periods]."""
    methods: str = ",".join(METHODS)
    """Comma-separated subset of the methods: p_only, admittance, oracle, srv, srv_comm, ppo, sac."""
    cases: str = ",".join(CASES)
    """Comma-separated subset of the cases: sine, stiffness, stopstart, chain3, two_arms."""
    jobs: int = 2
    """Worker processes."""
    outdir: Optional[str] = None
    """Results folder; ``outputs/compare-<time>`` in the cwd by default."""


LISTS = ("methods", "cases")
"""Keys whose value is a comma-separated list (quoted for Hydra, which reads a bare comma as a sweep)."""


RL_ENVS = 16
"""Rigs per deep-RL training vector env."""
FORCE_UNIT_N = 10.0
ACTION_UNIT_M = 0.002
"""The deep-RL policies see forces in units of 10 N and act in units of 2 mm (clipped to +/- 1)."""
WINDOW_S = 1.0
"""Window of the learning curve [s]."""


def quote_lists(args: list[str]) -> list[str]:
    """``methods=a,b`` -> ``methods='a,b'``: one string for the schema, not a Hydra sweep."""
    out = []
    for arg in args:
        key, sep, value = arg.partition("=")
        out.append(f"{key}='{value}'" if sep and key in LISTS and not value.startswith(("'", '"')) else arg)
    return out


def check(cfg) -> None:
    """Counts >= 1 and known method and case names; one-line :class:`~hydromj.errors.ConfigError` otherwise."""
    from hydromj.errors import ConfigError  # only the check that raises it needs it

    for key in ("trials", "rl_seeds", "ppo_steps", "sac_steps", "jobs"):
        if cfg[key] < 1:
            raise ConfigError(f"{key}={cfg[key]}: must be >= 1")
    for key, allowed in (("methods", METHODS), ("cases", tuple(CASES))):
        chosen = [v for v in str(cfg[key]).split(",") if v]
        if not chosen or any(v not in allowed for v in chosen):
            raise ConfigError(f"{key}={cfg[key]}: allowed: {', '.join(allowed)} (comma-separated)")


def options(cfg) -> dict[str, Any]:
    """The comparison's options from its checked config (lists split)."""
    opts = {k: cfg[k] for k in ("trials", "rl_seeds", "ppo_steps", "sac_steps", "jobs", "outdir")}
    opts.update({k: [v for v in str(cfg[k]).split(",") if v] for k in LISTS})
    return opts


# ------------------------------------------------------------------ workers
class LearningCurve:
    """Per-trial rms of the object's internal force in windows of :data:`WINDOW_S` from the learning phase's start."""

    def __init__(self) -> None:
        self.sumsq: list[np.ndarray] = []
        self.count: list[int] = []
        self.start: float | None = None

    def on_period(self, record) -> None:
        if record.phase.name != "learning":
            return
        if self.start is None:
            self.start = float(record.t[0])
        k = int((float(record.t[0]) - self.start) // WINDOW_S)
        while len(self.sumsq) <= k:
            self.sumsq.append(np.zeros(record.springs.shape[1]))
            self.count.append(0)
        self.sumsq[k] += np.mean(record.springs**2, axis=2).sum(axis=0)
        self.count[k] += record.springs.shape[0]

    def time_to(self, threshold: np.ndarray) -> np.ndarray:
        """``(B,)`` simulated seconds from the learning start until a window's rms <= ``threshold`` (NaN: never)."""
        if not self.sumsq:
            return np.full(np.shape(threshold), np.nan)
        rms = np.sqrt(np.stack(self.sumsq) / np.asarray(self.count)[:, None])  # (windows, B)
        reached = rms <= threshold[None, :]
        first = np.where(reached.any(axis=0), reached.argmax(axis=0) + 1.0, np.nan)
        return first * WINDOW_S


def evaluate(method: str, case: Case, trials: int, seed: int, policy: str | None) -> dict[str, Any]:
    """Run one method on one case; per-trial exploit metrics and the learning time."""
    import torch  # start-up: torch (~1 s) only where a network is built

    from hydromj.runner import run  # start-up: the run loop (MuJoCo, numba) only once the config is valid

    torch.set_num_threads(1)
    overrides = [*case.overrides, *METHOD_OVERRIDES[method], f"trials={trials}", f"seed={seed}", "record.mcap=false"]
    if policy is not None:
        overrides.append(f"init_from={policy}")
    cfg, rig = config.load(overrides)
    curve = LearningCurve()
    start = time.perf_counter()
    result = run(cfg, progress=False, trace_rigs=(), observers=[curve], rig=rig)
    wall = time.perf_counter() - start
    exploit = result.phases["exploit"]
    rms = np.asarray(exploit["internal_rms_force_N"], dtype=float)
    return {
        "rms": rms.tolist(),
        "p2p": np.asarray(exploit["internal_p2p_force_N"], dtype=float).tolist(),
        "sharing_ok": _sharing(method, exploit, trials).tolist(),
        "runaways": int(np.sum(result.extra.get("runaway", np.zeros(trials)))),
        "learning_time_s": curve.time_to(2.0 * rms).tolist() if method in ("srv", "srv_comm") else [],
        "wall_s": wall,
    }


def _sharing(method: str, exploit: dict[str, Any], trials: int) -> np.ndarray:
    """``(B,)`` whether each trial shares well (1/0), NaN where it cannot be judged.

    No corrections (p_only) share nothing; a task whose baseline is a dwell
    (stop-start) has no target c_i* to judge against.
    """
    target = np.asarray(exploit.get("sharing_target", np.full((trials, 1), np.nan)), dtype=float)
    if method == "p_only" or "sharing_ok" not in exploit:
        return np.full(trials, np.nan)
    ok = np.asarray(exploit["sharing_ok"], dtype=float)
    return np.where(np.isfinite(target).all(axis=-1), ok, np.nan)


def train_policy(algorithm: str, case: Case, seed: int, steps: int, path: str) -> dict[str, Any]:
    """Train one deep-RL policy on ``case`` with training seed ``seed``; save it to ``path`` (.zip) with its units."""
    import stable_baselines3  # start-up: stable-baselines3 (optional) only for deep-RL policies
    import torch  # start-up: torch (~1 s) only where a network is built

    from hydromj.agents.policy import units_path  # start-up: stable-baselines3 only for a trained policy
    from hydromj.envs.sb3_vec_env import (  # start-up: stable-baselines3 only for deep-RL training
        PolicyUnits,
        make_sb3_vec_env,
    )

    torch.set_num_threads(1)
    overrides = [*case.overrides, "comm=false", f"seed={seed}"]
    probe = make_sb3_vec_env(1, overrides)
    units = PolicyUnits(np.full(probe.observation_space.shape[0], FORCE_UNIT_N), ACTION_UNIT_M)
    env = make_sb3_vec_env(RL_ENVS, overrides, units=units, threads=1)
    start = time.perf_counter()
    model: BaseAlgorithm
    if algorithm == "ppo":
        model = stable_baselines3.PPO("MlpPolicy", env, n_steps=256, batch_size=1024, seed=seed, device="cpu")
    else:
        model = stable_baselines3.SAC(
            "MlpPolicy",
            env,
            learning_starts=4000,
            train_freq=1,
            gradient_steps=1,
            batch_size=256,
            seed=seed,
            device="cpu",
        )
    model.learn(total_timesteps=steps)
    model.save(path)
    units.save(units_path(path))
    period = float(probe.env.cfg.learn.rate_hz) ** -1
    return {"wall_s": time.perf_counter() - start, "simulated_s": steps * period}


# ------------------------------------------------------------------ driver
def run_comparison(opts: dict[str, Any], stage: Path, log=print) -> list[dict[str, Any]]:
    """Train, evaluate, and return the rows of the table (``stage``: where the policies go)."""
    methods, cases = opts["methods"], [CASES[c] for c in opts["cases"]]
    trials, rl_seeds = int(opts["trials"]), int(opts["rl_seeds"])
    per_policy = max(1, math.ceil(trials / rl_seeds))
    (stage / "policies").mkdir(exist_ok=True)
    rows: list[dict[str, Any]] = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=int(opts["jobs"])) as pool:
        training: dict[tuple[str, str], list] = {}
        for algorithm in [m for m in methods if m in DEEP_RL]:
            for train_case in sorted({c.training_case for c in cases}):
                steps = int(opts[f"{algorithm}_steps"])
                training[(algorithm, train_case)] = [
                    (
                        pool.submit(
                            train_policy,
                            algorithm,
                            CASES[train_case],
                            100 + s,
                            steps,
                            str(stage / "policies" / f"{algorithm}_{train_case}_seed{100 + s}.zip"),
                        ),
                        str(stage / "policies" / f"{algorithm}_{train_case}_seed{100 + s}.zip"),
                    )
                    for s in range(rl_seeds)
                ]
        jobs = []
        for case in cases:
            for method in methods:
                if method not in DEEP_RL:
                    jobs.append((method, case, [pool.submit(evaluate, method, case, trials, 0, None)], None))
        done = 0
        total = len(jobs) + sum(1 for m in methods if m in DEEP_RL) * len(cases)
        for method, case, futures, _ in jobs:
            rows.append(_row(method, case, [f.result() for f in futures], None))
            done += 1
            log(f"[{done}/{total}] {_describe(rows[-1])}")
        for algorithm in [m for m in methods if m in DEEP_RL]:
            for case in cases:
                trained = training[(algorithm, case.training_case)]
                infos = [f.result() for f, _ in trained]
                futures = [pool.submit(evaluate, algorithm, case, per_policy, 0, path) for _, path in trained]
                rows.append(_row(algorithm, case, [f.result() for f in futures], infos))
                done += 1
                log(f"[{done}/{total}] {_describe(rows[-1])}")
    order = {m: i for i, m in enumerate(METHODS)}
    rows.sort(key=lambda r: (list(CASES).index(r["case"]), order[r["method"]]))
    return rows


def _row(method: str, case: Case, parts: list[dict[str, Any]], training: list[dict[str, Any]] | None) -> dict[str, Any]:
    rms = np.concatenate([p["rms"] for p in parts])
    p2p = np.concatenate([p["p2p"] for p in parts])
    sharing = np.concatenate([p["sharing_ok"] for p in parts])
    learn_t = np.concatenate([np.asarray(p["learning_time_s"], dtype=float) for p in parts])
    wall = sum(p["wall_s"] for p in parts) + (sum(t["wall_s"] for t in training) if training else 0.0)
    if training:  # deep RL: its learning is the training budget, in simulated seconds of experience per policy
        learning_time = float(np.median([t["simulated_s"] for t in training]))
    elif learn_t.size:
        learning_time = float(np.nanmedian(learn_t)) if np.isfinite(learn_t).any() else float("nan")
    else:
        learning_time = float("nan")
    return {
        "method": method,
        "rig": case.rig,
        "task": case.task,
        "case": case.name,
        "seeds": int(rms.size) if not training else f"{len(training)}x{len(parts[0]['rms'])}",
        "exploit_rms_force_N_median": float(np.median(rms)),
        "exploit_rms_force_N_q1": float(np.percentile(rms, 25)),
        "exploit_rms_force_N_q3": float(np.percentile(rms, 75)),
        "exploit_p2p_force_N_median": float(np.median(p2p)),
        "sharing": float(np.nanmean(sharing)) if np.isfinite(sharing).any() else float("nan"),
        "runaways": int(sum(p["runaways"] for p in parts)),
        "wall_s": float(wall),
        "learning_time_s": learning_time,
    }


def _describe(row: dict[str, Any]) -> str:
    return (
        f"{row['method']} on {row['case']}: rms {row['exploit_rms_force_N_median']:.3f} N, "
        f"p-p {row['exploit_p2p_force_N_median']:.3f} N, runaways {row['runaways']} [{row['wall_s']:.0f} s]"
    )


CSV_COLUMNS = (
    "method",
    "rig",
    "task",
    "seeds",
    "exploit_rms_force_N_median",
    "exploit_p2p_force_N_median",
    "sharing",
    "runaways",
    "wall_s",
    "learning_time_s",
)


def write_outputs(rows: list[dict[str, Any]], stage: Path, opts: dict[str, Any], wall_s: float) -> None:
    """compare.csv, compare.md and compare.png."""
    with open(stage / "compare.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    (stage / "compare.md").write_text(markdown(rows, opts, wall_s))
    plot(rows, stage / "compare.png")


def markdown(rows: list[dict[str, Any]], opts: dict[str, Any], wall_s: float) -> str:
    """The table as markdown."""

    def num(v: float, fmt: str) -> str:
        return "-" if not math.isfinite(v) else format(v, fmt)

    lines = [
        f"Exploit window, internal force of the object; {opts['trials']} evaluation trials (seed 0) per method and "
        f"case; deep RL: {opts['rl_seeds']} training seeds x {math.ceil(opts['trials'] / opts['rl_seeds'])} evaluation "
        f"trials, PPO {opts['ppo_steps']} / SAC {opts['sac_steps']} control periods per seed. "
        f"Whole command {wall_s:.0f} s.",
        "",
        "| rig | task | method | seeds | rms F median (q1-q3) [N] | p-p F median [N] | sharing well | runaways | "
        "learning time [s simulated] | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['rig']} | {r['task']} | {r['method']} | {r['seeds']} | {r['exploit_rms_force_N_median']:.3f} "
            f"({r['exploit_rms_force_N_q1']:.3f}-{r['exploit_rms_force_N_q3']:.3f}) | "
            f"{r['exploit_p2p_force_N_median']:.3f} | "
            f"{num(100 * r['sharing'], '.0f')}{'' if not math.isfinite(r['sharing']) else ' %'} | {r['runaways']} | "
            f"{num(r['learning_time_s'], '.1f')} | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Grouped bars: exploit rms (log scale) of every method in every case, with q1-q3."""
    from matplotlib.figure import Figure  # start-up: matplotlib only when a figure is drawn

    cases = list(dict.fromkeys(r["case"] for r in rows))
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        xs: list[float] = []
        meds: list[float] = []
        errs: list[list[float]] = [[], []]
        for i, case in enumerate(cases):
            r = next((r for r in rows if r["case"] == case and r["method"] == method), None)
            if r is None:
                continue
            xs.append(i + (j - (len(methods) - 1) / 2) * width)
            meds.append(r["exploit_rms_force_N_median"])
            errs[0].append(r["exploit_rms_force_N_median"] - r["exploit_rms_force_N_q1"])
            errs[1].append(r["exploit_rms_force_N_q3"] - r["exploit_rms_force_N_median"])
        ax.bar(xs, meds, width, yerr=errs, capsize=2, label=method)
    ax.set_yscale("log")
    ax.set_xticks(range(len(cases)), cases)
    ax.set_ylabel("exploit rms internal force [N] (median, q1-q3)")
    ax.set_title("hydromj compare: every method on the same rigs, tasks and seeds")
    ax.legend(ncol=len(methods), fontsize=8)
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""

    config.register("compare_app", CompareConfig)
    app = cli.App(
        "compare_app",
        __doc__,
        _compare,
        lambda cfg: Path(f"outputs/compare-{time.strftime('%Y%m%d-%H%M%S')}"),
        check=_check_with_extras,
        prepare_args=quote_lists,
        interrupted=lambda outdir: "interrupted: nothing written",
    )
    return cli.main(app, argv)


def _check_with_extras(cfg) -> None:
    from hydromj.errors import ConfigError  # only the check that raises it needs it

    check(cfg)
    if any(m in DEEP_RL for m in options(cfg)["methods"]):
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            raise ConfigError(
                "methods=ppo,sac need stable-baselines3: pip install '.[examples]' (or leave them out "
                "with methods=p_only,admittance,oracle,srv,srv_comm)"
            ) from None


def _compare(cfg, rig, outdir: Path) -> int:  # noqa: ARG001 (each case builds its own rigs)
    from hydromj.outputs import staged_directory, write_json  # start-up: only when results are written

    opts = options(cfg)
    start = time.perf_counter()
    with staged_directory(outdir) as stage:
        rows = run_comparison(opts, stage, log=lambda line: print(line, file=sys.stderr, flush=True))
        wall = time.perf_counter() - start
        write_outputs(rows, stage, opts, wall)
        write_json(stage / "compare.json", {"options": opts, "rows": rows, "wall_s": wall})
    print((outdir / "compare.md").read_text())
    print(f"results written to {outdir.resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
