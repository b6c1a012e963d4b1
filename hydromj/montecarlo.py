"""Monte Carlo studies: many independent trials in fixed blocks, resumable, chunkable.

A study is one or more *conditions* (a sweep point each) of ``trials`` trials.
Trials are cut into fixed *blocks* of ``study.block_trials`` consecutive trial
indices; a block is always simulated as one batch of exactly those trials, so
its numbers do not depend on where, when or next to what it ran. Each finished
block is written at once to ``<outdir>/blocks/`` (atomically). That gives:

* both cores: blocks are shared by ``study.workers`` processes;
* interruption: SIGINT/SIGTERM loses only the blocks in flight; the same
  command resumes;
* scale-out: a Hydra multirun job computes the blocks ``index % n_chunks ==
  chunk``; whichever invocation finds every block done writes the summary,
  which is therefore identical to a single-process run of the same seeds.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import signal
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any, cast

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod

# Keys that change how a study is computed, not what it computes.
_EXECUTION_KEYS = ("outdir", "study.workers", "study.chunk", "study.n_chunks", "study.traces", "record")


@dataclasses.dataclass(frozen=True)
class Condition:
    """One sweep point: a label and the config values it sets."""

    label: str
    values: dict[str, Any]

    @property
    def slug(self) -> str:
        """File-name safe label."""
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", self.label)


@dataclasses.dataclass(frozen=True)
class Block:
    """Trials ``[first, first + count)`` of one condition."""

    index: int
    condition: int
    first: int
    count: int


def conditions(cfg: DictConfig) -> list[Condition]:
    """The study's sweep points, or its named ``study.conditions`` (a single ``all`` condition without either)."""
    if cfg.study.conditions:
        return [Condition(str(label), dict(values or {})) for label, values in cfg.study.conditions.items()]
    keys = list(cfg.study.sweep_keys)
    if not keys:
        return [Condition("all", {})]
    return [Condition(f"{cfg.study.sweep_label or keys[0]}={v}", {k: v for k in keys}) for v in cfg.study.sweep_values]


def blocks(cfg: DictConfig) -> list[Block]:
    """All blocks of the study, in a fixed order."""
    out: list[Block] = []
    size = int(cfg.study.block_trials)
    for c, _ in enumerate(conditions(cfg)):
        for first in range(0, int(cfg.trials), size):
            out.append(Block(len(out), c, first, min(size, int(cfg.trials) - first)))
    return out


def condition_config(cfg: DictConfig, condition: Condition, *, trials: int) -> DictConfig:
    """The run config of one block: the study's run config with the sweep values set."""
    base = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    base.pop("study", None)
    run_cfg = cast(DictConfig, OmegaConf.merge(OmegaConf.structured(config_mod.TrainConfig), base))
    for key, value in condition.values.items():
        OmegaConf.update(run_cfg, key, value, merge=False)
    run_cfg.trials = trials
    run_cfg.record.mcap = False
    OmegaConf.set_readonly(run_cfg, True)
    return run_cfg


def fingerprint(cfg: DictConfig) -> str:
    """Hash of everything that affects the study's numbers."""
    data = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    for key in _EXECUTION_KEYS:
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.get(part, {})
        node.pop(parts[-1], None)
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def validate_study(cfg: DictConfig) -> None:
    """Reject study settings that cannot work (one-line ConfigError)."""
    err = config_mod.ConfigError
    spec = cfg.study
    if spec.figure not in ("scatter", "sweep", "table"):
        raise err(f"study.figure={spec.figure}: allowed: scatter, sweep, table")
    if spec.conditions and spec.sweep_keys:
        raise err("study.conditions and study.sweep_keys: give one or the other")
    for label, values in spec.conditions.items():
        for key in values or {}:
            if OmegaConf.select(cfg, key, default="__missing__") == "__missing__":
                raise err(f"study.conditions.{label}: {key} is not a config key")
    if spec.metric_phase not in ("baseline", "learning", "exploit"):
        raise err(f"study.metric_phase={spec.metric_phase}: allowed: baseline, learning, exploit")
    present = {p.name for p in config_mod.protocol(cfg)}
    if spec.metric_phase not in present:
        raise err(f"study.metric_phase={spec.metric_phase}: this protocol has only {', '.join(sorted(present))}")
    for key in ("block_trials", "workers", "n_chunks"):
        if spec[key] < 1:
            raise err(f"study.{key}={spec[key]}: must be an integer >= 1")
    if spec.chunk is not None and not 0 <= spec.chunk < spec.n_chunks:
        raise err(f"study.chunk={spec.chunk}: must be in [0, study.n_chunks={spec.n_chunks})")
    if bool(spec.sweep_keys) != bool(spec.sweep_values):
        raise err("study.sweep_keys and study.sweep_values: give both or neither")
    for key in spec.sweep_keys:
        if OmegaConf.select(cfg, key, default="__missing__") == "__missing__":
            raise err(f"study.sweep_keys: {key} is not a config key")
    if spec.figure == "sweep" and not spec.sweep_keys:
        raise err("study.figure=sweep needs study.sweep_keys and study.sweep_values")
    for t in spec.traces:
        if not 0 <= t < cfg.trials:
            raise err(f"study.traces: trial {t} is outside [0, trials={cfg.trials})")
    for condition in conditions(cfg):
        try:
            config_mod.validate(condition_config(cfg, condition, trials=1))
        except config_mod.ConfigError as exc:
            raise err(f"{condition.label}: {exc}") from None


# ---------------------------------------------------------------- block work
def _block_path(outdir: Path, cond: Condition, block: Block) -> Path:
    return outdir / "blocks" / f"{cond.slug}__trials{block.first:05d}-{block.first + block.count - 1:05d}.json"


def run_block(job: dict) -> dict:
    """Simulate one block (runs in a worker process). ``job`` is plain data."""
    from hydromj.runner import run  # start-up: the run loop (MuJoCo, numba) only once the config is valid

    cfg = OmegaConf.create(job["config"])
    trace_rigs = tuple(job["trace_rigs"])
    result = run(cfg, progress=False, trial_offset=job["first"], trace_rigs=trace_rigs)
    per_trial: dict[str, list] = {}
    for phase, values in result.phases.items():
        for key, value in values.items():
            if isinstance(value, np.ndarray):
                per_trial[f"{phase}.{key}"] = value.astype(np.float64).tolist()  # (B,) or (B, N) per ram
    for key, value in result.extra.items():
        per_trial[key] = [v.item() if hasattr(v, "item") else v for v in np.asarray(value)]
    traces = {}
    if trace_rigs:
        arrays = result.trace
        for i, rig in enumerate(trace_rigs):
            traces[job["first"] + rig] = {k: (v[:, i].tolist() if k != "t" else v.tolist()) for k, v in arrays.items()}
    return {
        "index": job["index"],
        "first": job["first"],
        "count": job["count"],
        "per_trial": per_trial,
        "traces": traces,
        "wall_s": result.wall_s,
    }


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def _remove_temporaries(outdir: Path) -> None:
    """Delete the half-written temporaries of :func:`_write_atomic` left by a killed study (``kill -9``)."""
    for folder in (outdir, outdir / "blocks", outdir / "traces"):
        for path in folder.glob(".*.*"):
            if path.is_file():
                path.unlink()


def _worker_init() -> None:
    # The parent decides about interruptions; workers share the cores evenly.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker_threads()
    import hydromj.runner  # noqa: F401  start-up: the run loop's imports before the first block arrives


_prestarted: dict[str, Any] = {}


def prestart_workers(workers: int) -> None:
    """Start the worker processes now, so that their imports (~2 s) overlap the parent composing and checking
    the config; :func:`run_study` uses them if it needs that many, and they are ended at exit otherwise."""
    if workers <= 1 or "pool" in _prestarted:
        return
    import atexit

    _prestarted["pool"] = (workers, _new_pool(workers))
    atexit.register(_discard_prestarted)


def _new_pool(workers: int):
    import multiprocessing as mp  # start-up: only for a study with workers

    return mp.get_context("spawn").Pool(workers, initializer=_worker_init)


def _discard_prestarted() -> None:
    held = _prestarted.pop("pool", None)
    if held is not None:
        held[1].terminate()
        held[1].join()


def _pool(workers: int):
    """A pool of ``workers`` processes: the prestarted one if it has as many, else a new one."""
    held = _prestarted.pop("pool", None)
    if held is not None and held[0] == workers:
        return held[1]
    if held is not None:
        held[1].terminate()
    return _new_pool(workers)


def _worker_threads() -> None:
    """torch on one thread where blocks are computed (tiny networks; see hydromj.train)."""
    import torch  # start-up: torch (~1 s) only where a network is built

    torch.set_num_threads(1)


class _Interruption:
    """Whether SIGINT/SIGTERM arrived during :func:`run_study`."""

    requested = False


def _interrupt(signum, frame):  # noqa: ARG001
    # The signal lands wherever the main thread happens to be, possibly inside
    # a library that turns the KeyboardInterrupt into an error of its own
    # (OmegaConf raises a ConfigKeyError); the flag lets run_study tell.
    _Interruption.requested = True
    raise KeyboardInterrupt


def run_study(
    cfg: DictConfig, outdir: Path, *, progress: bool = True, workers: int | None = None
) -> dict[str, Any] | None:
    """Compute the missing blocks this invocation owns; summarise if all are done.

    Args:
      cfg: composed study config.
      outdir: study folder (created; resumed if it holds blocks of the same study).
      progress: progress bar / per-block lines on stderr.
      workers: processes to use (default ``cfg.study.workers``).

    Returns:
      The summary when every block of the study is complete, else None.

    Raises:
      KeyboardInterrupt: on SIGINT/SIGTERM, after the finished blocks are saved.
    """
    outdir.mkdir(parents=True, exist_ok=True)
    _remove_temporaries(outdir)
    stamp = fingerprint(cfg)
    manifest = outdir / "study.json"
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if old["fingerprint"] != stamp:
            raise config_mod.ConfigError(
                f"outdir={outdir}: holds study {old['name']!r} with other settings; resume with the same "
                f"overrides or choose another outdir"
            )
    else:
        _write_atomic(
            manifest,
            json.dumps(
                {"name": cfg.study.name, "fingerprint": stamp, "config": OmegaConf.to_container(cfg, resolve=True)},
                indent=2,
            ),
        )
    conds = conditions(cfg)
    all_blocks = blocks(cfg)
    mine = [b for b in all_blocks if cfg.study.chunk is None or b.index % cfg.study.n_chunks == cfg.study.chunk]
    todo = [b for b in mine if not _block_path(outdir, conds[b.condition], b).exists()]
    traces = set(cfg.study.traces)
    jobs = []
    for b in todo:
        trace_rigs = [t - b.first for t in sorted(traces) if b.condition == 0 and b.first <= t < b.first + b.count]
        jobs.append(
            {
                "index": b.index,
                "first": b.first,
                "count": b.count,
                "trace_rigs": trace_rigs,
                "config": OmegaConf.to_container(condition_config(cfg, conds[b.condition], trials=b.count)),
            }
        )
    done_before = len(mine) - len(todo)
    # Whether this invocation completes the study (its figure follows the blocks).
    running = {b.index for b in todo}
    completes = all(b.index in running or _block_path(outdir, conds[b.condition], b).exists() for b in all_blocks)
    workers = int(cfg.study.workers if workers is None else workers)
    _say(
        f"study {cfg.study.name}: {len(all_blocks)} blocks of <= {cfg.study.block_trials} trials; "
        f"{done_before} of this invocation's {len(mine)} already done, "
        f"{len(todo)} to run on {min(workers, max(1, len(todo)))} process(es)"
    )
    _Interruption.requested = False
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    start = time.perf_counter()
    try:
        for result in _execute(jobs, workers, progress, then_summarise=completes):
            b = all_blocks[result["index"]]
            record = {"fingerprint": stamp, "condition": conds[b.condition].label, **result}
            traces_of_block = record.pop("traces")
            for trial, trace in traces_of_block.items():
                _write_atomic(outdir / "traces" / f"trial{trial:05d}.json", json.dumps(trace))
            _write_atomic(_block_path(outdir, conds[b.condition], b), json.dumps(record))
    except Exception:
        if _Interruption.requested:  # an interruption that a library re-raised as its own error
            raise KeyboardInterrupt from None
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    _write_atomic(outdir / "timing.json", json.dumps({"wall_s": time.perf_counter() - start, "blocks_run": len(jobs)}))
    missing = [b for b in all_blocks if not _block_path(outdir, conds[b.condition], b).exists()]
    if missing:
        _say(f"{len(all_blocks) - len(missing)} of {len(all_blocks)} blocks done; the others belong to other chunks")
        return None
    return summarize(cfg, outdir)


def _execute(jobs: list[dict], workers: int, progress: bool, then_summarise: bool = False) -> Iterable[dict]:
    from tqdm import tqdm  # start-up: tqdm only with a progress bar

    bar = tqdm(total=len(jobs), unit="block", desc="study", disable=None if progress else True, leave=False)
    tty = sys.stderr.isatty()
    try:
        if workers <= 1 or len(jobs) <= 1:
            _discard_prestarted()
            _worker_threads()  # the blocks run in this process
            for job in jobs:
                result = run_block(job)
                bar.update(1)
                if not tty:
                    _say(
                        f"block {job['index']} (trials {job['first']}-{job['first'] + job['count'] - 1}) "
                        f"done in {result['wall_s']:.1f} s"
                    )
                yield result
            return
        n_workers = min(workers, len(jobs))
        pool = _pool(n_workers)
        try:
            for done, result in enumerate(pool.imap_unordered(run_block, jobs), 1):
                bar.update(1)
                if not tty:
                    _say(
                        f"block {result['index']} (trials {result['first']}-{result['first'] + result['count'] - 1}) "
                        f"done in {result['wall_s']:.1f} s"
                    )
                yield result
                if then_summarise and 0 < len(jobs) - done == n_workers - 1:
                    # The first worker with no block left is idle from here on: the summary figure's
                    # imports (~0.4 s) take its core instead of following the last block.
                    from hydromj.plotting import load_matplotlib  # start-up: matplotlib only when a figure is drawn

                    load_matplotlib()
        finally:
            pool.terminate()  # every block is back (or the study stops): the idle workers need not wind down
            pool.join()
    finally:
        bar.close()


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


# ----------------------------------------------------------------- summary
def summarize(cfg: DictConfig, outdir: Path) -> dict[str, Any]:
    """Combine all block files into ``summary.json``, ``trials.csv`` and the figure(s)."""
    from hydromj.metrics import distribution  # start-up: numba (the metrics' compiled loop) after the prestart

    conds = conditions(cfg)
    stamp = fingerprint(cfg)
    out_conditions = []
    for c, cond in enumerate(conds):
        parts = []
        for b in (b for b in blocks(cfg) if b.condition == c):
            record = json.loads(_block_path(outdir, cond, b).read_text())
            if record["fingerprint"] != stamp:
                raise config_mod.ConfigError(f"outdir={outdir}: block {b.index} was computed with other settings")
            parts.append(record)
        parts.sort(key=lambda r: r["first"])
        per_trial: dict[str, list] = {k: sum((p["per_trial"][k] for p in parts), []) for k in parts[0]["per_trial"]}
        # Reduction of the object's internal force (for two unfiltered rams: the load cell's rms).
        if (
            "baseline.internal_rms_force_N" in per_trial
            and f"{cfg.study.metric_phase}.internal_rms_force_N" in per_trial
        ):
            base = np.asarray(per_trial["baseline.internal_rms_force_N"])
            after = np.asarray(per_trial[f"{cfg.study.metric_phase}.internal_rms_force_N"])
            per_trial["rms_reduction_pct"] = (100.0 * (1.0 - after / base)).tolist()
        stats = {}
        for k, v in per_trial.items():
            if k == "runaway":
                continue
            values = np.asarray(v, dtype=float)
            stats[k] = distribution(values) if values.ndim == 1 else [distribution(col) for col in values.T]
        entry = {
            "label": cond.label,
            "values": cond.values,
            "trials": len(per_trial["baseline.rms_force_N"]),
            "trial_seeds": (
                f"SeedSequence(({int(cfg.seed)}, i)) for i in 0..{len(per_trial['baseline.rms_force_N']) - 1}"
            ),
            "per_trial": per_trial,
            "statistics": stats,
        }
        if "runaway" in per_trial:
            reinits = np.asarray(per_trial["reinits"])
            entry["runaways"] = int(np.sum(per_trial["runaway"]))
            entry["reinits_total"] = int(reinits.sum())
            entry["trials_with_reinits"] = int((reinits > 0).sum())
        out_conditions.append(entry)
    summary = {
        "study": str(cfg.study.name),
        "metric_phase": str(cfg.study.metric_phase),
        "fingerprint": stamp,
        "conditions": out_conditions,
        "config": _without_execution_keys(cfg),
    }
    _write_atomic(outdir / "summary.json", json.dumps(_clean(summary), indent=1))
    _write_csv(outdir / "trials.csv", out_conditions)
    if cfg.study.figure == "table":
        _write_atomic(outdir / "table.md", table_markdown(summary))
    from hydromj.plotting import plot_study  # start-up: matplotlib only when a figure is drawn

    plot_study(summary, outdir, cfg, rows=condition_rows(summary) if cfg.study.figure == "table" else None)
    for trace_file in sorted((outdir / "traces").glob("trial*.json")):
        _plot_trace(trace_file, cfg)
    return summary


def condition_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per condition: the metric phase's internal rms force (median, quartiles), the peak internal
    force over the corrected phases (median, max), c1 or sharing, runaways and the learners' interventions."""
    phase = summary["metric_phase"]
    rows = []
    for cond in summary["conditions"]:
        pt = cond["per_trial"]
        rms = np.asarray(pt[f"{phase}.internal_rms_force_N"], dtype=float)
        peaks = [
            np.asarray(pt[k], dtype=float)
            for k in ("learning.internal_peak_force_N", "exploit.internal_peak_force_N")
            if k in pt
        ]
        peak = np.max(peaks, axis=0) if peaks else np.full_like(rms, np.nan)
        sharing = np.asarray(pt.get(f"{phase}.sharing_ok", [np.nan]), dtype=float)
        c1 = np.asarray([np.nan if v is None else v for v in pt.get(f"{phase}.c1", [None])], dtype=float)
        q1, med, q3 = np.percentile(rms, [25, 50, 75])
        rows.append(
            {
                "condition": cond["label"],
                "trials": len(rms),
                "rms_median_N": med,
                "rms_q1_N": q1,
                "rms_q3_N": q3,
                "peak_median_N": float(np.median(peak)),
                "peak_max_N": float(np.max(peak)),
                "c1_median": float(np.nanmedian(c1)) if np.isfinite(c1).any() else None,
                "sharing_ok_pct": 100.0 * float(np.nanmean(sharing)) if np.isfinite(sharing).any() else None,
                "runaways": int(cond.get("runaways", 0)),
                "interventions": int(cond.get("reinits_total", 0)),
                "nonfinite_resets": int(np.sum(pt.get("nonfinite_resets", [0]))),
                "comm_timeouts_median": float(np.median(pt.get("comm_timeouts", [0]))),
            }
        )
    return rows


def table_markdown(summary: dict[str, Any]) -> str:
    """``table.md``: :func:`condition_rows` as a Markdown table."""
    phase = summary["metric_phase"]
    lines = [
        f"Study `{summary['study']}`: internal rms force over the {phase} phase (median [q1-q3]), peak internal "
        f"force over learning and exploit (median / max), runaways, safety interventions, non-finite "
        f"corrections reset, message timeouts (median instants per trial).",
        "",
        "| condition | trials | rms F [N] | peak F [N] | c1 | sharing well | runaways | interventions "
        "| non-finite resets | timeouts |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in condition_rows(summary):
        c1 = "" if r["c1_median"] is None else f"{r['c1_median']:.2f}"
        ok = "" if r["sharing_ok_pct"] is None else f"{r['sharing_ok_pct']:.0f} %"
        lines.append(
            f"| {r['condition']} | {r['trials']} | {r['rms_median_N']:.3f} [{r['rms_q1_N']:.3f}-{r['rms_q3_N']:.3f}] "
            f"| {r['peak_median_N']:.1f} / {r['peak_max_N']:.1f} | {c1} | {ok} | {r['runaways']} "
            f"| {r['interventions']} | {r['nonfinite_resets']} | {r['comm_timeouts_median']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def _plot_trace(path: Path, cfg: DictConfig) -> None:
    from hydromj.plotting import plot_run  # start-up: matplotlib only when a figure is drawn

    png = path.with_suffix(".png")
    if png.exists():
        return
    data = json.loads(path.read_text())
    trace = {k: np.asarray(v)[:, None] if k != "t" else np.asarray(v) for k, v in data.items()}
    windows = [(p.name, p.t_start_s, p.t_end_s) for p in config_mod.protocol(cfg)]
    plot_run(trace, windows, png, f"study {cfg.study.name}, {path.stem}")


def _without_execution_keys(cfg: DictConfig) -> dict:
    data = cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True))
    data.pop("outdir", None)
    for key in ("workers", "chunk", "n_chunks"):
        data["study"].pop(key, None)
    return data


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _cell(x: object) -> str:
    """A CSV cell: empty for None, 0/1 for a flag, the shortest round-trip text of a number."""
    if x is None:
        return ""
    if isinstance(x, (bool, np.bool_)):
        return str(int(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x)) if isinstance(x, (float, np.floating)) else str(x)


def _write_csv(path: Path, conditions_: list[dict]) -> None:
    """One row per trial; a per-ram metric becomes one column per ram (``key[1]`` .. ``key[N]``)."""
    keys = sorted({k for c in conditions_ for k in c["per_trial"]})
    width = {}
    for k in keys:
        first = next(c["per_trial"][k][0] for c in conditions_ if k in c["per_trial"])
        width[k] = len(first) if isinstance(first, list) else 0
    header: list[str] = []
    for k in keys:
        header += [f"{k}[{i + 1}]" for i in range(width[k])] if width[k] else [k]
    lines = ["condition,trial," + ",".join(header)]
    for c in conditions_:
        n = c["trials"]
        for i in range(n):
            row = [c["label"], str(i)]
            for k in keys:
                v = c["per_trial"].get(k, [None] * n)[i]
                cells = v if width[k] else [v]
                if v is None:
                    cells = [None] * max(width[k], 1)
                row += [_cell(x) for x in cells]
            lines.append(",".join(row))
    _write_atomic(path, "\n".join(lines) + "\n")
