"""The comparison's rows, interval estimates, tables and figures (``compare.csv``, ``.md``, ``.png``,
``learning_curves.png``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from hydromj.compare.cases import BENCHMARK, BOUND, CASES, DEEP_RL, METHODS, ONLINE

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
    # added: where the policy learnt, the interface it acted through, the experience it had, the interval
    "trained_on",
    "action_limit_m",
    "experience_s",
    "updates",
    "exploit_rms_force_N_q1",
    "exploit_rms_force_N_q3",
    "exploit_rms_force_N_ci_low",
    "exploit_rms_force_N_ci_high",
)
BOOTSTRAP = 2000
"""Resamples of the percentile bootstrap (95 % intervals)."""


def median_interval(values: np.ndarray, seed: int = 0, blocks: int = 1) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the median of ``values`` (fixed resampling seed).

    ``blocks > 1``: ``values`` are that many equal consecutive blocks (one per training seed) and whole
    blocks are resampled (the cluster bootstrap): a policy's trials are not independent runs, its seed is.
    """
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return float(values[0]), float(values[0])
    rng = np.random.default_rng(seed)
    if blocks > 1:
        grouped = values.reshape(blocks, -1)
        picks = grouped[rng.integers(0, blocks, size=(BOOTSTRAP, blocks))].reshape(BOOTSTRAP, -1)
    else:
        picks = values[rng.integers(0, values.size, size=(BOOTSTRAP, values.size))]
    low, high = np.percentile(np.median(picks, axis=1), [2.5, 97.5])
    return float(low), float(high)


def row(
    method: str,
    case_name: str,
    parts: list[dict[str, Any]],
    *,
    trained_on: str | None = None,
    training: list[dict[str, Any]] | None = None,
    action_limit_m: float = float("nan"),
    period_s: float = 0.01,
    learn_s: float = 30.0,
) -> dict[str, Any]:
    """One table row from the evaluation parts (one per policy seed for deep RL) and the training infos."""
    case = CASES[case_name]
    rms = np.concatenate([p["rms"] for p in parts])
    p2p = np.concatenate([p["p2p"] for p in parts])
    sharing = np.concatenate([p["sharing_ok"] for p in parts])
    learn_t = np.concatenate([np.asarray(p["learning_time_s"], dtype=float) for p in parts])
    wall = sum(p["wall_s"] for p in parts) + (sum(t["wall_s"] for t in training) if training else 0.0)
    if training:  # deep RL: its experience is its training budget, in simulated seconds per policy
        experience = float(np.median([t["steps"] for t in training])) * period_s
        learning_time = experience
        updates = int(np.median([t["updates"] for t in training]))
    else:
        online = method in ONLINE
        experience = learn_s if online else 0.0
        learning_time = float(np.nanmedian(learn_t)) if learn_t.size and np.isfinite(learn_t).any() else float("nan")
        updates = int(round(learn_s / period_s)) if online else 0
    policy_seeds = len(training) if training else 0
    ci_low, ci_high = median_interval(rms, blocks=max(1, policy_seeds))
    return {
        "method": method,
        "rig": case.rig,
        "task": case.task,
        "case": case_name,
        "seeds": int(rms.size) if not training else f"{len(training)}x{rms.size // len(training)}",
        "exploit_rms_force_N_median": float(np.median(rms)),
        "exploit_rms_force_N_q1": float(np.percentile(rms, 25)),
        "exploit_rms_force_N_q3": float(np.percentile(rms, 75)),
        "exploit_rms_force_N_ci_low": ci_low,
        "exploit_rms_force_N_ci_high": ci_high,
        "exploit_p2p_force_N_median": float(np.median(p2p)),
        "sharing": float(np.nanmean(sharing)) if np.isfinite(sharing).any() else float("nan"),
        "runaways": int(sum(p["runaways"] for p in parts)),
        "wall_s": float(wall),
        "learning_time_s": learning_time,
        "trained_on": trained_on or ("-" if method not in DEEP_RL else case_name),
        "action_limit_m": action_limit_m,
        "experience_s": experience,
        "updates": updates,
        "policy_seeds": policy_seeds,
        "rms_per_trial": rms.tolist(),
        "trial_indices": [i for p in parts for i in p["trials"]],
        "correction_peak_m": float(np.max(np.concatenate([p["correction_peak_m"] for p in parts]))),
    }


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % of every score (rliable's ``aggregate_iqm``: a quarter of
    the sorted scores, rounded down, cut from each end)."""
    ordered = np.sort(np.asarray(scores, dtype=float).ravel())
    cut = int(0.25 * ordered.size)
    return float(ordered[cut : ordered.size - cut].mean())


def stratified_interval(scores: np.ndarray, reps: int = BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """95 % percentile interval of the IQM of ``scores`` ``(runs, cases)``, resampling runs within each case.

    The stratified bootstrap of Agarwal et al. (2021, rliable): each case keeps its number of runs, so no
    case can drop out of a resample.
    """
    rng = np.random.default_rng(seed)
    runs, cases = scores.shape
    stats = np.empty(reps)
    for k in range(reps):
        pick = rng.integers(0, runs, size=(runs, cases))
        stats[k] = iqm(np.take_along_axis(scores, pick, axis=0))
    low, high = np.percentile(stats, [2.5, 97.5])
    return float(low), float(high)


def aggregate(rows: list[dict[str, Any]], reps: int = BOOTSTRAP) -> list[dict[str, Any]]:
    """Each method's IQM over cases of the fraction of the P-only force it removes, with a 95 % interval.

    Score of a trial: 1 - rms / rms(p_only) on its case (1: no internal force left, 0: as P only, < 0:
    worse). A run is what is independent: a trial for the fixed and online methods (its own noise and
    exploration), a training seed for deep RL (its score: the mean over its evaluation trials). The
    interquartile mean over every (run, case) of a method's own-task rows and its stratified bootstrap
    interval, as Agarwal et al. (2021) recommend for few runs on several tasks.
    """
    p_only = {r["case"]: r["exploit_rms_force_N_median"] for r in rows if r["method"] == BENCHMARK}
    out = []
    for method in METHODS:
        own = [r for r in rows if r["method"] == method and r["trained_on"] in ("-", r["case"]) and r["case"] in p_only]
        if not own:
            continue
        per_run = [_run_scores(r, p_only[r["case"]]) for r in own]
        n = min(len(v) for v in per_run)
        scores = np.stack([v[:n] for v in per_run], axis=1)
        low, high = stratified_interval(scores, reps)
        out.append(
            {
                "method": method,
                "cases": ",".join(r["case"] for r in own),
                "iqm_score": iqm(scores),
                "ci_low": low,
                "ci_high": high,
            }
        )
    return out


def _run_scores(r: dict[str, Any], p_only_rms: float) -> np.ndarray:
    """A row's scores per independent run: per trial, or per training seed (mean of its block of trials)."""
    scores = 1.0 - np.asarray(r["rms_per_trial"], dtype=float) / p_only_rms
    seeds = int(r.get("policy_seeds", 0))
    return scores.reshape(seeds, -1).mean(axis=1) if seeds > 1 else scores


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """``compare.csv``: one row per method, case and training task."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def markdown(
    rows: list[dict[str, Any]],
    aggregates: list[dict[str, Any]],
    opts: dict[str, Any],
    wall_s: float,
    curves: list[dict[str, Any]] | None = None,
) -> str:
    """The summary (median per case and method), the full table, the aggregate and the learning curves."""

    def num(v: float, fmt: str) -> str:
        return "-" if not math.isfinite(v) else format(v, fmt)

    lines = [
        f"Exploit window, internal force of the object; {opts['trials']} evaluation trials (seed 0) per method and "
        f"case (deep RL: {opts['rl_seeds']} training seeds x {math.ceil(opts['trials'] / opts['rl_seeds'])} distinct "
        f"evaluation trials); budget {opts['budget']}: PPO {opts['ppo_steps']}, SAC {opts['sac_steps']}, IPPO "
        f"{opts['ippo_steps']} control periods per policy. Whole command {wall_s:.0f} s.",
        "",
        *summary(rows),
        "",
        "| rig | task | method | trained on | seeds | rms F median [95 % CI] (q1-q3) [N] | p-p F median [N] | "
        "sharing well | runaways | experience [s] | learning time [s] | updates | wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['rig']} | {r['task']} | {r['method']} | {r['trained_on']} | {r['seeds']} | "
            f"{r['exploit_rms_force_N_median']:.3f} [{r['exploit_rms_force_N_ci_low']:.3f}-"
            f"{r['exploit_rms_force_N_ci_high']:.3f}] ({r['exploit_rms_force_N_q1']:.3f}-"
            f"{r['exploit_rms_force_N_q3']:.3f}) | {r['exploit_p2p_force_N_median']:.3f} | "
            f"{num(100 * r['sharing'], '.0f')}{'' if not math.isfinite(r['sharing']) else ' %'} | {r['runaways']} | "
            f"{num(r['experience_s'], '.0f')} | {num(r['learning_time_s'], '.1f')} | {r['updates']} | "
            f"{r['wall_s']:.0f} |"
        )
    if aggregates:
        lines += [
            "",
            "Aggregate over cases (own-task rows): interquartile mean of 1 - rms / rms(P only) per trial, "
            "95 % stratified-bootstrap interval (rliable's IQM and stratified bootstrap).",
            "",
            "| method | cases | IQM score [95 % CI] |",
            "|---|---|---|",
        ]
        for a in aggregates:
            lines.append(
                f"| {a['method']} | {a['cases']} | {a['iqm_score']:.3f} [{a['ci_low']:.3f}-{a['ci_high']:.3f}] |"
            )
    if curves:
        lines += [
            "",
            "Learning curves (`learning_curves.png`): exploit rms after the experience shown, median [95 % CI] [N].",
            "",
            "| case | method | experience [s] | rms F median [95 % CI] [N] | trials |",
            "|---|---|---|---|---|",
        ]
        for c in sorted(curves, key=lambda c: (list(CASES).index(c["case"]), METHODS.index(c["method"]))):
            lines.append(
                f"| {c['case']} | {c['method']} | {c['experience_s']:.0f} | {c['median']:.3f} "
                f"[{c['ci_low']:.3f}-{c['ci_high']:.3f}] | {c['trials']} |"
            )
    return "\n".join(lines) + "\n"


def summary(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown lines: the exploit rms median [N] of each method (columns) on each case (rows); a deep-RL
    policy trained on another task gets its own line (``case, trained on sine``)."""
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    lines = ["| case | " + " | ".join(methods) + " |", "|---" * (len(methods) + 1) + "|"]
    keys = list(dict.fromkeys((r["case"], r["case"] if r["trained_on"] == "-" else r["trained_on"]) for r in rows))
    for case, trained in sorted(keys, key=lambda k: (list(CASES).index(k[0]), k[0] != k[1])):
        cells = []
        for m in methods:
            r = next(
                (r for r in rows if r["method"] == m and r["case"] == case and r["trained_on"] in ("-", trained)), None
            )
            cells.append(
                "" if r is None or (trained != case and m not in DEEP_RL) else f"{r['exploit_rms_force_N_median']:.3g}"
            )
        label = case if trained == case else f"{case}, trained on {trained}"
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines


def plot_table(rows: list[dict[str, Any]], path: Path) -> None:
    """Grouped bars: exploit rms (log scale) of every method in every case, own-task rows, with q1-q3."""
    from matplotlib.figure import Figure  # start-up: matplotlib only when a figure is drawn

    own = [r for r in rows if r["trained_on"] in ("-", r["case"])]
    cases = list(dict.fromkeys(r["case"] for r in own))
    methods = [m for m in METHODS if any(r["method"] == m for r in own)]
    fig = Figure(figsize=(12, 4.5), layout="constrained")
    ax = fig.add_subplot()
    width = 0.8 / len(methods)
    for j, method in enumerate(methods):
        xs: list[float] = []
        meds: list[float] = []
        errs: list[list[float]] = [[], []]
        for i, case in enumerate(cases):
            r = next((r for r in own if r["case"] == case and r["method"] == method), None)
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
    ax.set_title("hydromj compare: every method on the same rigs, tasks and seeds (each trained on its own case)")
    ax.legend(ncol=len(methods), fontsize=8)
    fig.savefig(path, dpi=110)


def plot_curves(curves: list[dict[str, Any]], path: Path, rows: list[dict[str, Any]] | None = None) -> None:
    """``learning_curves.png``: exploit rms against simulated seconds of experience, one panel per case.

    ``curves``: ``{"method", "case", "experience_s", "median", "ci_low", "ci_high"}`` points; medians with
    their 95 % bootstrap intervals, log-log. ``rows``: the table's rows, whose P-only and oracle levels are
    drawn as horizontal lines for reference. One colour per method in every panel.
    """
    from matplotlib import colormaps  # start-up: matplotlib only when a figure is drawn
    from matplotlib.figure import Figure  # start-up: as above

    colours = {m: colormaps["tab10"](i) for i, m in enumerate(METHODS)}
    cases = list(dict.fromkeys(c["case"] for c in curves))
    fig = Figure(figsize=(4.0 * len(cases) + 1.6, 3.8), layout="constrained")
    axes = fig.subplots(1, len(cases), squeeze=False)[0]
    for ax, case in zip(axes, cases):
        for r in rows or []:
            if r["case"] == case and r["method"] in (BENCHMARK, BOUND):
                level = r["exploit_rms_force_N_median"]
                ax.axhline(level, color=colours[r["method"]], ls="--" if r["method"] == BENCHMARK else ":", lw=1)
        for method in METHODS:
            pts = sorted(
                (c for c in curves if c["case"] == case and c["method"] == method), key=lambda c: c["experience_s"]
            )
            if not pts:
                continue
            x = [c["experience_s"] for c in pts]
            ax.plot(x, [c["median"] for c in pts], marker="o", ms=3, color=colours[method], label=method)
            ax.fill_between(
                x, [c["ci_low"] for c in pts], [c["ci_high"] for c in pts], color=colours[method], alpha=0.2
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(case)
        ax.set_xlabel("experience [s simulated]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("exploit rms internal force [N]\n(median, 95 % bootstrap interval)")
    handles: dict[str, Any] = {}
    for ax in axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    if rows:
        from matplotlib.lines import Line2D  # start-up: as above

        handles["p_only (level)"] = Line2D([], [], color=colours["p_only"], ls="--", lw=1)
        handles["oracle (level)"] = Line2D([], [], color=colours["oracle"], ls=":", lw=1)
    fig.legend(list(handles.values()), list(handles), loc="outside right center", fontsize=8)
    fig.savefig(path, dpi=110)
