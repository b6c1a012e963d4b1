"""Safety rules against runaway learning (``learn.safety``).

A runaway: one ram's correction drifts the wrong way until |F| >= F_max, where
r = 0 and no gradient is left (docs/modelling.md). Rules, each local to one ram
(it sees only its own force reading):

* ``none``: the faithful algorithm; runaways happen and are counted.
* ``reinit``: the paper's practical rule (Sec. 5.2.2): re-initialise the ram's
  networks with fresh random weights when |F| > F_max.
* ``rollback``: every ``save_window_s`` of learning, keep the weights as "good"
  if |F| stayed below the P-only peak of this ram's load cell in this trial's
  baseline over that window;
  restore the last good weights when |F| reaches ``trigger_fraction`` * F_max.
  The initial weights are the first good ones.
"""

from __future__ import annotations

import numpy as np

from hydromj.agents.base import Recoverable

SAFETY_RULES = ("none", "reinit", "rollback")


class SafetyRule:
    """Watches each ram's force and intervenes on its networks.

    Args:
      kind: one of :data:`SAFETY_RULES`.
      team: the agent it guards (anything :class:`~hydromj.agents.base.Recoverable`: snapshot, restore, re-draw).
      max_force: F_max [N], one for all rams or ``(N,)`` one per ram.
      save_threshold: ``(B, N)`` (or ``(B,)``: the same for every ram) |F| [N]
        a window must stay below to be kept (rollback; the P-only peak of each
        ram's load cell in its trial's baseline).
      window_instants: learning instants per save window (rollback).
      trigger_fraction: restore at this fraction of F_max (rollback).
    """

    def __init__(
        self,
        kind: str,
        team: Recoverable,
        *,
        max_force: float | np.ndarray,
        save_threshold: np.ndarray,
        window_instants: int,
        trigger_fraction: float,
    ) -> None:
        if kind not in SAFETY_RULES:
            raise ValueError(f"learn.safety={kind!r}: allowed: {', '.join(SAFETY_RULES)}")
        self.kind = kind
        self.team = team
        self.max_force = np.asarray(max_force, dtype=np.float64)
        threshold = np.asarray(save_threshold, dtype=np.float64)
        self.save_threshold = threshold[:, None] if threshold.ndim == 1 else threshold
        self.window_instants = window_instants
        self.trigger_force = trigger_fraction * self.max_force
        shape = (team.n_trials, team.n_rams)
        self.interventions = np.zeros(shape, dtype=np.int64)
        self._window_max = np.zeros(shape)
        self._window_count = 0
        self._good = team.snapshot() if kind == "rollback" else None

    def triggered(self, measured_force: np.ndarray) -> np.ndarray:
        """``(B, N)``: rams that must intervene now, given their readings [N]."""
        f = np.abs(measured_force)
        if self.kind == "reinit":
            return f > self.max_force
        if self.kind == "rollback":
            return f >= self.trigger_force
        return np.zeros(f.shape, dtype=bool)

    def intervene(self, mask: np.ndarray) -> None:
        """Reset the networks of the rams in ``mask`` and count it."""
        if not mask.any():
            return
        self.interventions += mask
        if self.kind == "reinit":
            self.team.reinitialize(mask)
        elif self.kind == "rollback":
            self.team.restore(self._good, mask)
            self._window_max[mask] = 0.0

    def after_update(self, measured_force: np.ndarray) -> None:
        """Track the save window after a learning update (rollback only)."""
        if self.kind != "rollback":
            return
        np.maximum(self._window_max, np.abs(measured_force), out=self._window_max)
        self._window_count += 1
        if self._window_count >= self.window_instants:
            good = self._window_max < self.save_threshold
            self.team.keep_snapshot(self._good, good)
            self._window_max[:] = 0.0
            self._window_count = 0
