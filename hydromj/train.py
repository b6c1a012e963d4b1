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
from pathlib import Path

from omegaconf import DictConfig

from hydromj import cli
from hydromj.agents import get_spec
from hydromj.outputs import staged_directory
from hydromj.results import default_outdir, mcap_recorder, print_summary, write_results

# The simulator, torch and matplotlib are imported only once the config is
# valid, so a typo costs a fraction of a second; torch only for the agents
# built on it (their AgentSpec's needs_torch).


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    from hydromj.plotting import PlotProcess  # start-up: matplotlib only when a figure is drawn

    args = list(sys.argv[1:] if argv is None else argv)
    if _wants_video(args):
        # MuJoCo picks its GL backend at import, and validating the config imports it.
        from hydromj.glbackend import select_gl_backend  # start-up: only with render=true (before MuJoCo is imported)

        try:
            select_gl_backend()
        except RuntimeError as exc:
            print(f"error: render=true: {exc}", file=sys.stderr)
            return cli.EXIT_BAD_INPUT
    # run.png's helper starts now: matplotlib's import overlaps composing and simulating.
    with PlotProcess() as plotter:
        app = cli.App("train", __doc__, lambda cfg, rig, outdir: _train(cfg, rig, outdir, plotter), default_outdir)
        return cli.main(app, args)


def _train(cfg: DictConfig, rig, outdir: Path, plotter) -> int:
    from hydromj.runner import run  # start-up: the run loop (MuJoCo, numba) only once the config is valid

    if cfg.learn.enabled and get_spec(str(cfg.agent)).needs_torch:
        import torch  # ~1 s to import: only for the agents that use it

        # The networks are tiny: intra-op threads only add overhead (and suffer
        # most when the cores are shared), so an entry point runs torch on one.
        torch.set_num_threads(1)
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
    print_summary(cfg, result)
    print(f"results written to {outdir.resolve()}")
    return 0


def _wants_video(args: list[str]) -> bool:
    return any(a.replace(" ", "").lower() in ("render=true", "render=1", "render=yes", "render=on") for a in args)


def _video_recorder(cfg: DictConfig, rig, stage: Path):
    """A VideoRecorder of trial 0 posing its own one-rig model from the run's records."""
    from hydromj.render import VideoRecorder  # start-up: MuJoCo's renderer only with render=true
    from hydromj.simulator import RigSimulator  # start-up: MuJoCo and the compiled loop only once the config is valid

    one_rig = RigSimulator(rig, 1, timestep=float(cfg.sim.dt))
    v = cfg.video
    return VideoRecorder(
        one_rig.model,
        None,
        stage / "video.mp4",
        fps=float(v.fps),
        playback_speed=float(v.playback_speed),
        width=int(v.width),
        height=int(v.height),
        camera=str(v.camera),
        rig=0,
        force_scale_N=float(cfg.reward.max_force) / 4,
    )


if __name__ == "__main__":
    cli.end_process(main())
