"""``python -m hydromj.train [key=value ...]``: run the rig, write results.

Examples::

    python -m hydromj.train task=sine learn=false task.baseline_s=10
    python -m hydromj.train task=sine comm=true trials=100 outdir=runs/comm

Writes ``metrics.json``, ``config.yaml`` (the resolved config), ``run.png``
(trial 0), ``recording.mcap``, when learning ``checkpoint.pt``, and with
``render=true`` ``video.mp4`` (trial 0, off-screen) to ``outdir`` and prints
where they went. Bad input gives one line
on stderr and exit status 2; a diverging simulation exit status 1.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.checkpoint import CHECKPOINT_NAME, save_checkpoint
from hydromj.metrics import distribution
from hydromj.outputs import per_trial, prepare_outdir, staged_directory, write_json

if TYPE_CHECKING:
    from hydromj.runner import RunResult

# The simulator, torch and matplotlib are imported only once the config is
# valid, so a typo costs a fraction of a second; torch only for the agents
# built on it.
TORCH_AGENTS = ("srv", "ppo", "sac")


def default_outdir(cfg: DictConfig) -> Path:
    """``outputs/<task>-<yyyymmdd-hhmmss>`` under the cwd."""
    return Path("outputs") / f"{cfg.task.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def metrics_payload(cfg: DictConfig, result: "RunResult") -> dict:
    """The ``metrics.json`` document."""
    n = int(cfg.trials)
    phases = {name: {k: per_trial(v, n) for k, v in values.items()} for name, values in result.phases.items()}
    payload = {"phases": phases}
    payload.update({k: per_trial(v, n) for k, v in result.extra.items()})
    if n > 1:
        payload["summary"] = summarize(result)
    from hydromj import faults

    payload["faults"] = faults.events(cfg)
    payload["config"] = OmegaConf.to_container(cfg, resolve=True)
    payload["wall_s"] = result.wall_s
    return payload


def summarize(result: "RunResult") -> dict:
    """Distribution over trials of every per-trial metric (per ram for per-ram metrics), plus event counts."""
    out: dict = {
        phase: {k: (distribution(v) if v.ndim == 1 else [distribution(col) for col in v.T])
                for k, v in values.items() if isinstance(v, np.ndarray)}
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
    from hydromj import faults
    from hydromj.recording import McapRecorder

    n_record = min(int(cfg.record.trials), int(cfg.trials))
    if not cfg.record.mcap or n_record <= 0:
        return None
    decimation = int(round(1.0 / (float(cfg.record.rate_hz) * float(cfg.sim.dt))))
    return McapRecorder(stage / "recording.mcap", n_trials=n_record, n_rams=rig.n_rams, decimation=decimation,
                        agent_names=rig.agent_names,
                        cylinders=tuple((c.actuator, c.parameters.piston_area, c.parameters.annulus_area)
                                        for c in rig.cylinders), faults=faults.schedule(cfg))


def write_results(cfg: DictConfig, result: "RunResult", stage: Path, extra_metrics: dict | None = None,
                  plotter=None) -> None:
    """Write metrics (with ``extra_metrics`` added at the top level), config, figure and checkpoint into the staging folder.

    ``plotter``: draws ``run.png`` (a :class:`hydromj.plotting.PlotProcess`; default: in this process).
    """
    from hydromj import faults
    from hydromj.runner import protocol

    if plotter is None:
        from hydromj import plotting as plotter

    write_json(stage / "metrics.json", {**metrics_payload(cfg, result), **(extra_metrics or {})})
    (stage / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    windows = [(p.name, p.t_start_s, p.t_end_s) for p in protocol(cfg)]
    mode = "learning" + (" with communication" if cfg.comm.enabled else "") if cfg.learn.enabled else "P control only"
    arms = cfg.rig.kind == "arms"
    plotter.plot_run(result.trace, windows, stage / "run.png",
             f"hydromj rig={cfg.rig.name} task={cfg.task.name}, {mode}, trial 0 of {cfg.trials}",
             cylinder_names=config_mod.cylinder_names(cfg) if arms else (),
             position_label="grasp along the bar" if arms else "position", events=faults.trace_events(cfg, 0))
    if result.weights is not None:
        meta = {
            "task": str(cfg.task.name),
            "seed": int(cfg.seed),
            "trials": int(cfg.trials),
            "hidden_control": int(cfg.learn.hidden_control),
            "hidden_estimator": int(cfg.learn.hidden_estimator),
        }
        save_checkpoint(stage / CHECKPOINT_NAME, result.weights, meta)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in args):
        print(__doc__)
        return 0
    from hydromj.plotting import PlotProcess

    # run.png's helper starts now: matplotlib's import overlaps composing and simulating.
    with PlotProcess() as plotter:
        return _train(args, plotter)


def _train(args: list[str], plotter) -> int:
    if _wants_video(args):
        # MuJoCo picks its GL backend at import, and validating the config imports it.
        from hydromj.glbackend import select_gl_backend

        try:
            select_gl_backend()
        except RuntimeError as exc:
            print(f"error: render=true: {exc}", file=sys.stderr)
            return 2
    try:
        cfg = config_mod.compose(args)
    except config_mod.ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from hydromj.runner import run
    from hydromj.simulator import SimulationDiverged

    if cfg.learn.enabled and cfg.agent in TORCH_AGENTS:
        import torch  # ~1 s to import: only for the agents that use it

        # The networks are tiny: intra-op threads only add overhead (and suffer
        # most when the cores are shared), so an entry point runs torch on one.
        torch.set_num_threads(1)

    outdir = Path(cfg.outdir) if cfg.outdir else default_outdir(cfg)
    if not prepare_outdir(outdir):
        return 2
    rig = config_mod.rig_description(cfg)
    try:
        with staged_directory(outdir) as stage:
            observers = []
            recorder = mcap_recorder(cfg, rig, stage)
            if recorder is not None:
                observers.append(recorder)
            video = _video_recorder(cfg, rig, stage) if cfg.render else None
            if video is not None:
                observers.append(video)
            try:
                result = run(cfg, observers=observers, rig=rig)
            finally:
                if recorder is not None:
                    recorder.close()
                if video is not None:
                    video.close()
            write_results(cfg, result, stage, plotter=plotter)
    except SimulationDiverged as exc:
        print(f"error: simulation diverged: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # e.g. a full disk: the staged folder is gone, earlier results are untouched
        print(f"error: writing results to {outdir}: {exc.strerror or exc}; nothing written", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; nothing written", file=sys.stderr)
        return 130
    _print_summary(cfg, result)
    print(f"results written to {outdir.resolve()}")
    return 0


def _wants_video(args: list[str]) -> bool:
    return any(a.replace(" ", "").lower() in ("render=true", "render=1", "render=yes", "render=on") for a in args)


def _video_recorder(cfg: DictConfig, rig, stage: Path):
    """A VideoRecorder of trial 0 posing its own one-rig model from the run's records."""
    from hydromj.render import VideoRecorder
    from hydromj.simulator import RigSimulator

    one_rig = RigSimulator(rig, 1, timestep=float(cfg.sim.dt))
    v = cfg.video
    return VideoRecorder(one_rig.model, None, stage / "video.mp4", fps=float(v.fps), playback_speed=float(v.playback_speed),
                         width=int(v.width), height=int(v.height), camera=str(v.camera), rig=0,
                         force_scale_N=float(cfg.reward.max_force) / 4)


def _print_summary(cfg: DictConfig, result: "RunResult") -> None:
    n_rams = int(cfg.rig.n_rams)
    for name, values in result.phases.items():
        line = f"{name:>9} {values['t_start_s']:5.1f}-{values['t_end_s']:5.1f} s: "
        if n_rams == 2:
            line += f"rms F = {_fmt(values['rms_force_N'])} N, p-p F = {_fmt(values['p2p_force_N'])} N"
        else:
            line += (f"internal rms F = {_fmt(values['internal_rms_force_N'])} N, "
                     f"peak = {_fmt(values['internal_peak_force_N'])} N")
        if "c1" in values:
            line += f", c1 = {_fmt(values['c1'])}" if n_rams == 2 else ""
            line += f", sharing well: {100 * np.mean(values['sharing_ok']):.0f} %"
        print(line)
    for event in _fault_events(cfg):
        print(f"fault: {event['kind']} on ram {event['ram']} from {event['start_s']:g} to {event['end_s']:g} s "
              f"(trials: {event['rigs']})")
    if "runaway" in result.extra:
        print(f"runaways: {int(np.sum(result.extra['runaway']))} of {cfg.trials}; safety ({cfg.learn.safety}) interventions: {int(np.sum(result.extra['reinits']))}")


def _fault_events(cfg: DictConfig) -> list[dict]:
    from hydromj import faults

    return faults.events(cfg)


def _fmt(values) -> str:
    v = np.asarray(values)
    return f"{v.item():.3f}" if v.size == 1 else f"median {np.median(v):.3f}"


if __name__ == "__main__":
    sys.exit(main())
