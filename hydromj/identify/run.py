"""One identification, from a checked config and a recording to the fit and its validation."""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.errors import ConfigError
from hydromj.identify import fit as fit_mod
from hydromj.identify import report, step_share
from hydromj.identify.parameters import Candidate, ConfigCandidates
from hydromj.identify.recording import SIGNALS, Recording, check_replay
from hydromj.identify.replay import Replay
from hydromj.machines import kinds as machine_kinds
from hydromj.rig import RigDescription
from hydromj.runner import progress_bar

MAX_CORNERS = 256
"""The bounds' corners checked for a stable physics step (all of them up to 8 parameters)."""


@dataclasses.dataclass
class Identification:
    """A fit and what it predicts.

    Attributes:
      result: the fit.
      validation: ``{"fit" | "held_out": {"start" | "fitted": {signal: rms}}}``.
      observed: the recorded signals compared (the whole recording, or the validation one).
      predicted: ``start`` / ``fitted`` -> signal -> ``(samples, channels)`` on ``observed``.
      sigma: each signal's sigma.
      split_s: where the held-out part begins (None: validated on a second recording).
      notes: what the run noticed (signals not in the recording, default bounds narrowed, rows dropped).
      samples: per signal compared, the samples ``recorded`` (times; each holds ``channels`` values), ``fitted``
        (compared in the fit), ``validated`` (compared in the held-out end or the validation recording; a sample at
        the split can be in both), ``validation_recorded`` (held by the validation recording, if any) and
        ``not_compared`` (in either recording).
    """

    result: fit_mod.FitResult
    validation: dict[str, dict[str, dict[str, float]]]
    observed: dict[str, tuple[np.ndarray, np.ndarray]]
    predicted: dict[str, dict[str, np.ndarray]]
    sigma: dict[str, float]
    split_s: float | None
    notes: list[str]
    samples: dict[str, dict[str, int]] = dataclasses.field(default_factory=dict)


def sigmas(cfg: DictConfig) -> dict[str, float]:
    """Each signal's sigma from ``identify.sigma_*``."""
    s = cfg.identify
    return {
        "position": float(s.sigma_position_m),
        "load_cell": float(s.sigma_load_cell_N),
        "pressure": float(s.sigma_pressure_Pa),
    }


def model_rig(rig: RigDescription, machine: Candidate) -> RigDescription:
    """``rig`` with its cylinders built as ``machine``'s."""
    cylinders = tuple(dataclasses.replace(c, parameters=p) for c, p in zip(rig.cylinders, machine.cylinders))
    return dataclasses.replace(rig, cylinders=cylinders)


def stable_step(cfg: DictConfig, rig: RigDescription, candidates: ConfigCandidates) -> Callable[[Candidate], float]:
    """A machine's largest stable physics step [s]: the smallest ``max_stable_timestep`` of its cylinders on their
    effective masses at rest at the rig's home (the check every run makes of ``sim.dt``)."""
    from hydromj.simulator import RigSimulator  # start-up: MuJoCo only once the config is valid

    sim = RigSimulator(model_rig(rig, candidates.for_the_model()), 1, timestep=float(cfg.sim.dt))
    sim.reset(rig.initial_qpos(rig.home))
    masses = [float(m) for m in sim.hydraulics.effective_mass(sim.data)[0]]
    return lambda machine: min(p.max_stable_timestep(m) for p, m in zip(machine.cylinders, masses))


def candidates_of(cfg: DictConfig, rig: RigDescription) -> tuple[ConfigCandidates, list[str]]:
    """The free parameters of ``identify.params``, default bounds narrowed to the stable step at ``sim.dt``;
    and a note per key narrowed."""
    settings = cfg.identify
    candidates = ConfigCandidates(cfg, list(settings.params), float(settings.bound_factor))
    notes = []
    if any(p.default_bounds for p in candidates.free):
        notes = candidates.clip_to_stable(stable_step(cfg, rig, candidates), float(cfg.sim.dt))
    return candidates, notes


def check_corners(cfg: DictConfig, rig: RigDescription, candidates: ConfigCandidates) -> None:
    """Refuse bounds that reach a machine past its stable physics step (naming ``sim.dt``), or that the
    component's own checks refuse, on the corners of the bounds as one batch of rigs at rest at the rig's home."""
    from hydromj.simulator import RigSimulator  # start-up: MuJoCo only once the config is valid

    free = candidates.free
    dt = float(cfg.sim.dt)
    corners = list(itertools.product(*[(p.lower, p.upper) for p in free]))
    if len(corners) > MAX_CORNERS:
        rng = np.random.default_rng(0)
        corners = [corners[i] for i in rng.choice(len(corners), MAX_CORNERS, replace=False)]
    where = lambda b: ", ".join(f"{p.key}={v:g}" for p, v in zip(free, corners[b]))  # noqa: E731
    limit = stable_step(cfg, rig, candidates)
    limits = [limit(candidates(np.array(c))) for c in corners]
    worst = int(np.argmin(limits))
    if limits[worst] < dt:
        period = 1.0 / float(cfg.learn.rate_hz)
        steps = math.ceil(period / limits[worst] - 1e-9)
        raise ConfigError(
            f"identify.params: at the corner {where(worst)} of the bounds the physics step's stable limit is "
            f"{limits[worst]:.4g} s, below sim.dt={cfg.sim.dt}; narrow the bounds, or shorten sim.dt (e.g. "
            f"{period / steps:g}, a divisor of the control period {period:g} s)"
        )
    sim = RigSimulator(model_rig(rig, candidates.for_the_model()), len(corners), timestep=dt)
    try:
        sim.hydraulics.use_parameters([candidates(np.array(c)).cylinders for c in corners])
        sim.reset(rig.initial_qpos(rig.home))
    except ValueError as exc:
        text = str(exc)
        worst = next((b for b in range(len(corners)) if f"rig{b}/" in text), 0)
        text = text.replace(f"rig{worst}/", "")
        raise ConfigError(f"identify.params: at the corner {where(worst)} of the bounds: {text}; narrow them") from None


def identify(
    cfg: DictConfig,
    rig: RigDescription,
    recording: Recording,
    *,
    validation: Recording | None = None,
    progress: bool = True,
    log: Callable[[str], None] = lambda line: print(line, file=sys.stderr, flush=True),
) -> Identification:
    """Fit ``cfg.identify.params`` of ``rig`` to ``recording``; validate on its held-out end or on ``validation``."""
    settings = cfg.identify
    candidates, notes = candidates_of(cfg, rig)
    logged = {name: int(recording.signal(name)[0].size) for name in SIGNALS}  # before any samples are dropped
    logged_validation = {name: 0 if validation is None else int(validation.signal(name)[0].size) for name in SIGNALS}
    recording = replayable(cfg, recording)
    validation = None if validation is None else replayable(cfg, validation)
    notes += [*recording.notes, *([] if validation is None else validation.notes)]
    replay = Replay(cfg, model_rig(rig, candidates.for_the_model()), recording)
    split = recording.duration_s if validation is not None else (1.0 - float(settings.holdout)) * recording.duration_s
    window = float(settings.fit_window_s)
    if 0.0 < window < split:
        notes.append(
            f"fitted on the recording's first {window:.4g} s of {recording.duration_s:.4g} s (identify.fit_window_s); "
            + ("the rest is not compared" if validation is not None else "the rest is validated")
        )
        split = window
    wanted = [s for s in settings.signals]
    if "pressure" in wanted and not recording.has_pressures:
        wanted.remove("pressure")
        notes.append("no chamber pressures in the recording: fitted on positions and load cells")
    if not wanted:
        raise ConfigError(f"identify.signals={list(settings.signals)}: none of them is in the recording")
    sigma = {k: v for k, v in sigmas(cfg).items() if k in wanted}
    observed = replay.observed(split)
    signals = fit_mod.Signals({k: observed[k][1] for k in wanted}, sigma)
    expected = 1 + int(settings.max_evaluations) + int(settings.half_step_evaluations)
    bar = progress_bar(expected, progress, unit="sim", desc="identifying")

    def tick(stage: str, loss: float) -> None:
        if bar is not None:
            bar.set_postfix_str(f"{stage}, loss {loss:.4g}")
            bar.update(1)

    try:
        result = fit_mod.fit(
            candidates.free,
            candidates,
            lambda machines: replay.predict(machines, until_s=split),
            signals,
            population=int(settings.population),
            max_evaluations=int(settings.max_evaluations),
            step=float(settings.step),
            max_sd=float(settings.max_sd),
            seed=int(settings.seed),
            progress=tick,
        )
        if int(settings.half_step_evaluations) > 0:
            result = half_step_check(cfg, replay, candidates, result, recording, split, sigma, tick)
    finally:
        if bar is not None:
            bar.close()
    log(f"fit: {result.evaluations} batched simulations ({result.rigs} rigs) in {result.wall_s:.1f} s")
    # Both machines over the whole recording (or the validation one), one batch.
    target = replay if validation is None else Replay(cfg, replay.rig, validation)
    machines = [candidates(result.start), candidates(result.value)]
    prediction = target.predict(machines)
    every = target.observed()
    observed = {k: every[k] for k in wanted}
    predicted = {m: {k: prediction.signal(k)[b] for k in wanted} for b, m in enumerate(("start", "fitted"))}
    parts: dict[str, dict[str, dict[str, float]]] = {"fit": {}, "held_out": {}}
    cut = split if validation is None else -math.inf
    for machine in ("start", "fitted"):
        for part, values in report.rms_by_part(observed, predicted[machine], cut).items():
            parts[part][machine] = values
    samples = {}
    for name in wanted:
        fitted, validated = int(signals.observed[name].shape[0]), int((observed[name][0] >= cut).sum())
        compared = int(observed[name][0].size)  # the whole recording's (a sample at the split counted once)
        samples[name] = {
            "recorded": logged[name],
            "channels": int(signals.observed[name].shape[1]),
            "fitted": fitted,
            "validated": validated,
            "not_compared": logged[name] - compared
            if validation is None
            else logged[name] - fitted + logged_validation[name] - validated,
        }
        if validation is not None:
            samples[name]["validation_recorded"] = logged_validation[name]
    return Identification(
        result, parts, observed, predicted, sigma, split if validation is None else None, notes, samples
    )


def replayable(cfg: DictConfig, recording: Recording) -> Recording:
    """``recording`` checked against the run config (:func:`hydromj.identify.recording.check_replay`)."""
    return check_replay(
        recording,
        dt=float(cfg.sim.dt),
        rate_hz=float(cfg.learn.rate_hz),
        sigma_position_m=float(cfg.identify.sigma_position_m),
        drop_off_period_pressures=bool(cfg.identify.drop_off_period_pressures),
    )


def half_step_config(cfg: DictConfig) -> DictConfig:
    """``cfg`` at half its physics step ``sim.dt`` (the control period, learning period and all else kept)."""
    half = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(half, dict)
    half["sim"]["dt"] = 0.5 * float(cfg.sim.dt)
    return OmegaConf.create(half)


def half_step_check(
    cfg: DictConfig,
    replay: Replay,
    candidates: ConfigCandidates,
    result: fit_mod.FitResult,
    recording: Recording,
    split: float,
    sigma: dict[str, float],
    progress: Callable[[str, float], None] | None = None,
) -> fit_mod.FitResult:
    """``result`` with the physics step's share in its uncertainty: the same fit window replayed at half
    ``sim.dt`` and refit from the fit's point (``identify.half_step_evaluations``), :func:`step_share.step_check`."""
    half_cfg = half_step_config(cfg)
    half = Replay(half_cfg, replay.rig, recording)
    observed = half.observed(split)
    # The run loop reads the pressures at a period's last sample, half a step later at h / 2 than at h: the
    # recorded ones (at h's instants) fall off the half-step replay's, which then compares the other signals.
    there = [k for k in sigma if observed[k][1].size]
    signals = fit_mod.Signals({k: observed[k][1] for k in there}, {k: sigma[k] for k in there})
    settings = cfg.identify
    return step_share.step_check(
        result,
        candidates,
        lambda machines: half.predict(machines, until_s=split),
        signals,
        float(half_cfg.sim.dt),
        step=float(settings.step),
        max_evaluations=int(settings.half_step_evaluations),
        max_sd=float(settings.max_sd),
        progress=progress,
    )


def check(cfg: DictConfig) -> None:
    """The identification's own keys: one-line ``ConfigError`` naming the key and what is allowed."""
    s = cfg.identify
    if not config_mod.machine(cfg).replayable:
        replayable = [k.name for k in machine_kinds() if k.replayable]
        raise ConfigError(
            f"rig.kind={cfg.rig.kind}: identification replays a recording of its machine; "
            f"allowed: {', '.join(replayable)}"
        )
    if cfg.recording is None:
        raise ConfigError("recording: required: the path of a recording.mcap or a .csv (hydromj.identify.recording)")
    for key, path in (("recording", cfg.recording), ("identify.validation", s.validation)):
        if path is None:
            continue
        if Path(str(path)).suffix not in (".mcap", ".csv"):
            raise ConfigError(f"{key}={path}: allowed: a .mcap (hydromj's recording) or a .csv")
        if not Path(str(path)).is_file():
            raise ConfigError(f"{key}={path}: no such file")
    bad = [v for v in s.signals if v not in SIGNALS]
    if bad or not s.signals:
        raise ConfigError(f"identify.signals={list(s.signals)}: allowed: a non-empty list of {', '.join(SIGNALS)}")
    for key in ("sigma_position_m", "sigma_load_cell_N", "sigma_pressure_Pa", "max_sd", "step"):
        value = float(s[key])
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"identify.{key}={s[key]}: must be a finite number > 0")
    if not (0.0 < float(s.step) <= 0.5):
        raise ConfigError(f"identify.step={s.step}: allowed: (0, 0.5] (a central difference in the fit's coordinates)")
    if not (math.isfinite(float(s.holdout)) and 0.0 <= float(s.holdout) <= 0.75):
        raise ConfigError(f"identify.holdout={s.holdout}: allowed: 0 to 0.75 (the fraction held out at the end)")
    window = float(s.fit_window_s)
    if not (math.isfinite(window) and (window == 0.0 or 1.0 <= window <= 1e6)):
        raise ConfigError(f"identify.fit_window_s={s.fit_window_s}: allowed: 0 (no limit) or 1 to 1e6 [s]")
    if not (math.isfinite(float(s.bound_factor)) and 1.0 < float(s.bound_factor) <= 1e6):
        raise ConfigError(f"identify.bound_factor={s.bound_factor}: allowed: a number in (1, 1e6]")
    limits = (("population", 0, 4096), ("max_evaluations", 1, 1000), ("half_step_evaluations", 0, 1000))
    for key, low, high in (*limits, ("trial", 0, 1_000_000)):
        if not low <= int(s[key]) <= high:
            raise ConfigError(f"identify.{key}={s[key]}: allowed: {low} to {high}")
    if s.holdout == 0 and s.validation is None:
        raise ConfigError("identify.holdout=0: needs identify.validation=PATH (a second recording to validate on)")
    rig = config_mod.rig_description(cfg)
    check_corners(cfg, rig, candidates_of(cfg, rig)[0])  # the keys and bounds first
