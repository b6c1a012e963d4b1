"""What observers of the run loop see: one record per control period, and the trace of chosen rigs.

The run loop (:class:`hydromj.runner.Episode`) hands every :class:`Observer`
a :class:`PeriodRecord`; observers (metrics, traces, MCAP recordings, video)
never touch the physics. This module is the contract between them, so an
observer needs nothing of the loop itself.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from hydromj.protocol import Phase


@dataclasses.dataclass
class PeriodRecord:
    """What observers see of one control period (all rigs).

    Attributes:
      t: ``(n,)`` sample times [s].
      phase: the phase this period belongs to.
      force: ``(n, B, N)`` each ram's load cell as its computer reads it (sensor chain, then any load-cell fault) [N].
      springs: ``(n, B, S)`` the true force in each of the object's springs [N], tension positive.
      position: ``(n, B, N)`` absolute rod-end positions [m].
      reference: ``(n, N)`` planned absolute references [m] (without corrections).
      correction: ``(B, N)`` corrections [m] held over the period.
      agent: per-ram learner signals ``name -> (B, N)`` (empty without learning).
      qpos: ``(B, nq)`` each rig's joint positions at the end of the period.
      pressures: ``(B, C, 2)`` each cylinder's chamber pressures P1, P2 [Pa] at the period's last sample (the
        start of its last physics step: the fluid catches up with MuJoCo one step behind, docs/modelling.md).
      strokes: ``(B, C)`` each cylinder's stroke [m] at the period's last sample.
      supply_pressure: ``(B,)`` each rig's supply pressure [Pa] at the period's last sample.
    """

    t: np.ndarray
    phase: Phase
    force: np.ndarray
    springs: np.ndarray
    position: np.ndarray
    reference: np.ndarray
    correction: np.ndarray
    agent: dict[str, np.ndarray]
    qpos: np.ndarray
    pressures: np.ndarray | None = None
    strokes: np.ndarray | None = None
    supply_pressure: np.ndarray | None = None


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
        first = self.rigs[0] if self.rigs else 0
        # Consecutive rigs (the usual trial 0) are a slice: cheaper to copy out than a fancy index.
        self._index = (
            slice(first, first + len(self.rigs))
            if self.rigs == list(range(first, first + len(self.rigs)))
            else self.rigs
        )
        self._chunks: dict[str, list[np.ndarray]] = {}
        self._lengths: list[int] = []

    def on_period(self, record: PeriodRecord) -> None:
        """Append this period's samples (copies: the record's arrays hold every rig)."""
        assert record.pressures is not None  # the run loop's records carry them
        rigs = self._index
        rows = {
            "t": record.t,
            "force": record.force[:, rigs].copy(),
            "springs": record.springs[:, rigs].copy(),
            "position": record.position[:, rigs].copy(),
            "reference": record.reference,
            "correction": record.correction[None, rigs].copy(),  # one row per period
            "pressures": record.pressures[None, rigs].copy(),  # (1, R, C, 2), at the period's last sample
        }
        for key, value in rows.items():
            self._chunks.setdefault(key, []).append(value)
        self._lengths.append(record.t.shape[0])

    @staticmethod
    def bytes_per_sample(n_rams: int, n_springs: int, n_cylinders: int) -> int:
        """Memory one traced rig needs per physics step at its peak, in :meth:`arrays` [bytes] (float64)."""
        kept = 1 + 3 * n_rams + n_springs  # t, force, position, reference; springs
        return 8 * (2 * kept + 3 * n_rams + 2 * n_cylinders)  # concatenated copies; corrections, errors, pressures

    def arrays(self) -> dict[str, np.ndarray]:
        """Concatenated traces: ``t (T,)``, ``force``/``position``/... ``(T, R, N)``, ``springs (T, R, S)``,
        ``pressures (T, R, C, 2)`` (held over each period from its end)."""
        if not self._lengths:
            return {}
        out = {k: np.concatenate(v) for k, v in self._chunks.items()}
        out["correction"] = np.repeat(out["correction"], self._lengths, axis=0)
        out["pressures"] = np.repeat(out["pressures"], self._lengths, axis=0)
        n_traced = len(self.rigs)
        out["reference"] = np.repeat(out["reference"][:, None, :], n_traced, axis=1)
        out["tracking_error"] = out["reference"] - out["position"]
        return out
