"""Faults of a real rig, as configuration (``faults.<kind>.*``), scheduled and injected into a run.

Each kind below is off by default; ``faults.<kind>.enabled=true`` schedules it
from ``start_s`` for ``duration_s`` on ram ``ram`` (1-based) of the trials
``rigs`` (global trial indices; null: every trial). Windows act on whole
control periods: a period is faulty when its start lies in
``[start_s, start_s + duration_s)``; load-cell faults act on every physics
sample in the window. Who injects what:

=====================  ==========================================================  ==========================
kind                   what happens                                                injected by
=====================  ==========================================================  ==========================
cell_dropout           the ram's computer reads 0 N                                :class:`SensorFaults`
cell_stuck             the reading freezes at its last value (or ``value_N``)      :class:`SensorFaults`
cell_spikes            spikes of +/- ``amplitude_N`` at ``rate_hz`` on average     :class:`SensorFaults`
cell_noise_burst       white noise of ``std_N`` on every sample                    :class:`SensorFaults`
cell_drift             an offset growing at ``rate_N_per_s``                       :class:`SensorFaults`
encoder_glitch         the reading jumps by ``value_m``, then comes back           :class:`SensorFaults`
encoder_count_loss     ``value_m`` of counts lost over the window, never regained  :class:`SensorFaults`
comm_loss              every message of the rig is lost                            :class:`CommFaults`
comm_delay             each message arrives ``delay_s`` + U[0, ``jitter_s``] late  :class:`CommFaults`
comm_reorder           each message is held U[0, ``spread_s``]: out of order       :class:`CommFaults`
comm_silent            the ram sends nothing                                       :class:`CommFaults`
valve_stuck            the ram's spool stays where it is                           :class:`ValveFaults`
valve_blockage         the valve's flow gain drops to ``flow_fraction``            :class:`ValveFaults`
valve_null_shift       the spool's null moves by ``command_V`` of command          :class:`ValveFaults`
supply_dip             the supply pressure drops to ``pressure_fraction``          :class:`ValveFaults`
end_stop               the ram's servo is driven past its stroke end (``end``)     :class:`ValveFaults`
weights_nonfinite      the ram's learner weights turn NaN at ``start_s``           :class:`LearnerFaults`
=====================  ==========================================================  ==========================

Sensor faults sit between the conditioning chain and the ram's computer: the
learner, its safety rule and its messages see them; the metrics, the runaway
test and the physics see the true force. Random faults (spikes, noise, jitter)
draw from their own per-trial streams, so trials are independent of their
batch and of each other's faults. For the arm rig, ``ram`` indexes the
cylinders (1..6, arm 1's boom first) for valve, supply, end-stop and encoder
faults, and the arms (1, 2) for the rest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from hydromj.errors import ConfigError
from hydromj.faults.settings import (  # the kinds' settings, re-exported: hydromj.faults is where they are named
    CELL_KINDS,
    COMM_KINDS,
    CYLINDER_KINDS,
    ENCODER_KINDS,
    END_STOP_MARGIN_M,
    FAULT_KINDS,
    VALVE_KINDS,
    CellDrift,
    CellNoiseBurst,
    CellSpikes,
    CellStuck,
    CommDelay,
    CommReorder,
    CommSilent,
    EncoderCountLoss,
    EncoderGlitch,
    EndStop,
    FaultEvent,
    FaultsConfig,
    FaultWindow,
    SupplyDip,
    ValveBlockage,
    ValveNullShift,
    ValveStuck,
)


@dataclass(frozen=True)
class Fault:
    """One scheduled fault.

    Attributes:
      kind: one of :data:`FAULT_KINDS`.
      start_s, end_s: its window [s) (``end_s == start_s`` for ``weights_nonfinite``).
      ram: 0-based ram (or cylinder, see :data:`CYLINDER_KINDS`).
      rigs: global trial indices it hits (None: all).
      settings: the kind's own settings (``value_m``, ``rate_hz`` ...).
    """

    kind: str
    start_s: float
    end_s: float
    ram: int
    rigs: tuple[int, ...] | None
    settings: dict[str, Any]

    @overload
    def active(self, t: np.ndarray) -> np.ndarray: ...
    @overload
    def active(self, t: float) -> bool: ...
    def active(self, t: np.ndarray | float) -> np.ndarray | bool:
        """Whether the fault acts at time(s) ``t`` [s]."""
        return (t >= self.start_s) & (t < self.end_s)

    def hits(self, n_trials: int, trial_offset: int = 0) -> np.ndarray:
        """``(B,)`` bool: which trials of a batch starting at global trial ``trial_offset`` it hits."""
        if self.rigs is None:
            return np.ones(n_trials, dtype=bool)
        return np.isin(np.arange(trial_offset, trial_offset + n_trials), self.rigs)

    def event(self) -> dict[str, Any]:
        """The ``metrics.json`` / MCAP record of this fault."""
        return {
            "kind": self.kind,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "ram": self.ram + 1,
            "rigs": "all" if self.rigs is None else list(self.rigs),
            **self.settings,
        }


def schedule(cfg) -> list[Fault]:
    """The enabled faults of a run config (``faults.*``), in :data:`FAULT_KINDS` order."""
    out = []
    for kind in FAULT_KINDS:
        node = cfg.faults[kind]
        if not node.enabled:
            continue
        settings = {k: _plain(node[k]) for k in node if k not in ("enabled", "start_s", "duration_s", "ram", "rigs")}
        duration = float(node.duration_s) if "duration_s" in node else 0.0
        rigs = None if node.rigs is None else tuple(int(r) for r in node.rigs)
        out.append(Fault(kind, float(node.start_s), float(node.start_s) + duration, int(node.ram) - 1, rigs, settings))
    return out


def _plain(value: Any) -> Any:
    return value if isinstance(value, (str, type(None))) else float(value)


def check(
    cfg,
    *,
    n_agents: int,
    n_cylinders: int,
    duration_s: float,
    learning_agent: bool,
    learning_agents: Sequence[str],
    null_margin_V: float = math.inf,
) -> None:
    """Raise :class:`~hydromj.errors.ConfigError` (one line naming the key) for a fault that cannot be scheduled.

    ``learning_agent``: the run's agent learns online (it has weights to corrupt); ``learning_agents``: the
    agents that do, named in the message when it does not.

    ``null_margin_V``: how far the valves' null may shift before it reaches their amplifier's limit
    (the least ``max_command - |null_bias|`` of the cylinders) [V].
    """
    for kind in FAULT_KINDS:
        node = cfg.faults[kind]
        if not node.enabled:
            continue
        key = f"faults.{kind}"
        n = n_cylinders if kind in CYLINDER_KINDS else n_agents
        if not 1 <= int(node.ram) <= n:
            raise ConfigError(f"{key}.ram={node.ram}: must be in [1, {n}]")
        if not (math.isfinite(node.start_s) and 0 <= node.start_s < duration_s):
            raise ConfigError(f"{key}.start_s={node.start_s}: must be in [0, {duration_s:g}) s (the run's length)")
        if "duration_s" in node and not (math.isfinite(node.duration_s) and node.duration_s > 0):
            raise ConfigError(f"{key}.duration_s={node.duration_s}: must be a number > 0 [s]")
        if node.rigs is not None and (not node.rigs or any(int(r) < 0 for r in node.rigs)):
            raise ConfigError(f"{key}.rigs={list(node.rigs)}: give trial indices >= 0 (or null: every trial)")
        for name in node:
            value = node[name]
            if name in ("enabled", "start_s", "duration_s", "ram", "rigs") or value is None or isinstance(value, str):
                continue
            if not math.isfinite(value):
                raise ConfigError(f"{key}.{name}={value}: must be a finite number")
        positive = {
            "cell_spikes": ("amplitude_N", "rate_hz"),
            "cell_noise_burst": ("std_N",),
            "comm_reorder": ("spread_s",),
        }.get(kind, ())
        for name in positive:
            if not node[name] > 0:
                raise ConfigError(f"{key}.{name}={node[name]}: must be a number > 0")
        if kind == "comm_delay" and (node.delay_s < 0 or node.jitter_s < 0 or node.delay_s + node.jitter_s <= 0):
            raise ConfigError(
                f"{key}.delay_s={node.delay_s}, {key}.jitter_s={node.jitter_s}: both >= 0, not both 0 [s]"
            )
        for name in ("flow_fraction", "pressure_fraction"):
            if name in node and not 0 < node[name] <= 1:
                raise ConfigError(f"{key}.{name}={node[name]}: must be in (0, 1]")
        if kind == "valve_null_shift" and not abs(node.command_V) < null_margin_V:
            raise ConfigError(
                f"{key}.command_V={node.command_V}: must be within +/-{null_margin_V:g} V (the valves' "
                f"max_command less their null_bias)"
            )
        if kind == "end_stop" and node.end not in ("extend", "retract"):
            raise ConfigError(f"{key}.end={node.end}: allowed: extend, retract")
        if kind in COMM_KINDS and not cfg.comm.enabled:
            raise ConfigError(f"{key}.enabled=true: needs comm=true (there are no messages to disturb)")
        if kind == "weights_nonfinite" and not learning_agent:
            raise ConfigError(
                f"{key}.enabled=true: agent={cfg.agent} has no weights to corrupt; "
                f"allowed with agent={', '.join(learning_agents)} and learn=true"
            )


def events(cfg) -> list[dict[str, Any]]:
    """The scheduled faults of a run as ``metrics.json`` events."""
    return [f.event() for f in schedule(cfg)]


def trace_events(cfg, trial: int = 0) -> list[dict[str, Any]]:
    """The events that hit global trial ``trial`` (for its figure)."""
    return [f.event() for f in schedule(cfg) if f.hits(1, trial)[0]]


# ----------------------------------------------------------------- injection
class SensorFaults:
    """Load-cell and encoder faults of B trials (used by :class:`hydromj.runner.Episode`).

    Args:
      faults: the run's schedule (others are ignored).
      n_trials: B.
      trial_offset: global index of the first trial.
      seed: root seed (spike and noise streams ``SeedSequence((seed, trial, 5, k))``).
      dt: physics step [s].
    """

    def __init__(self, faults: list[Fault], n_trials: int, *, trial_offset: int, seed: int, dt: float) -> None:
        self.cell = [f for f in faults if f.kind in CELL_KINDS]
        self.encoder = [f for f in faults if f.kind in ENCODER_KINDS]
        self.dt = dt
        self._hits = {id(f): f.hits(n_trials, trial_offset) for f in self.cell + self.encoder}
        self._rngs = {
            id(f): [
                np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b, 5, k))) for b in range(n_trials)
            ]
            for k, f in enumerate(self.cell)
            if f.kind in ("cell_spikes", "cell_noise_burst")
        }
        self._held: dict[int, np.ndarray] = {}
        self._last: np.ndarray | None = None

    def reset(self) -> None:
        """Forget held readings (a new episode); the random streams go on."""
        self._held.clear()
        self._last = None

    def __bool__(self) -> bool:
        return bool(self.cell or self.encoder)

    def load_cells(self, times: np.ndarray, reading: np.ndarray) -> np.ndarray:
        """What the rams' computers read: ``reading`` ``(n, B, N)`` [N] with the active cell faults applied."""
        if not self.cell:
            return reading
        out = reading.copy()
        for f in self.cell:
            active = f.active(times)
            if not active.any():
                continue
            rows = np.flatnonzero(active)
            hit = self._hits[id(f)]
            r = f.ram
            # numpy's stub for ix_ wants one array type on every axis; a list on the last one works at run time
            cells = np.ix_(rows, np.flatnonzero(hit), [r])  # type: ignore[list-item]
            if f.kind == "cell_dropout":
                out[cells] = 0.0
            elif f.kind == "cell_stuck":
                if id(f) not in self._held:
                    before = (
                        out[rows[0] - 1, :, r]
                        if rows[0] > 0
                        else (self._last[:, r] if self._last is not None else out[0, :, r])
                    )
                    self._held[id(f)] = (
                        before.copy()
                        if f.settings["value_N"] is None
                        else np.full(out.shape[1], float(f.settings["value_N"]))
                    )
                out[cells] = self._held[id(f)][hit][None, :, None]
            elif f.kind == "cell_drift":
                offset = f.settings["rate_N_per_s"] * (times[rows] - f.start_s)
                out[cells] += offset[:, None, None]
            else:
                draws = np.stack(
                    [
                        rng.random(len(rows)) if f.kind == "cell_spikes" else rng.standard_normal(len(rows))
                        for rng in self._rngs[id(f)]
                    ],
                    axis=1,
                )  # (rows, B): every trial draws
                if f.kind == "cell_spikes":
                    p = f.settings["rate_hz"] * self.dt
                    sign = np.where(draws < 0.5 * p, -1.0, 1.0)
                    add = np.where(draws < p, sign * f.settings["amplitude_N"], 0.0)
                else:
                    add = f.settings["std_N"] * draws
                out[rows, :, r] += np.where(hit[None, :], add, 0.0)
        self._last = out[-1].copy()
        return out

    def encoder_offset(self, t: float, n_trials: int, n_cylinders: int) -> np.ndarray | None:
        """``(B, C)`` extra error [m] of the encoder readings over the period starting at ``t`` (None: none)."""
        if not self.encoder:
            return None
        offset = np.zeros((n_trials, n_cylinders))
        for f in self.encoder:
            hit = self._hits[id(f)]
            if f.kind == "encoder_glitch":
                value = f.settings["value_m"] if f.active(t) else 0.0
            else:  # counts lost so far, kept
                value = f.settings["value_m"] * min(max((t - f.start_s) / (f.end_s - f.start_s), 0.0), 1.0)
            offset[hit, f.ram] += value
        return offset


class ValveFaults:
    """Valve, supply and end-stop faults of B trials, applied to a simulator at each control period.

    Valve and supply faults change the cylinder's parameter rows for the
    window and put the rig's own values back after it (bit for bit); a stuck
    spool also stops the spool's motion where it is. An end-stop fault moves
    the servo reference of the cylinder past its stroke end.

    Args:
      faults: the run's schedule (others are ignored).
      n_trials: B.
      trial_offset: global index of the first trial.
    """

    def __init__(self, faults: list[Fault], n_trials: int, *, trial_offset: int) -> None:
        self.faults = [f for f in faults if f.kind in VALVE_KINDS]
        self._hits = {id(f): f.hits(n_trials, trial_offset) for f in self.faults}
        self._base: np.ndarray | None = None
        self._base_setting: np.ndarray | None = None
        self._was_active: dict[int, bool] = {}

    def __bool__(self) -> bool:
        return bool(self.faults)

    def reset(self, sim) -> None:
        """Remember the simulator's own parameters (call after its reset)."""
        if self.faults:
            self._base = sim.parameters().copy()
            self._base_setting = sim.supply_setting().copy()
            self._was_active.clear()

    def apply(self, sim, t: float) -> None:
        """Set the parameters of the period starting at ``t`` [s]."""
        if not self.faults:
            return
        from hydromj.hydraulics import servo  # start-up: the compiled valve model only when its indices are needed

        assert self._base is not None and self._base_setting is not None, "reset() first"
        prm = self._base.copy()
        setting = self._base_setting.copy()
        stopped = np.zeros(prm.shape[:2], dtype=bool)
        for f in self.faults:
            if f.kind == "end_stop":
                continue
            on = bool(f.active(t))
            hit, r = self._hits[id(f)], f.ram
            if on and f.kind == "valve_stuck":
                prm[hit, r, servo.WV] = 0.0
                stopped[hit, r] = not self._was_active.get(id(f), False)
            elif on and f.kind == "valve_blockage":
                prm[hit, r, servo.CV] *= f.settings["flow_fraction"]
            elif on and f.kind == "valve_null_shift":
                prm[hit, r, servo.U0] += f.settings["command_V"]
            elif on and f.kind == "supply_dip":
                prm[hit, :, servo.PS] *= f.settings["pressure_fraction"]
                setting[hit] *= f.settings["pressure_fraction"]
            self._was_active[id(f)] = on
        sim.set_parameters(prm, setting)
        if stopped.any():
            sim.stop_spools(stopped)

    def references(self, times: np.ndarray, stroke_ref: np.ndarray, strokes: np.ndarray) -> np.ndarray:
        """``stroke_ref`` ``(n, B, C)`` [m] with the end-stop faults' references (``strokes``: ``(C,)`` lengths)."""
        ends = [f for f in self.faults if f.kind == "end_stop" and f.active(times[0])]
        if not ends:
            return stroke_ref
        out = stroke_ref.copy()
        for f in ends:
            target = strokes[f.ram] + END_STOP_MARGIN_M if f.settings["end"] == "extend" else -END_STOP_MARGIN_M
            out[:, self._hits[id(f)], f.ram] = target
        return out


class CommFaults:
    """Loss, delay, reordering and silence of the messages of B trials (used by
    :class:`hydromj.agents.comm.CommChannel`).

    Args:
      faults: the run's schedule (others are ignored).
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial.
      seed: root seed (delay draws ``SeedSequence((seed, trial, 6, k))``).
      period_s: the learning period [s] (delays are whole learning instants, rounded).
    """

    def __init__(
        self, faults: list[Fault], n_trials: int, n_rams: int, *, trial_offset: int, seed: int, period_s: float
    ) -> None:
        self.faults = [f for f in faults if f.kind in COMM_KINDS]
        self.shape = (n_trials, n_rams, n_rams)
        self.period_s = period_s
        self._hits = {id(f): f.hits(n_trials, trial_offset) for f in self.faults}
        self._rngs = {
            id(f): [
                np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b, 6, k))) for b in range(n_trials)
            ]
            for k, f in enumerate(self.faults)
            if f.kind in ("comm_delay", "comm_reorder")
        }

    def __bool__(self) -> bool:
        return bool(self.faults)

    @property
    def delays(self) -> bool:
        """Whether any message may arrive late."""
        return any(f.kind in ("comm_delay", "comm_reorder") for f in self.faults)

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """For messages sent at ``t`` [s]: ``(blocked, delay)``, ``(B, N, N)`` bool and int instants, ``[b, i, j]``
        for j -> i.
        """
        blocked = np.zeros(self.shape, dtype=bool)
        delay = np.zeros(self.shape, dtype=np.int64)
        for f in self.faults:
            if not f.active(t):
                continue
            hit = self._hits[id(f)]
            if f.kind == "comm_loss":
                blocked[hit] = True
            elif f.kind == "comm_silent":
                blocked[hit, :, f.ram] = True
            else:
                low, spread = (
                    (f.settings["delay_s"], f.settings["jitter_s"])
                    if f.kind == "comm_delay"
                    else (0.0, f.settings["spread_s"])
                )
                draws = np.stack([rng.random(self.shape[1:]) for rng in self._rngs[id(f)]])  # every trial draws
                late = np.rint((low + spread * draws) / self.period_s).astype(np.int64)
                delay = np.where(hit[:, None, None], np.maximum(delay, late), delay)
        return blocked, delay


class LearnerFaults:
    """Non-finite learner weights, injected through the agent's own snapshot/restore
    (:class:`~hydromj.agents.base.Recoverable`).

    Args:
      faults: the run's schedule (others are ignored).
      n_trials: B.
      n_rams: N.
      trial_offset: global index of the first trial.
    """

    def __init__(self, faults: list[Fault], n_trials: int, n_rams: int, *, trial_offset: int) -> None:
        self.pending = [f for f in faults if f.kind == "weights_nonfinite"]
        self.shape = (n_trials, n_rams)
        self._hits = {id(f): f.hits(n_trials, trial_offset) for f in self.pending}

    def due(self, t: float) -> np.ndarray | None:
        """``(B, N)`` rams whose weights turn non-finite at the instant ``t`` [s] (each fault once), or None."""
        mask = None
        for f in [f for f in self.pending if t >= f.start_s]:
            mask = np.zeros(self.shape, dtype=bool) if mask is None else mask
            mask[self._hits[id(f)], f.ram] = True
            self.pending.remove(f)
        return mask

    @staticmethod
    def corrupt(agent, mask: np.ndarray) -> None:
        """Set every weight of the rams in ``mask`` to NaN (through ``snapshot``/``restore``)."""
        saved = agent.snapshot()
        for value in saved.values():
            value[mask] = float("nan")
        agent.restore(saved, mask)


__all__ = [
    "CELL_KINDS",
    "COMM_KINDS",
    "CYLINDER_KINDS",
    "CellDrift",
    "CellNoiseBurst",
    "CellSpikes",
    "CellStuck",
    "CommDelay",
    "CommFaults",
    "CommReorder",
    "CommSilent",
    "ENCODER_KINDS",
    "END_STOP_MARGIN_M",
    "EncoderCountLoss",
    "EncoderGlitch",
    "EndStop",
    "FAULT_KINDS",
    "Fault",
    "FaultEvent",
    "FaultWindow",
    "FaultsConfig",
    "LearnerFaults",
    "SensorFaults",
    "SupplyDip",
    "VALVE_KINDS",
    "ValveBlockage",
    "ValveFaults",
    "ValveNullShift",
    "ValveStuck",
    "check",
    "events",
    "schedule",
    "trace_events",
]
