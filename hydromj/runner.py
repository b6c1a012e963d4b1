"""The run loop: plan -> rig -> (agents) -> corrections -> servo loops -> forces.

One control period at a time, for B rigs together:

1. the task plans each ram's absolute reference over the period;
2. the agents (when learning is on) choose a correction per ram, held over the
   period, from their local load-cell readings;
3. the simulator steps the servo loops and MuJoCo through the period;
4. observers (metrics, traces, recordings) see the results; they never touch
   the physics.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Protocol

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj import config as config_mod
from hydromj.learning import LearningLoop
from hydromj.metrics import PhaseStatistics
from hydromj.reference import get_profile
from hydromj.sensors import LoadCellFilter, encoder_reading
from hydromj.simulator import RigSimulator


@dataclasses.dataclass(frozen=True)
class Phase:
    """One protocol window [t_start, t_end) [s]."""

    name: str
    t_start_s: float
    t_end_s: float
    corrections: bool
    """Agents add their corrections to the references."""
    updates: bool
    """Agents update their weights."""


def protocol(cfg: DictConfig) -> list[Phase]:
    """Phases of a run in ``task.phase_order`` (Sec. 4.2: baseline, learning, exploit).

    Without learning only the baseline runs; phases of zero length are skipped.
    """
    durations = {"baseline": float(cfg.task.baseline_s), "learning": float(cfg.task.learn_s), "exploit": float(cfg.task.exploit_s)}
    order = list(cfg.task.phase_order) if cfg.learn.enabled else ["baseline"]
    phases, t = [], 0.0
    for name in order:
        if durations[name] > 0:
            phases.append(Phase(name, t, t + durations[name], corrections=name != "baseline", updates=name == "learning"))
            t += durations[name]
    return phases


class Plan:
    """Each ram's planned absolute reference [m] at given times (``(n,)`` -> ``(n, N)``).

    A ram whose start is skewed (``imperfections.start_skew_s``) follows the
    same plan that much later, holding its initial reference until it starts.
    """

    def __init__(self, cfg: DictConfig) -> None:
        self._profile = get_profile(cfg.task.profile)
        self._args = OmegaConf.to_container(cfg.task)
        self._skew = np.asarray(cfg.imperfections.start_skew_s, dtype=np.float64)

    def __call__(self, times: np.ndarray) -> np.ndarray:
        if not self._skew.any():
            return self._profile(times, **self._args)
        return np.stack(
            [self._profile(np.maximum(times - s, 0.0), **self._args)[:, r] for r, s in enumerate(self._skew)], axis=1
        )


@dataclasses.dataclass
class PeriodRecord:
    """What observers see of one control period (all rigs).

    Attributes:
      t: ``(n,)`` sample times [s].
      phase: the phase this period belongs to.
      force: ``(n, B)`` load cell as measured (after the sensor filter) [N].
      position: ``(n, B, N)`` absolute rod-end positions [m].
      reference: ``(n, N)`` planned absolute references [m] (without corrections).
      correction: ``(B, N)`` corrections [m] held over the period.
      agent: per-ram learner signals ``name -> (B, N)`` (empty without learning).
    """

    t: np.ndarray
    phase: Phase
    force: np.ndarray
    position: np.ndarray
    reference: np.ndarray
    correction: np.ndarray
    agent: dict[str, np.ndarray]


class Observer(Protocol):
    """Something that watches the run loop (metrics, trace, MCAP, video)."""

    def on_period(self, record: PeriodRecord) -> None: ...


class TraceRecorder:
    """Keeps every physics-step sample of a few chosen rigs (for figures).

    Args:
      rigs: indices of the rigs to keep.
    """

    def __init__(self, rigs: tuple[int, ...] = (0,)) -> None:
        self.rigs = list(rigs)
        self._chunks: dict[str, list[np.ndarray]] = {}
        self._lengths: list[int] = []

    def on_period(self, record: PeriodRecord) -> None:
        """Append this period's samples."""
        rows = {
            "t": record.t,
            "force": record.force[:, self.rigs],
            "position": record.position[:, self.rigs],
            "reference": record.reference,
            "correction": record.correction[None, self.rigs],  # one row per period
        }
        for key, value in rows.items():
            self._chunks.setdefault(key, []).append(value)
        self._lengths.append(record.t.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """Concatenated traces: ``t (T,)``, ``force (T, R)``, others ``(T, R, N)``."""
        if not self._lengths:
            return {}
        out = {k: np.concatenate(v) for k, v in self._chunks.items()}
        out["correction"] = np.repeat(out["correction"], self._lengths, axis=0)
        n_traced = len(self.rigs)
        out["reference"] = np.repeat(out["reference"][:, None, :], n_traced, axis=1)
        out["tracking_error"] = out["reference"] - out["position"]
        return out


@dataclasses.dataclass
class RunResult:
    """Metrics and traces of one batched run."""

    phases: dict[str, dict[str, Any]]
    wall_s: float
    trace: dict[str, np.ndarray]
    extra: dict[str, Any]
    weights: dict[str, Any] | None = None
    """Final learner weights ``(B, N, ...)`` (None without learning)."""


def run(
    cfg: DictConfig,
    *,
    observers: list[Observer] | None = None,
    progress: bool = True,
    trial_offset: int = 0,
    trace_rigs: tuple[int, ...] = (0,),
) -> RunResult:
    """Run ``cfg.trials`` batched trials of the configured task.

    Args:
      cfg: a composed, validated :class:`hydromj.config.TrainConfig`.
      observers: extra observers of every control period.
      progress: show a progress bar on stderr (terminal only).
      trial_offset: global index of this batch's first trial; trial ``i`` draws
        its random streams from ``(cfg.seed, i)`` whatever batch it is in.
      trace_rigs: rigs (batch indices) whose every sample is kept in ``trace``.

    Returns:
      Per-phase metrics (arrays of length B), wall time, trial-0 traces.
    """
    start = time.perf_counter()
    n_rigs = int(cfg.trials)
    params = config_mod.ram_parameters(cfg)
    sim = RigSimulator(
        n_rigs,
        params,
        object_stiffness=float(cfg.object.stiffness),
        object_free_length=float(cfg.object.free_length),
        object_tension_stiffness=None if cfg.object.tension_stiffness is None else float(cfg.object.tension_stiffness),
        timestep=float(cfg.sim.dt),
        xml_path=config_mod.rig_xml(cfg),
    )
    plan = Plan(cfg)
    bias = np.asarray(cfg.imperfections.encoder_bias, dtype=np.float64)
    drift = np.asarray(cfg.imperfections.encoder_drift, dtype=np.float64)
    resolution = float(cfg.sensors.encoder_resolution)
    load_cell = None
    if cfg.sensors.load_cell_filter_rad_s is not None:
        load_cell = LoadCellFilter(float(cfg.sensors.load_cell_filter_rad_s), float(cfg.sim.dt), n_rigs)
    dt = float(cfg.sim.dt)
    n_sub = config_mod.substeps(cfg)
    phases = protocol(cfg)
    stats = {p.name: PhaseStatistics(p.name, p.t_start_s, p.t_end_s, n_rigs, sim.n_rams) for p in phases}
    trace = TraceRecorder(tuple(trace_rigs))
    watchers: list[Observer] = ([trace] if trace_rigs else []) + list(observers or [])

    sim.reset(plan(np.zeros(1))[0])
    if load_cell is not None:
        load_cell.reset(np.zeros(n_rigs))
    n_rams = sim.n_rams
    learner = LearningLoop(cfg, n_rigs, n_rams, trial_offset=trial_offset) if cfg.learn.enabled else None
    correction = np.zeros((n_rigs, n_rams))
    step_offsets = np.arange(n_sub)
    n_periods_total = sum(int(round((p.t_end_s - p.t_start_s) / (n_sub * dt))) for p in phases)

    # What each ram reads at a learning instant: the latest load-cell sample
    # (taken at the start of the last physics step) and its own tracking error.
    reading = np.zeros((n_rigs, n_rams))
    previous_reading = np.zeros((n_rigs, n_rams))
    last_error = np.zeros((n_rigs, n_rams))
    last_force = np.zeros(n_rigs)

    bar = _progress(n_periods_total, progress)
    k0 = 0  # index of the first physics step of the period
    for phase in phases:
        n_periods = int(round((phase.t_end_s - phase.t_start_s) / (n_sub * dt)))
        if learner is not None and phase.corrections and learner.safety is None:
            learner.start(stats["baseline"].summary(False)["peak_abs_force_N"])
        for _ in range(n_periods):
            previous_reading = reading
            reading = np.repeat(last_force[:, None], n_rams, axis=1)
            signals: dict[str, np.ndarray] = {}
            if learner is not None and phase.corrections:
                correction = learner.step(
                    update=phase.updates,
                    force=reading,
                    previous_force=previous_reading,
                    trajectory_error=last_error,
                    correction=correction,
                )
                signals = learner.signals
            times = (k0 + step_offsets) * dt
            reference = plan(times)
            stroke_ref = sim.layout.to_stroke(reference[:, None, :] + correction[None, :, :])
            offset = bias + drift * times[0]  # the encoders' error, held over the period
            raw_force, stroke = sim.step(stroke_ref, encoder_offset=offset[None, :], encoder_resolution=resolution)
            force = raw_force if load_cell is None else load_cell(raw_force)
            position = sim.layout.to_absolute(stroke)
            # What each ram's PC believes its position is (for its errors and messages).
            measured = sim.layout.to_absolute(encoder_reading(stroke[-1], offset[None, :], resolution))
            record = PeriodRecord(
                t=times,
                phase=phase,
                force=force,
                position=position,
                reference=reference,
                correction=correction,
                agent=signals,
            )
            stats[phase.name].add(force, correction)
            if learner is not None and phase.corrections:
                learner.observe(times[0], dt, force)
            for w in watchers:
                w.on_period(record)
            last_force = force[-1]
            last_error = reference[-1] - measured
            k0 += n_sub
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()

    summaries = {name: s.summary(with_corrections=s.name != "baseline") for name, s in stats.items()}
    extra: dict[str, Any] = {}
    weights = None
    if learner is not None:
        extra = {
            "runaway": learner.runaway.copy(),
            "runaway_time_s": learner.runaway_time_s.copy(),
            "reinits": learner.interventions,
        }
        weights = learner.team.state_dict()
    return RunResult(
        phases=summaries, wall_s=time.perf_counter() - start, trace=trace.arrays(), extra=extra, weights=weights
    )


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="period", desc="simulating", disable=None, mininterval=0.5, leave=False)
