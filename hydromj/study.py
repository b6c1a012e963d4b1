"""``python -m hydromj.study study=NAME [key=value ...]``: Monte Carlo studies.

Studies (``studies/*.yaml``): ``fig6`` (500 trials, no communication),
``fig8`` (500 trials, communication), ``hidden_sweep`` (hidden sizes 2..24,
100 trials of 90 s learning each). Any run override applies (``trials=``,
``seed=``, ``task.*``, ``learn.*``, ``comm=`` ...), plus ``study.*``.

Writes to ``outdir`` (default ``outputs/study-<name>``): ``summary.json``
(per-trial values and statistics per condition), ``trials.csv``, the figure(s)
as PNG, ``blocks/`` (finished work; rerunning the same command resumes from it).

Scale-out with Hydra launchers, one job per chunk of blocks, e.g.::

    python -m hydromj.study -m study=fig6 study.n_chunks=4 study.chunk=0,1,2,3 \\
        hydra/launcher=joblib outdir=runs/fig6

The job that completes the last block writes the summary; running the plain
command on the same ``outdir`` afterwards (re)writes it from the blocks.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from hydromj import cli
from hydromj import config as config_mod


def default_outdir(name: str) -> Path:
    """``outputs/study-<name>``: stable, so that rerunning resumes."""
    return Path("outputs") / f"study-{name}"


def _workers_asked(args: list[str]) -> int | None:
    """The worker count a command line will run with, if it is plain to see (``study.workers=N`` or the default)."""
    from hydromj.config.schema import StudySpec

    if any(a in ("-h", "--help", "--cfg", "-c") or a.startswith("@") for a in args):
        return None  # no blocks will run (or the count may come from a file)
    given = [a.partition("=")[2] for a in args if a.startswith("study.workers=")]
    if not given:
        return StudySpec.workers
    return int(given[-1]) if given[-1].isdigit() else None


def _single(args: list[str]) -> int:
    from hydromj import montecarlo  # start-up: the study machinery only once the command runs

    workers = _workers_asked(args)
    if workers is not None:
        montecarlo.prestart_workers(workers)

    app = cli.App(
        "study_app",
        __doc__,
        _run,
        lambda cfg: default_outdir(cfg.study.name),
        check=montecarlo.validate_study,
        interrupted=lambda outdir: (
            f"interrupted: finished blocks are kept in {outdir.resolve() / 'blocks'}; "
            f"run the same command again to resume"
        ),
        write_failed=lambda outdir: "finished blocks are kept",
    )
    return cli.main(app, args)


def _run(cfg, rig, outdir: Path) -> int:  # noqa: ARG001 (each block builds its own rigs, in its worker)
    # torch is imported where blocks are computed (the workers, or here with one worker), not in a parent
    # that only hands out blocks and merges them: ~0.3 GiB less at the peak.
    from hydromj import montecarlo  # start-up: the study machinery only once the config is valid

    summary = montecarlo.run_study(cfg, outdir)
    if summary is not None:
        report(summary)
    print(f"results written to {outdir.resolve()}")
    return 0


def report(summary: dict) -> None:
    """Print the headline numbers of each condition."""
    phase = summary["metric_phase"]
    for cond in summary["conditions"]:
        st = cond["statistics"]
        rms = st[f"{phase}.rms_force_N"]
        line = (
            f"{cond['label']:>20}: {cond['trials']} trials, {phase} rms F median {rms['median']:.3f} N "
            f"(q1 {rms['q1']:.3f}, q3 {rms['q3']:.3f}, max {rms['max']:.2f})"
        )
        c1 = cond["per_trial"].get(f"{phase}.c1")
        sharing = cond["per_trial"].get(f"{phase}.sharing")
        if c1 is not None and sharing is not None and len(sharing[0]) == 2:
            c = np.asarray([np.nan if v is None else v for v in c1], dtype=float)
            line += (
                f", c1 in [{np.nanmin(c):.3f}, {np.nanmax(c):.3f}], "
                f"{100 * np.nanmean((c >= 0.3) & (c <= 0.7)):.0f} % in [0.3, 0.7]"
            )
        elif sharing is not None:
            internal = st[f"{phase}.internal_rms_force_N"]
            ok = np.asarray(cond["per_trial"][f"{phase}.sharing_ok"], dtype=float)
            line += (
                f", internal rms F median {internal['median']:.3f} N, {100 * np.nanmean(ok):.0f} % sharing well "
                f"(every c_i / c_i* in [0.6, 1.4])"
            )
        if "rms_reduction_pct" in st:
            line += f", reduction mean {st['rms_reduction_pct']['mean']:.1f} %"
        if "runaways" in cond:
            line += f"; runaways {cond['runaways']}, interventions {cond['reinits_total']}"
        print(line)


def _first_of_sweeps(args: list[str]) -> list[str]:
    # For up-front checking of a multirun: take the first value of each sweep.
    out = []
    for a in args:
        if a in ("-m", "--multirun") or a.startswith("hydra/") or a.startswith("hydra."):
            continue
        key, sep, value = a.partition("=")
        if sep:
            m = re.fullmatch(r"range\((\d+)\s*(?:,.*)?\)", value)
            value = (m.group(1) if "," in value else "0") if m else value.split(",")[0]
        out.append(f"{key}{sep}{value}")
    return out


def _multirun(args: list[str]) -> int:
    from hydromj import montecarlo  # start-up: the study machinery only once the config is valid

    try:
        cfg = config_mod.compose(_first_of_sweeps(args), "study_app")
        montecarlo.validate_study(cfg)
    except config_mod.ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not cfg.outdir:
        print("error: outdir: a multirun needs an explicit outdir shared by its jobs", file=sys.stderr)
        return 2
    hydra_dir = Path(cfg.outdir).resolve() / ".hydra_multirun"
    sys.argv = [sys.argv[0]] + config_mod.expand_switches(args) + [f"hydra.sweep.dir={hydra_dir}"]
    config_mod.register("study_app")  # Hydra's own entry point reads the app from its store
    _make_hydra_job()()
    return 0


def _job(cfg) -> None:
    """One Hydra job: compute this chunk's blocks (and the summary if all are done)."""
    import torch  # start-up: torch (~1 s) only where a network is built

    from hydromj import montecarlo  # start-up: the study machinery only once the config is valid

    torch.set_num_threads(1)
    montecarlo.validate_study(cfg)
    # The launcher runs the jobs in parallel; each job computes its blocks in-process.
    summary = montecarlo.run_study(cfg, Path(cfg.outdir), progress=False, workers=1)
    if summary is not None:
        report(summary)


def _make_hydra_job():
    # Made when a multirun starts, not at import: the study's workers import this module (as their
    # parent's main) and need no Hydra. The launchers' job processes get Hydra's store from the parent.
    import hydra  # start-up: Hydra only when a config is composed

    return hydra.main(version_base=None, config_path=None, config_name="study_app")(_job)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    if ("-m" in args or "--multirun" in args) and not any(a in ("-h", "--help", "--cfg", "-c") for a in args):
        return _multirun(args)
    return _single(args)


if __name__ == "__main__":
    cli.end_process(main())
