"""The command: options, the work plan over worker processes, and the outputs."""

from __future__ import annotations

import concurrent.futures
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from hydromj import cli, config
from hydromj.compare import report
from hydromj.compare.cases import (
    ACTION_LIMIT_M,
    CASES,
    CENTRAL_RL,
    CHECKPOINTS,
    DEEP_RL,
    INDEPENDENT_RL,
    METHODS,
    ONLINE,
    SRV_CURVE_S,
    method_agent,
)
from hydromj.compare.evaluation import evaluate
from hydromj.compare.training import train_policy

PERIOD_S = 0.01
"""The control period of every case (100 Hz): one step of deep-RL experience [s]."""
BUDGETS = {"default": 1, "long": 10}
"""``budget=long`` trains every deep-RL policy 10 times longer (its ``*_steps`` x 10)."""


@dataclass
class CompareConfig:
    """``python -m hydromj.compare`` configuration (its schema: ``--help`` lists these keys)."""

    trials: int = 100
    """Evaluation trials (seed 0) per method and case; deep RL: split into distinct trials per policy seed."""
    rl_seeds: int = 5
    """Deep-RL training seeds (100, 101, ...) per algorithm and case."""
    budget: str = "default"
    """default | long: long trains every deep-RL policy 10 times longer (``*_steps`` x 10)."""
    ppo_steps: int = 16_384
    """PPO budget per training seed [control periods of rig experience, all 16 rigs together]."""
    sac_steps: int = 1_200
    """SAC budget per training seed [control periods; one gradient step each]."""
    ippo_steps: int = 8_192
    """IPPO budget per training seed [control periods; every ram learns from each]."""
    curve_trials: int = 20
    """Evaluation trials of each point of the learning curves (the checkpoints, the SRV learning lengths)."""
    methods: str = ",".join(METHODS)
    """Comma-separated subset of the methods: p_only, admittance, oracle, srv, srv_comm, ppo, sac, ippo, ippo_comm (and
    any installed agent the comparison can run, hydromj.agents.AgentSpec.compared)."""
    cases: str = ",".join(CASES)
    """Comma-separated subset of the cases: sine, stiffness, stopstart, chain3, two_arms."""
    jobs: int = 2
    """Worker processes."""
    outdir: Optional[str] = None
    """Results folder; ``outputs/compare-<time>`` in the cwd by default."""


LISTS = ("methods", "cases")
"""Keys whose value is a comma-separated list (quoted for Hydra, which reads a bare comma as a sweep)."""
COUNTS = ("trials", "rl_seeds", "ppo_steps", "sac_steps", "ippo_steps", "curve_trials", "jobs")


def quote_lists(args: list[str]) -> list[str]:
    """``methods=a,b`` -> ``methods='a,b'``: one string for the schema, not a Hydra sweep."""
    out = []
    for arg in args:
        key, sep, value = arg.partition("=")
        out.append(f"{key}='{value}'" if sep and key in LISTS and not value.startswith(("'", '"')) else arg)
    return out


def check(cfg) -> None:
    """Counts >= 1, a known budget, known method and case names; one-line ``ConfigError`` otherwise."""
    for key in COUNTS:
        if cfg[key] < 1:
            raise config.ConfigError(f"{key}={cfg[key]}: must be >= 1")
    if cfg.budget not in BUDGETS:
        raise config.ConfigError(f"budget={cfg.budget}: allowed: {', '.join(BUDGETS)}")
    for key, allowed in (("methods", METHODS), ("cases", tuple(CASES))):
        chosen = [v for v in str(cfg[key]).split(",") if v]
        if not chosen or any(v not in allowed for v in chosen):
            raise config.ConfigError(f"{key}={cfg[key]}: allowed: {', '.join(allowed)} (comma-separated)")


def options(cfg) -> dict[str, Any]:
    """The comparison's options from its checked config (lists split, budgets scaled)."""
    opts: dict[str, Any] = {k: cfg[k] for k in (*COUNTS, "budget", "outdir")}
    for key in ("ppo_steps", "sac_steps", "ippo_steps"):
        opts[key] = int(cfg[key]) * BUDGETS[str(cfg.budget)]
    opts.update({k: [v for v in str(cfg[k]).split(",") if v] for k in LISTS})
    return opts


def _trains_on(method: str, case_name: str) -> bool:
    return method in CENTRAL_RL or (method in INDEPENDENT_RL and CASES[case_name].independent)


def run_comparison(opts: dict[str, Any], stage: Path, log=print) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Train, evaluate, and return the table's rows and the learning curves' points."""
    methods, cases = opts["methods"], opts["cases"]
    trials, rl_seeds, curve_trials = int(opts["trials"]), int(opts["rl_seeds"]), int(opts["curve_trials"])
    per_policy = max(1, math.ceil(trials / rl_seeds))
    per_point = max(1, math.ceil(curve_trials / rl_seeds))
    (stage / "policies").mkdir(exist_ok=True)
    rows: list[dict[str, Any]] = []
    curves: list[dict[str, Any]] = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=int(opts["jobs"])) as pool:
        training = {}
        for method in [m for m in methods if m in DEEP_RL]:
            agent = method_agent(method)[0]
            steps = int(opts[f"{agent.name}_steps"])
            for case in [c for c in cases if _trains_on(method, c)]:
                suffix = agent.policy_suffix
                paths = [str(stage / "policies" / f"{method}_{case}_seed{100 + s}{suffix}") for s in range(rl_seeds)]
                training[(method, case)] = [
                    pool.submit(train_policy, method, CASES[case], 100 + s, steps, p, CHECKPOINTS)
                    for s, p in enumerate(paths)
                ]
        fixed = {(m, c): pool.submit(evaluate, m, CASES[c], trials) for c in cases for m in methods if m not in DEEP_RL}
        srv_points = {
            (m, c, s): pool.submit(evaluate, m, CASES[c], curve_trials, learn_s=s)
            for c in cases
            for m in methods
            if m in ONLINE
            for s in SRV_CURVE_S
            if s != 30.0
        }
        frozen = {c: CASES[c].frozen_from for c in cases}
        total = len(fixed) + sum(1 for (m, trained) in training for c in cases if c == trained or frozen[c] == trained)
        done = 0

        def note(r: dict[str, Any]) -> None:
            nonlocal done
            rows.append(r)
            done += 1
            log(f"[{done}/{total}] {_describe(r)}")

        evaluations = []  # every trained group's evaluations, submitted as soon as its policies exist
        for (method, trained_case), futures in training.items():
            infos = [f.result() for f in futures]
            log(f"trained {method} on {trained_case}: {len(infos)} seeds x {infos[0]['steps']} steps")
            own = {
                case: pool.submit(
                    evaluate,
                    method,
                    CASES[case],
                    per_policy * len(infos),
                    policy=[i["checkpoints"][-1][1] for i in infos],
                )
                for case in cases
                if case == trained_case or frozen[case] == trained_case
            }
            points = [
                (
                    steps,
                    pool.submit(
                        evaluate,
                        method,
                        CASES[trained_case],
                        per_point * len(infos),
                        policy=[i["checkpoints"][k][1] for i in infos],
                    ),
                )
                for k, (steps, _) in enumerate(infos[0]["checkpoints"][:-1])
            ]
            evaluations.append((method, trained_case, infos, own, points))
        for (method, case), future in fixed.items():
            note(report.row(method, case, [future.result()]))
        for method in methods:
            for case in cases:
                if method in ONLINE:
                    main = next(r for r in rows if r["method"] == method and r["case"] == case)
                    curves.append(_point(method, case, 30.0, main["rms_per_trial"]))
                    for s in SRV_CURVE_S:
                        if s != 30.0:
                            curves.append(_point(method, case, s, srv_points[(method, case, s)].result()["rms"]))
        for method, trained_case, infos, own, points in evaluations:
            for case, future in own.items():
                part = future.result()
                note(
                    report.row(
                        method, case, [part], trained_on=trained_case, training=infos, action_limit_m=ACTION_LIMIT_M
                    )
                )
                if case == trained_case:  # the curve's last point: the final policies, on the row's trials
                    at = infos[0]["checkpoints"][-1][0] * PERIOD_S
                    curves.append(_point(method, case, at, part["rms"], len(infos)))
            for steps, future in points:
                curves.append(_point(method, trained_case, steps * PERIOD_S, future.result()["rms"], len(infos)))
    order = {m: i for i, m in enumerate(METHODS)}
    rows.sort(key=lambda r: (list(CASES).index(r["case"]), order[r["method"]], r["trained_on"] != r["case"]))
    return rows, curves


def _point(method: str, case: str, experience_s: float, rms, policy_seeds: int = 1) -> dict[str, Any]:
    rms = np.asarray(rms, dtype=float)
    low, high = report.median_interval(rms, blocks=policy_seeds)
    return {
        "method": method,
        "case": case,
        "experience_s": float(experience_s),
        "median": float(np.median(rms)),
        "ci_low": low,
        "ci_high": high,
        "trials": int(rms.size),
        "rms_per_trial": rms.tolist(),
    }


def _describe(r: dict[str, Any]) -> str:
    trained = "" if r["trained_on"] in ("-", r["case"]) else f" (trained on {r['trained_on']})"
    return (
        f"{r['method']} on {r['case']}{trained}: rms {r['exploit_rms_force_N_median']:.3f} N, "
        f"p-p {r['exploit_p2p_force_N_median']:.3f} N, runaways {r['runaways']} [{r['wall_s']:.0f} s]"
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    from hydromj.compare import __doc__ as usage

    config.register("compare_app", CompareConfig)
    app = cli.App(
        "compare_app",
        usage or "",
        _compare,
        lambda cfg: Path(f"outputs/compare-{time.strftime('%Y%m%d-%H%M%S')}"),
        check=_check_with_extras,
        prepare_args=quote_lists,
        interrupted=lambda outdir: "interrupted: nothing written",
    )
    return cli.main(app, argv)


def _check_with_extras(cfg) -> None:
    check(cfg)
    if any(m in DEEP_RL for m in options(cfg)["methods"]):
        try:
            import stable_baselines3  # noqa: F401  # start-up: only to say early that it is missing
        except ImportError:
            raise config.ConfigError(
                "methods=ppo,sac,ippo,ippo_comm need stable-baselines3: pip install '.[examples]' (or leave them out "
                "with methods=p_only,admittance,oracle,srv,srv_comm)"
            ) from None


def _compare(cfg, rig, outdir: Path) -> int:  # noqa: ARG001 (each case builds its own rigs)
    from hydromj.outputs import staged_directory, write_json  # start-up: only when results are written

    opts = options(cfg)
    start = time.perf_counter()
    with staged_directory(outdir) as stage:
        rows, curves = run_comparison(opts, stage, log=lambda line: print(line, file=sys.stderr, flush=True))
        aggregates = report.aggregate(rows)
        wall = time.perf_counter() - start
        report.write_csv(rows, stage / "compare.csv")
        (stage / "compare.md").write_text(report.markdown(rows, aggregates, opts, wall, curves))
        report.plot_table(rows, stage / "compare.png")
        if curves:
            report.plot_curves(curves, stage / "learning_curves.png", rows)
        write_json(
            stage / "compare.json",
            {"options": opts, "rows": rows, "curves": curves, "aggregates": aggregates, "wall_s": wall},
        )
    print((outdir / "compare.md").read_text())
    print(f"results written to {outdir.resolve()}")
    return 0
