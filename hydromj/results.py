"""What a run writes and prints: ``metrics.json``, ``config.yaml``, ``run.png``, ``checkpoint.pt``, the summary.

Shared by ``hydromj.train`` and ``hydromj.deploy`` (the same run loop, so the
same results), and the MCAP recorder they both attach.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj import faults
from hydromj.checkpoint import CHECKPOINT_NAME, save_checkpoint
from hydromj.metrics import distribution
from hydromj.outputs import per_trial, write_json

if TYPE_CHECKING:
    from hydromj.runner import RunResult


def default_outdir(cfg: DictConfig) -> Path:
    """``outputs/<task>-<yyyymmdd-hhmmss>`` under the cwd."""
    return Path("outputs") / f"{cfg.task.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def metrics_payload(cfg: DictConfig, result: RunResult) -> dict:
    """The ``metrics.json`` document."""
    n = int(cfg.trials)
    phases = {name: {k: per_trial(v, n) for k, v in values.items()} for name, values in result.phases.items()}
    payload: dict[str, Any] = {"phases": phases}
    payload.update({k: per_trial(v, n) for k, v in result.extra.items()})
    if n > 1:
        payload["summary"] = summarize(result)
    payload["faults"] = faults.events(cfg)
    payload["config"] = OmegaConf.to_container(cfg, resolve=True)
    payload["wall_s"] = result.wall_s
    return payload


def summarize(result: RunResult) -> dict:
    """Distribution over trials of every per-trial metric (per ram for per-ram metrics), plus event counts."""
    out: dict = {
        phase: {
            k: (distribution(v) if v.ndim == 1 else [distribution(col) for col in v.T])
            for k, v in values.items()
            if isinstance(v, np.ndarray)
        }
        for phase, values in result.phases.items()
    }
    if "runaway" in result.extra:
        runaway = np.asarray(result.extra["runaway"])
        reinits = np.asarray(result.extra["reinits"])
        out["nonfinite_resets_total"] = int(np.sum(result.extra["nonfinite_resets"]))
        out["comm_timeouts_total"] = int(np.sum(result.extra["comm_timeouts"]))
        out["runaways"] = int(runaway.sum())
        out["runaway_rate"] = float(runaway.mean())
        out["reinits_total"] = int(reinits.sum())
        out["trials_with_reinits"] = int((reinits > 0).sum())
    return out


def mcap_recorder(cfg: DictConfig, rig, stage: Path):
    """The ``recording.mcap`` observer of a run (None with ``record.mcap=false`` or ``record.trials=0``)."""
    from hydromj.recording import McapRecorder  # only a run that records pays for mcap

    n_record = min(int(cfg.record.trials), int(cfg.trials))
    if not cfg.record.mcap or n_record <= 0:
        return None
    decimation = int(round(1.0 / (float(cfg.record.rate_hz) * float(cfg.sim.dt))))
    return McapRecorder(
        stage / "recording.mcap",
        n_trials=n_record,
        n_rams=rig.n_rams,
        decimation=decimation,
        agent_names=rig.agent_names,
        cylinders=tuple((c.actuator, c.parameters.piston_area, c.parameters.annulus_area) for c in rig.cylinders),
        faults=faults.schedule(cfg),
        timestep=float(cfg.sim.dt),
    )


def write_results(
    cfg: DictConfig, result: RunResult, stage: Path, extra_metrics: dict | None = None, plotter=None
) -> None:
    """Write metrics (with ``extra_metrics`` added at the top level), config, figure and checkpoint into the
    staging folder.

    ``plotter``: draws ``run.png`` (a :class:`hydromj.plotting.PlotProcess`; default: in this process).
    """
    if plotter is None:
        from hydromj import plotting as plotter  # start-up: matplotlib only when a figure is drawn here

    write_json(stage / "metrics.json", {**metrics_payload(cfg, result), **(extra_metrics or {})})
    (stage / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    windows = [(p.name, p.t_start_s, p.t_end_s) for p in config_mod.protocol(cfg)]
    mode = "learning" + (" with communication" if cfg.comm.enabled else "") if cfg.learn.enabled else "P control only"
    kind = config_mod.machine(cfg)
    plotter.plot_run(
        result.trace,
        windows,
        stage / "run.png",
        f"hydromj rig={cfg.rig.name} task={cfg.task.name}, {mode}, trial 0 of {cfg.trials}",
        cylinder_names=config_mod.cylinder_names(cfg) if kind.figure_cylinders else (),
        position_label=kind.position_label,
        events=faults.trace_events(cfg, 0),
    )
    if result.weights is not None:
        meta = {
            "task": str(cfg.task.name),
            "seed": int(cfg.seed),
            "trials": int(cfg.trials),
            "hidden_control": int(cfg.learn.hidden_control),
            "hidden_estimator": int(cfg.learn.hidden_estimator),
        }
        save_checkpoint(stage / CHECKPOINT_NAME, result.weights, meta)


def print_summary(cfg: DictConfig, result: RunResult) -> None:
    """The headline numbers of each phase, the scheduled faults and the runaways, on stdout."""
    n_rams = int(cfg.rig.n_rams)
    for name, values in result.phases.items():
        line = f"{name:>9} {values['t_start_s']:5.1f}-{values['t_end_s']:5.1f} s: "
        if n_rams == 2:
            line += f"rms F = {_fmt(values['rms_force_N'])} N, p-p F = {_fmt(values['p2p_force_N'])} N"
        else:
            line += (
                f"internal rms F = {_fmt(values['internal_rms_force_N'])} N, "
                f"peak = {_fmt(values['internal_peak_force_N'])} N"
            )
        if "c1" in values:
            line += f", c1 = {_fmt(values['c1'])}" if n_rams == 2 else ""
            line += f", sharing well: {100 * np.mean(values['sharing_ok']):.0f} %"
        print(line)
    for event in faults.events(cfg):
        print(
            f"fault: {event['kind']} on ram {event['ram']} from {event['start_s']:g} to {event['end_s']:g} s "
            f"(trials: {event['rigs']})"
        )
    if "runaway" in result.extra:
        print(
            f"runaways: {int(np.sum(result.extra['runaway']))} of {cfg.trials}; "
            f"safety ({cfg.learn.safety}) interventions: {int(np.sum(result.extra['reinits']))}"
        )


def _fmt(values) -> str:
    v = np.asarray(values)
    return f"{v.item():.3f}" if v.size == 1 else f"median {np.median(v):.3f}"
