"""The run loop: plan -> rig -> (agents) -> corrections -> servo loops -> forces.

One control period at a time, for B rigs of N rams together:

1. the task plans each ram's absolute reference over the period;
2. the agents (when learning is on) choose a correction per ram, held over the
   period, from their local load-cell readings;
3. the rig's kinematics turn the corrected references into cylinder strokes,
   and the simulator steps the servo loops and MuJoCo through the period;
4. observers (metrics, traces, recordings) see the results; they never touch
   the physics.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from omegaconf import DictConfig

from hydromj import config as config_mod
from hydromj import faults as faults_mod
from hydromj.agents.base import Respond
from hydromj.learning import LearningLoop
from hydromj.metrics import PhaseStatistics
from hydromj.protocol import Phase
from hydromj.records import Observer, PeriodRecord, TraceRecorder
from hydromj.reference import get_profile
from hydromj.rig import RigDescription, tile_rigs
from hydromj.sensors import LoadCellFilter, encoder_reading
from hydromj.simulator import RigSimulator, ShardedSimulator


def protocol(cfg: DictConfig) -> list[Phase]:
    """Phases of a run config in ``task.phase_order`` (:func:`hydromj.protocol.phases`)."""
    return config_mod.protocol(cfg)


class Plan:
    """The task's plan at given times: ``(n,)`` -> ``(n, N)`` ram references [m] (or ``(n, 3)`` object poses).

    A ram whose start is skewed (``imperfections.start_skew_s``) follows the
    same plan that much later, holding its initial reference until it starts.

    Args:
      cfg: run config (``task.*``, ``imperfections.start_skew_s``).
      rig: the rig (its rest pose centres the plan where the task leaves it open).
    """

    def __init__(self, cfg: DictConfig, rig: RigDescription) -> None:
        self._profile = get_profile(cfg.task.profile)
        self._args = config_mod.profile_arguments(cfg, rig)
        skew = list(cfg.imperfections.start_skew_s)
        self._skew = np.asarray(skew or [0.0], dtype=np.float64)
        self._skewed = bool(self._skew.any())

    def __call__(self, times: np.ndarray) -> np.ndarray:
        if not self._skewed:
            return self._profile(times, **self._args)
        return np.stack(
            [self._profile(np.maximum(times - s, 0.0), **self._args)[:, r] for r, s in enumerate(self._skew)], axis=1
        )


@dataclasses.dataclass
class RunResult:
    """Metrics and traces of one batched run."""

    phases: dict[str, dict[str, Any]]
    wall_s: float
    trace: dict[str, np.ndarray]
    extra: dict[str, Any]
    weights: dict[str, Any] | None = None
    """Final learner weights ``(B, N, ...)`` (None without learning)."""


@dataclasses.dataclass
class Instant:
    """What each ram reads at a learning instant (arrays ``(B, N)``).

    Attributes:
      force: F(t), the latest sample of each ram's own load cell as measured [N].
      previous_force: F(t - dt), the reading one control period earlier [N].
      trajectory_error: x^d - x [m] from the ram's own (encoder) position.
    """

    force: np.ndarray
    previous_force: np.ndarray
    trajectory_error: np.ndarray


class Episode:
    """B rigs through the protocol, one control period at a time.

    The single place where the plan, the sensors, the physics and the metrics
    meet; the native trainer (:func:`run`) and the RL environments
    (``hydromj.envs``) both drive it with :meth:`advance`.

    Args:
      cfg: a composed, validated run config (``cfg.trials`` rigs).
      observers: watchers of every control period.
      trace_rigs: rigs whose every sample is kept (:meth:`trace`).
      n_rigs: override ``cfg.trials``.
      rig: the rig, if already built from ``cfg`` (default: built here).
      trial_offset: global index of the first rig's trial (its sensor-noise stream is ``(seed, trial, 2)``).
      threads: step the rigs in this many parallel shards (:class:`~hydromj.simulator.ShardedSimulator`; same results).
      plan: the references to follow, times ``(n,)`` [s] -> ``(n, N)`` (default: the task's :class:`Plan`;
        ``hydromj.identify`` replays a recording's).
    """

    def __init__(
        self,
        cfg: DictConfig,
        *,
        observers: list[Observer] | None = None,
        trace_rigs: tuple[int, ...] = (0,),
        n_rigs: int | None = None,
        rig: RigDescription | None = None,
        trial_offset: int = 0,
        threads: int = 1,
        plan: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.cfg = cfg
        self.trial_offset = int(trial_offset)
        self.n_rigs = int(cfg.trials if n_rigs is None else n_rigs)
        self.rig = rig if rig is not None else config_mod.rig_description(cfg)
        self.dt = float(cfg.sim.dt)
        self.sim = (
            ShardedSimulator(self.rig, self.n_rigs, timestep=self.dt, shards=threads)
            if threads > 1
            else RigSimulator(self.rig, self.n_rigs, timestep=self.dt)
        )
        self.n_rams = self.rig.n_rams
        self.n_springs = len(self.rig.springs)
        self.kinematics = self.rig.kinematics
        self.plan = plan if plan is not None else Plan(cfg, self.rig)
        self.n_sub = config_mod.substeps(cfg)
        self.phases = protocol(cfg)
        self.max_force = self.rig.allowable_force(float(cfg.reward.max_force))  # (N,) per ram
        self._least_max_force = float(np.min(self.max_force))  # no sample below it can start a runaway
        self._bias = np.asarray(config_mod.per_cylinder(cfg, "encoder_bias", self.rig), dtype=np.float64)
        self._drift = np.asarray(config_mod.per_cylinder(cfg, "encoder_drift", self.rig), dtype=np.float64)
        self._slip = np.asarray(config_mod.per_cylinder(cfg, "encoder_slip", self.rig), dtype=np.float64)
        self._travelled = np.zeros((self.n_rigs, self.rig.n_cylinders))  # stroke distance so far [m]
        self._slipping = bool(self._slip.any())
        self._encoder_errors = bool(self._bias.any() or self._drift.any() or self._slipping)
        self._no_offset = np.zeros((self.n_rigs, self.rig.n_cylinders))  # what the sum below is without them
        self._last_stroke: np.ndarray | None = None
        self._resolution = float(cfg.sensors.encoder_resolution)
        self._load_cell = None
        if cfg.sensors.load_cell_filter_rad_s is not None:
            self._load_cell = LoadCellFilter(
                float(cfg.sensors.load_cell_filter_rad_s), self.dt, self.n_rigs * self.n_rams
            )
        self._cell_noise = float(cfg.sensors.load_cell_noise)
        self._cell_resolution = float(cfg.sensors.load_cell_resolution)
        self._faults = faults_mod.schedule(cfg)
        self.valve_faults = faults_mod.ValveFaults(self._faults, self.n_rigs, trial_offset=self.trial_offset)
        self._strokes = np.array([c.parameters.stroke for c in self.rig.cylinders])
        self._schedule = [
            p for p in self.phases for _ in range(int(round((p.t_end_s - p.t_start_s) / (self.n_sub * self.dt))))
        ]
        self._trace = TraceRecorder(tuple(trace_rigs))
        self.watchers: list[Observer] = ([self._trace] if trace_rigs else []) + list(observers or [])
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Back to t = 0: at rest at the plan, spools closed, metrics cleared (``seed``: new sensor-noise streams)."""
        self.seed = int(self.cfg.seed) if seed is None else int(seed)
        self.sim.reset(self.kinematics.initial_qpos(self.plan(np.zeros(1))[0]))
        self.valve_faults.reset(self.sim)
        self.sensor_faults = faults_mod.SensorFaults(
            self._faults, self.n_rigs, trial_offset=self.trial_offset, seed=self.seed, dt=self.dt
        )
        if self._load_cell is not None:
            self._load_cell.reset(np.zeros(self.n_rigs * self.n_rams))
        self._noise_rngs = (
            [
                np.random.default_rng(np.random.SeedSequence((self.seed, self.trial_offset + b, 2)))
                for b in range(self.n_rigs)
            ]
            if self._cell_noise > 0
            else []
        )
        self.stats = {
            p.name: PhaseStatistics(p.name, p.t_start_s, p.t_end_s, self.n_rigs, self.n_rams, self.n_springs)
            for p in self.phases
        }
        self.period = 0
        zeros = np.zeros((self.n_rigs, self.n_rams))
        self.instant = Instant(zeros, zeros.copy(), zeros.copy())
        self.runaway = np.zeros(self.n_rigs, dtype=bool)
        self.runaway_time_s = np.full(self.n_rigs, np.nan)
        self._travelled[:] = 0.0
        self._last_stroke = None

    def use_load_cell_filters(self, poles_rad_s: np.ndarray) -> None:
        """Give rig b's load cells the filter pole ``poles_rad_s[b]`` [rad/s] from the next :meth:`reset` on.

        B candidate sensors in one batch (``hydromj.identify``); the config's
        ``sensors.load_cell_filter_rad_s`` is every rig's otherwise.
        """
        poles = np.asarray(poles_rad_s, dtype=np.float64)
        if poles.shape != (self.n_rigs,) or not (np.isfinite(poles).all() and (poles > 0).all()):
            raise ValueError(f"poles_rad_s: need {self.n_rigs} finite poles > 0 [rad/s], got {poles}")
        self._load_cell = LoadCellFilter(np.repeat(poles, self.n_rams), self.dt, self.n_rigs * self.n_rams)

    @property
    def n_periods(self) -> int:
        """Control periods in the whole protocol."""
        return len(self._schedule)

    @property
    def correction_periods(self) -> int:
        """Control periods of the phases with corrections (learning, exploit): an RL episode's steps."""
        return sum(1 for p in self._schedule if p.corrections)

    @property
    def done(self) -> bool:
        """Whether the protocol is over."""
        return self.period >= len(self._schedule)

    @property
    def phase(self) -> Phase:
        """Phase of the next period."""
        return self._schedule[min(self.period, len(self._schedule) - 1)]

    def baseline_peak_force(self) -> np.ndarray:
        """``(B, N)`` max |F| [N] each ram's load cell has read so far in the baseline (the P-only peak)."""
        return self.stats["baseline"].cell_peak()

    def _track_travel(self, stroke: np.ndarray) -> None:
        """Add this period's stroke distance ``(n, B, N)`` [m], either direction, to each cylinder's total."""
        if not self._slipping:
            return
        previous = stroke[:1] if self._last_stroke is None else self._last_stroke[None]
        self._travelled += np.abs(np.diff(np.concatenate([previous, stroke]), axis=0)).sum(axis=0)
        self._last_stroke = stroke[-1].copy()

    def _measure(self, raw: np.ndarray) -> np.ndarray:
        """Each ram's load cell as its computer reads it: raw ``(n, B, N)`` [N] -> noise -> ADC -> filter."""
        reading = raw
        if self._noise_rngs:
            noise = np.stack([rng.standard_normal(raw.shape[::2]) for rng in self._noise_rngs], axis=1)
            reading = reading + self._cell_noise * noise
        if self._cell_resolution > 0:
            reading = np.floor(reading / self._cell_resolution + 0.5) * self._cell_resolution
        if self._load_cell is None:
            return reading
        n = raw.shape[0]
        return self._load_cell(reading.reshape(n, -1)).reshape(raw.shape)

    def advance(
        self, correction: np.ndarray, agent_signals: dict[str, np.ndarray] | None = None
    ) -> PeriodRecord | None:
        """Run one control period with ``correction`` ``(B, N)`` [m] held on the agents' references.

        Returns:
          The period's :class:`~hydromj.records.PeriodRecord`, the one the episode's observers saw; None if it
          has no observers (then none is built).
        """
        phase = self.phase
        times = (self.period * self.n_sub + np.arange(self.n_sub)) * self.dt
        plan = self.plan(times)
        reference = self.kinematics.agent_references(plan)
        stroke_ref = self.kinematics.cylinder_references(plan, correction)
        # The encoders' error, held over the period: bias, drift in time, slip per distance travelled.
        offset = (
            self._bias + self._drift * times[0] + self._slip * self._travelled
            if self._encoder_errors
            else self._no_offset
        )  # (B, N)
        if self.valve_faults:
            self.valve_faults.apply(self.sim, times[0])
            stroke_ref = self.valve_faults.references(times, stroke_ref, self._strokes)
        if self.sensor_faults:
            extra = self.sensor_faults.encoder_offset(times[0], self.n_rigs, self.rig.n_cylinders)
            offset = offset if extra is None else offset + extra
        clips_before = self.sim.hydraulics.pressure_clips.copy()
        raw_force, stroke, springs = self.sim.step(
            stroke_ref, encoder_offset=offset, encoder_resolution=self._resolution
        )
        # The true reading (metrics, runaway) and what each ram's computer reads (learners, safety, messages).
        cell = self._measure(raw_force)
        force = self.sensor_faults.load_cells(times, cell)
        self._track_travel(stroke)
        position, task_error = self.kinematics.measure(plan, stroke)
        # What each agent's computer believes its position is (for its errors and messages).
        readings = encoder_reading(stroke[-1], offset, self._resolution)
        measured = self.kinematics.agent_positions(readings[None], plan[-1:])[0]
        supply_pressure = self.sim.hydraulics.supply_pressure
        self.stats[phase.name].add(
            cell,
            correction,
            springs=springs,
            tracking_error=tile_rigs(reference, self.n_rigs) - position,
            task_error=task_error,
            pressure_clips=self.sim.hydraulics.pressure_clips - clips_before,
            supply_pressure=supply_pressure,
        )
        if phase.corrections and not self.runaway.all() and np.abs(cell).max() >= self._least_max_force:
            hit = (np.abs(cell) >= self.max_force).any(axis=2)
            new = hit.any(axis=0) & ~self.runaway
            if new.any():
                self.runaway_time_s[new] = times[hit.argmax(axis=0)[new]]
                self.runaway |= new
        # What the observers see, built only for them (its copies are work that no one would read).
        if self.watchers:
            record = PeriodRecord(
                t=times,
                phase=phase,
                force=force,
                springs=springs,
                position=position,
                reference=reference,
                correction=correction,
                agent=agent_signals or {},
                qpos=self.sim.rig_qpos(),
                pressures=self.sim.hydraulics.pressures(),
                strokes=stroke[-1].copy(),
                supply_pressure=supply_pressure.copy(),
            )
            for w in self.watchers:
                w.on_period(record)
        else:
            record = None
        # Readings at the next learning instant: the last sample of this period.
        self.instant = Instant(
            force=force[-1].copy(),
            previous_force=self.instant.force,
            trajectory_error=reference[-1] - measured,
        )
        self.period += 1
        return record

    def summaries(self) -> dict[str, dict[str, Any]]:
        """Per-phase metrics, arrays of length B (``(B, N)`` per ram); sharing judged against the baseline's c*."""
        target = self.stats["baseline"].ideal_sharing()
        return {
            name: s.summary(with_corrections=s.name != "baseline", sharing_target=target)
            for name, s in self.stats.items()
        }

    def trace(self) -> dict[str, np.ndarray]:
        """Every sample of the traced rigs."""
        return self._trace.arrays()


def run(
    cfg: DictConfig,
    *,
    observers: list[Observer] | None = None,
    progress: bool = True,
    trial_offset: int = 0,
    trace_rigs: tuple[int, ...] = (0,),
    rig: RigDescription | None = None,
    learners: Callable[[Episode], Any] | None = None,
) -> RunResult:
    """Run ``cfg.trials`` batched trials of the configured task (the native trainer).

    Args:
      cfg: a composed, validated :class:`hydromj.config.TrainConfig`.
      observers: extra observers of every control period.
      progress: show a progress bar on stderr (terminal only).
      trial_offset: global index of this batch's first trial; trial ``i`` draws
        its random streams from ``(cfg.seed, i)`` whatever batch it is in.
      trace_rigs: rigs (batch indices) whose every sample is kept in ``trace``.
      rig: the rig, if already built from ``cfg``.
      learners: ``(episode) -> learners`` with the interface of :class:`hydromj.learning.LearningLoop`
        (``started``, ``start``, ``step``, ``signals``, ``interventions``, ``fault_counts``, ``weights``);
        default: the in-process LearningLoop. ``hydromj.deploy`` puts its remote learners here.

    Returns:
      Per-phase metrics (arrays of length B), wall time, trial-0 traces.
    """
    start = time.perf_counter()
    episode = Episode(cfg, observers=observers, trace_rigs=trace_rigs, rig=rig, trial_offset=trial_offset)
    learner = None
    if cfg.learn.enabled:
        learner = (
            learners(episode)
            if learners is not None
            else LearningLoop(
                cfg,
                episode.n_rigs,
                episode.n_rams,
                trial_offset=trial_offset,
                max_force=episode.max_force,
                rig=episode.rig,
                respond=cell_response(cfg, episode.rig),
            )
        )
    correction = np.zeros((episode.n_rigs, episode.n_rams))
    bar = progress_bar(episode.n_periods, progress)
    while not episode.done:
        phase = episode.phase
        signals: dict[str, np.ndarray] = {}
        if learner is not None and phase.corrections:
            if not learner.started:
                learner.start(episode.baseline_peak_force())
            now = episode.instant
            correction = learner.step(
                update=phase.updates,
                force=now.force,
                previous_force=now.previous_force,
                trajectory_error=now.trajectory_error,
                correction=correction,
            )
            signals = learner.signals
        episode.advance(correction, signals)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()

    extra: dict[str, Any] = {}
    weights = None
    if learner is not None:
        extra = {
            "runaway": episode.runaway.copy(),
            "runaway_time_s": episode.runaway_time_s.copy(),
            "reinits": learner.interventions,
            **learner.fault_counts(),
        }
        weights = learner.weights()
    return RunResult(
        phases=episode.summaries(),
        wall_s=time.perf_counter() - start,
        trace=episode.trace(),
        extra=extra,
        weights=weights,
    )


def cell_response(cfg: DictConfig, rig: RigDescription) -> Respond:
    """How the rig's load cells answer held corrections (:data:`hydromj.agents.base.Respond`), for agents that
    identify the plant: K copies of the rig run the task's P-only start, copy k holding ``corrections[k]``."""

    def respond(corrections: np.ndarray, seconds: float) -> np.ndarray:
        episode = Episode(cfg, n_rigs=corrections.shape[0], trace_rigs=(), rig=rig)
        periods = max(1, int(round(seconds / (episode.n_sub * episode.dt))))
        for _ in range(min(periods, episode.n_periods)):
            episode.advance(corrections)
        return episode.instant.force

    return respond


def progress_bar(total: int, enabled: bool, *, unit: str = "period", desc: str = "simulating"):
    """A tqdm bar on stderr, shown on a terminal only (None when not ``enabled``)."""
    if not enabled:
        return None
    from tqdm import tqdm  # start-up: tqdm only with a progress bar

    return tqdm(total=total, unit=unit, desc=desc, disable=None, mininterval=0.5, leave=False)
