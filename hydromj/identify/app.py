"""The command: its schema (a run config plus ``recording`` and ``identify.*``), its checks and its outputs."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from omegaconf import DictConfig

from hydromj import cli, config
from hydromj.config.schema import TrainConfig
from hydromj.identify import report
from hydromj.identify import run as run_mod
from hydromj.identify.recording import SIGNALS, load


@dataclass
class IdentifySettings:
    """What to fit and how (``python -m hydromj.identify``)."""

    params: list[str] = field(default_factory=list)
    """Config keys to fit, each ``KEY`` or ``KEY:LOWER:UPPER``: ``hydraulics.<field>``,
    ``rig.cylinders.<actuator>.<field>``, ``control.kp``, ``sensors.load_cell_filter_rad_s``."""
    bound_factor: float = 3.0
    """A key given without bounds ranges over [value / this, value x this] about its config value."""
    trial: int = 0
    """Which recorded trial of a ``recording.mcap`` to fit."""
    validation: Optional[str] = None
    """A second recording to validate on (default: the held-out end of ``recording``)."""
    holdout: float = 0.25
    """Fraction of the recording held out at its end and predicted to validate the fit (0 with ``validation``)."""
    fit_window_s: float = 60.0
    """The most seconds of the recording the fit replays, from its start [s] (0: no limit). A longer recording's
    rest is validated with the held-out end: the replay starts from rest, so only a recording's start can be
    replayed (a machine's state later, its pressures, spools and encoders' slip, is not in the recording), and
    every fitted second costs every candidate machine a simulated second."""
    signals: list[str] = field(default_factory=lambda: list(SIGNALS))
    """Recorded signals the loss compares: position | load_cell | pressure (those logged)."""
    sigma_position_m: float = 1.0e-5
    """Noise of a position reading [m] (an encoder of 25 um counts: 7 um): the unit of its residuals."""
    sigma_load_cell_N: float = 0.5
    """Noise of a load-cell reading [N]."""
    sigma_pressure_Pa: float = 5.0e4
    """Noise of a pressure transducer [Pa] (0.05 MPa: 0.2 % of a 25 MPa sensor's range)."""
    population: int = 32
    """Candidate machines of the screen, simulated as one batch (0: none, start from the config's values)."""
    max_evaluations: int = 30
    """Most batched simulations of the Gauss-Newton refinement (each 2P + 1 machines)."""
    step: float = 0.1
    """Central-difference step of the Jacobian, in the fit's coordinates (10 % for a positive parameter): the
    secant over the scale of the fit's moves, which the encoders' quantisation inside the P loops roughens at
    finer scales."""
    max_sd: float = 0.1
    """A parameter counts as identified when its standard deviation is below this (10 % for a positive one)."""
    half_step_evaluations: int = 3
    """Batched simulations (each 2P + 1 machines at twice the physics steps) of a refit from the fitted point at
    half ``sim.dt``: twice the move estimates each parameter's bias from the step, added to its sd; a parameter
    that moves by more than 2 noise sds and 1 % is flagged step-sensitive (0: not checked)."""
    seed: int = 0
    """Scramble of the screen's Sobol points."""
    drop_nonfinite_rows: bool = False
    """Drop a CSV recording's rows with a non-finite cell (nan, inf) or no sample instead of refusing them (the
    reference is then interpolated across them; a note says how many)."""
    shift_time_origin: bool = False
    """Take a recording's first sample as t = 0 (absolute time stamps) instead of refusing one that does not
    start at 0."""
    drop_off_period_pressures: bool = False
    """Compare only the chamber pressures logged at control periods' last samples (the run loop reads them
    there, one physics step before each period's end) instead of refusing a recording with others; a note
    says how many were dropped."""


@dataclass
class IdentifyConfig(TrainConfig):
    """``python -m hydromj.identify`` configuration: the rig's run config plus the identification."""

    recording: Optional[str] = None
    """The recording to fit: hydromj's ``recording.mcap`` or a CSV (``hydromj.identify.recording``)."""
    identify: IdentifySettings = field(default_factory=IdentifySettings)


def _check(cfg: DictConfig) -> None:
    run_mod.check(cfg)


def _identify(cfg: DictConfig, rig: Any, outdir: Path) -> int:
    from hydromj.outputs import staged_directory, write_json  # start-up: only when results are written

    names = [c.actuator for c in rig.cylinders]
    options = {
        "n_rams": rig.n_rams,
        "cylinders": names,
        "trial": int(cfg.identify.trial),
        "drop_nonfinite_rows": bool(cfg.identify.drop_nonfinite_rows),
        "shift_time_origin": bool(cfg.identify.shift_time_origin),
    }
    recording = load(cfg.recording, **options)
    validation = (
        None if cfg.identify.validation is None else load(cfg.identify.validation, key="identify.validation", **options)
    )
    began = time.perf_counter()
    found = run_mod.identify(cfg, rig, recording, validation=validation)
    wall = time.perf_counter() - began
    window = (
        f"all {recording.duration_s:.1f} s of {cfg.recording}, validated on {cfg.identify.validation}"
        if validation is not None
        else f"0-{found.split_s:.1f} s of {recording.duration_s:.1f} s, the rest held out"
    )
    table = report.markdown(found.result, found.validation, found.sigma, recording=str(cfg.recording), window=window)
    table += report.samples_markdown(found.samples, held_out=validation is None)
    with staged_directory(outdir) as stage:
        (stage / "identified.yaml").write_text(report.identified_yaml(found.result, cli.fitted_under(cfg)))
        (stage / "identify.md").write_text(table)
        write_json(
            stage / "identify.json",
            report.summary(
                found.result,
                {
                    "validation": found.validation,
                    "sigma": found.sigma,
                    "samples": found.samples,
                    "wall_s": wall,
                    "notes": found.notes,
                    "fitted_under": cli.fitted_under(cfg),
                },
            ),
        )
        plot_reference = (
            (recording.t, recording.reference) if validation is None else (validation.t, validation.reference)
        )
        report.plot(
            stage / "identify.png",
            found.observed,
            found.predicted,
            plot_reference,
            found.sigma,
            found.split_s,
            found.result,
        )
    for note in found.notes:
        print(f"note: {note}", file=sys.stderr)
    print(table)
    print(report.one_line(found.result.table()))
    print(f"results written to {outdir.resolve()} ({wall:.1f} s)")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    from hydromj.identify import __doc__ as usage

    config.register("identify_app", IdentifyConfig)
    app = cli.App(
        "identify_app",
        usage or "",
        _identify,
        lambda cfg: Path(f"outputs/identify-{time.strftime('%Y%m%d-%H%M%S')}"),
        check=_check,
        interrupted=lambda outdir: "interrupted: nothing written",
    )
    return cli.main(app, argv)
