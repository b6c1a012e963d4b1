"""``python -m hydromj.train [key=value ...]``: run the rig, write results.

Examples::

    python -m hydromj.train task=sine learn=false task.baseline_s=10
    python -m hydromj.train task=sine comm=true trials=100 outdir=runs/comm

Writes ``metrics.json``, ``config.yaml`` (the resolved config) and
``run.png`` to ``outdir`` and prints where they went. Bad input gives one line
on stderr and exit status 2; a diverging simulation exit status 1.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.outputs import per_trial, staged_directory, write_json
from hydromj.plotting import plot_run
from hydromj.runner import RunResult, protocol, run
from hydromj.simulator import SimulationDiverged


def default_outdir(cfg: DictConfig) -> Path:
    """``outputs/<task>-<yyyymmdd-hhmmss>`` under the cwd."""
    return Path("outputs") / f"{cfg.task.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def metrics_payload(cfg: DictConfig, result: RunResult) -> dict:
    """The ``metrics.json`` document."""
    n = int(cfg.trials)
    phases = {name: {k: per_trial(v, n) for k, v in values.items()} for name, values in result.phases.items()}
    payload = {"phases": phases}
    payload.update({k: per_trial(v, n) for k, v in result.extra.items()})
    payload["config"] = OmegaConf.to_container(cfg, resolve=True)
    payload["wall_s"] = result.wall_s
    return payload


def write_results(cfg: DictConfig, result: RunResult, outdir: Path) -> Path:
    """Write metrics, config and figure atomically to ``outdir``."""
    with staged_directory(outdir) as stage:
        write_json(stage / "metrics.json", metrics_payload(cfg, result))
        (stage / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
        windows = [(p.name, p.t_start_s, p.t_end_s) for p in protocol(cfg)]
        mode = "learning" + (" with communication" if cfg.comm.enabled else "") if cfg.learn.enabled else "P control only"
        plot_run(result.trace, windows, stage / "run.png", f"hydromj task={cfg.task.name}, {mode}, trial 0 of {cfg.trials}")
    return outdir.resolve()


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    try:
        cfg = config_mod.compose(args)
    except config_mod.ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    outdir = Path(cfg.outdir) if cfg.outdir else default_outdir(cfg)
    try:
        result = run(cfg)
    except SimulationDiverged as exc:
        print(f"error: simulation diverged: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; nothing written", file=sys.stderr)
        return 130
    where = write_results(cfg, result, outdir)
    baseline = result.phases["baseline"]
    print(f"baseline rms F = {_fmt(baseline['rms_force_N'])} N, peak |F| = {_fmt(baseline['peak_abs_force_N'])} N")
    print(f"results written to {where}")
    return 0


def _fmt(values) -> str:
    import numpy as np

    v = np.asarray(values)
    return f"{v.item():.3f}" if v.size == 1 else f"median {np.median(v):.3f}"


if __name__ == "__main__":
    sys.exit(main())
