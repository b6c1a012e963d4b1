"""A recording's inputs replayed on B candidate machines at once: one batched model, one run loop.

The run loop is the trainer's (:class:`hydromj.runner.Episode`): the same
servo loops, encoders (bias, drift, slip, quantisation), load-cell filter and
MuJoCo rigid bodies, with the task's plan replaced by the recorded references
(a cubic spline through the samples) and the recorded corrections held per control period.
Rig b of the batch is candidate b (``HydraulicCylinders.use_parameters``,
``Episode.use_load_cell_filters``). What is predicted is what the recording
holds, at its times: each sample at time t is compared with the physics step
starting at the nearest multiple of ``sim.dt`` (positions and load cells, as
hydromj records them) and the chamber pressures at control periods' last samples
(the states the run loop sees, one step before each period's end), with recorded pressures within half a step of
one. Sensor noise is not simulated: the prediction is the noiseless reading.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hydromj.identify.parameters import Candidate
from hydromj.identify.recording import Recording, pressure_periods
from hydromj.records import PeriodRecord
from hydromj.rig import RigDescription
from hydromj.runner import Episode
from hydromj.simulator import RigSimulator, SimulationDiverged


@dataclasses.dataclass(frozen=True)
class Prediction:
    """What B candidates read at the recording's times, up to the replay's end.

    Attributes:
      position: ``(B, n, N)`` rod-end positions [m] at the recording's sample times.
      load_cell: ``(B, n, N)`` load cells as read (filtered) [N].
      pressure: ``(B, m, 2 C)`` cap, rod pressure of each cylinder [Pa] at the recorded pressure times.
      diverged: ``(B,)`` candidates whose simulation stopped (their rows are meaningless).
    """

    position: np.ndarray
    load_cell: np.ndarray
    pressure: np.ndarray
    diverged: np.ndarray

    def signal(self, name: str) -> np.ndarray:
        """``(B, samples, channels)`` of ``position``, ``load_cell`` or ``pressure``."""
        return getattr(self, name)


class _Collect:
    """An observer keeping only what the comparison reads: the load cells and positions at the sampled physics
    steps, the chamber pressures at the ends of the sampled periods, written into ``(B, samples, channels)``
    arrays as the run goes (memory: the samples compared, not every step of the run).

    Args:
      steps: ``(n,)`` the physics steps sampled, non-decreasing.
      periods: ``(m,)`` the periods whose end pressures are compared, non-decreasing.
      n_sub: physics steps a period.
      n_periods: periods run.
      shape: ``(B, N, 2 C)`` rigs, rams, pressure channels.
    """

    def __init__(
        self, steps: np.ndarray, periods: np.ndarray, n_sub: int, n_periods: int, shape: tuple[int, int, int]
    ) -> None:
        n_rigs, n_rams, channels = shape
        self.steps, self.periods, self.n_sub = steps, periods, n_sub
        self.step_bounds = np.searchsorted(steps, np.arange(n_periods + 1) * n_sub)
        self.period_bounds = np.searchsorted(periods, np.arange(n_periods + 1))
        self.force = np.empty((n_rigs, steps.size, n_rams))
        self.position = np.empty((n_rigs, steps.size, n_rams))
        self.pressure = np.empty((n_rigs, periods.size, channels))
        self.period = 0

    def on_period(self, record: PeriodRecord) -> None:
        j = self.period
        lo, hi = self.step_bounds[j], self.step_bounds[j + 1]
        if hi > lo:
            local = self.steps[lo:hi] - j * self.n_sub
            self.force[:, lo:hi] = record.force[local].transpose(1, 0, 2)
            self.position[:, lo:hi] = record.position[local].transpose(1, 0, 2)
        lo, hi = self.period_bounds[j], self.period_bounds[j + 1]
        if hi > lo:
            assert record.pressures is not None  # a ram rig's run loop always reports them
            self.pressure[:, lo:hi] = record.pressures.reshape(record.pressures.shape[0], 1, -1)
        self.period += 1


class RecordedPlan:
    """The recorded references as a plan: times ``(n,)`` [s] -> ``(n, N)`` [m], a cubic spline through the samples.

    Planned references are smooth; between samples a straight line would be off
    by A (omega h)^2 / 8 (35 um for 8 mm at 6 Hz sampled at 200 Hz, as much as the
    effects a fit looks for), the spline by ~A (omega h)^4 / 384.
    """

    def __init__(self, recording: Recording) -> None:
        from scipy.interpolate import CubicSpline  # start-up: scipy only when a recording is replayed

        self._spline = CubicSpline(recording.t, recording.reference, axis=0)
        self._end = recording.duration_s

    def __call__(self, times: np.ndarray) -> np.ndarray:
        return self._spline(np.clip(np.asarray(times, dtype=np.float64), 0.0, self._end))


class Replay:
    """Replays ``recording`` on candidate machines of ``rig`` under the run config ``cfg``.

    Args:
      cfg: the rig's run config (its sensors, encoders, ``sim.dt`` and control rate).
      rig: the rig, built with the machine :meth:`~hydromj.identify.parameters.ConfigCandidates.for_the_model` gives.
      recording: what to replay and compare with.
    """

    def __init__(self, cfg: DictConfig, rig: RigDescription, recording: Recording) -> None:
        self.dt = float(cfg.sim.dt)
        self.rate_hz = float(cfg.learn.rate_hz)
        self.period_s = 1.0 / self.rate_hz
        n_sub = int(round(self.period_s / self.dt))
        self.n_periods = int(np.ceil((recording.duration_s + self.dt) / (n_sub * self.dt)))
        replay = OmegaConf.to_container(cfg, resolve=True)
        assert isinstance(replay, dict)
        replay["learn"]["enabled"] = False
        replay["task"]["baseline_s"] = self.n_periods * n_sub * self.dt
        replay["sensors"]["load_cell_noise"] = 0.0  # the prediction is the noiseless reading
        replay["record"]["mcap"] = False
        self.cfg = OmegaConf.create(replay)
        self.rig = rig
        self.recording = recording
        self.n_sub = n_sub
        self.plan = RecordedPlan(recording)
        # Where each recorded sample falls in the replay: a physics step, or a period's end.
        self.sample_step = np.rint(recording.t / self.dt).astype(np.int64)
        self.pressure_period, self.pressure_used = pressure_periods(recording.pressure_t, self.dt, n_sub)
        starts = np.arange(self.n_periods) * n_sub * self.dt
        latest = np.clip(np.searchsorted(recording.t, starts + 0.5 * self.dt, side="right") - 1, 0, None)
        self.corrections = recording.correction[latest]  # (periods, N): held over each period
        self._episodes: dict[int, Episode] = {}

    def periods_until(self, t_s: float) -> int:
        """Control periods that cover the recording up to ``t_s`` [s]."""
        return min(self.n_periods, int(np.ceil((t_s + self.dt) / (self.n_sub * self.dt))))

    def _episode(self, n: int) -> tuple[Episode, RigSimulator]:
        if n not in self._episodes:
            self._episodes[n] = Episode(self.cfg, n_rigs=n, rig=self.rig, trace_rigs=(), plan=self.plan)
        episode = self._episodes[n]
        assert isinstance(episode.sim, RigSimulator)  # one shard: its cylinders take per-rig parameters
        return episode, episode.sim

    def predict(self, candidates: Sequence[Candidate], until_s: float | None = None) -> Prediction:
        """Replay the recording (up to ``until_s``, default its end) on every candidate at once.

        A candidate whose simulation diverges is marked in ``diverged`` and replaced
        by the first non-diverged one for a rerun of the others.
        """
        candidates = list(candidates)
        diverged = np.zeros(len(candidates), dtype=bool)
        periods = self.n_periods if until_s is None else self.periods_until(until_s)
        while True:
            stand_in = candidates[int(np.argmin(diverged))]
            batch = [stand_in if d else c for c, d in zip(candidates, diverged)]
            try:
                return self._run(batch, periods, diverged)
            except SimulationDiverged as exc:
                if exc.rig is None or diverged[exc.rig] or diverged.all():
                    raise
                diverged[exc.rig] = True
                if diverged.all():
                    raise

    def _run(self, batch: list[Candidate], periods: int, diverged: np.ndarray) -> Prediction:
        episode, sim = self._episode(len(batch))
        sim.hydraulics.use_parameters([c.cylinders for c in batch])
        poles = [c.load_cell_pole for c in batch]
        if poles[0] is not None:
            episode.use_load_cell_filters(np.array(poles, dtype=np.float64))
        episode.reset()
        steps = periods * self.n_sub
        used = self.pressure_used & (self.pressure_period < periods) & (self.pressure_period >= 0)
        channels = 2 * self.recording.pressure.shape[1]
        collect = _Collect(
            self.sample_step[self.sample_step < steps],
            self.pressure_period[used],
            self.n_sub,
            periods,
            (len(batch), self.recording.n_rams, channels),
        )
        episode.watchers = [collect]
        for j in range(periods):
            episode.advance(np.broadcast_to(self.corrections[j], (len(batch), self.recording.n_rams)))
        return Prediction(
            position=collect.position, load_cell=collect.force, pressure=collect.pressure, diverged=diverged.copy()
        )

    def observed(self, until_s: float | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Each signal's recorded ``(times, values (samples, channels))`` that :meth:`predict` covers."""
        periods = self.n_periods if until_s is None else self.periods_until(until_s)
        steps = periods * self.n_sub
        out = {}
        keep = self.sample_step < steps
        for name in ("position", "load_cell"):
            t, values = self.recording.signal(name)
            out[name] = (t[keep], values[keep])
        t, values = self.recording.signal("pressure")
        used = self.pressure_used & (self.pressure_period < periods) & (self.pressure_period >= 0)
        out["pressure"] = (t[used], values[used])
        return out
