"""The communication channel between rams (paper Sec. 4.3 and 5.1's UDP link), for N rams.

A message carries only the sender's actuator position error e^_j = x_j^d + dx_j - x_j
[mm], along world x. Messages are sent every ``period`` learning instants, from
every ram to every ram it is linked to (``topology``: ``all``, or
``neighbours``: the rams on either side along the object); each can be lost
with probability ``drop_prob``, in which case the receiver keeps the last
message it got from that sender. Every message carries its sequence number
(the sending instant, on the clocks synchronised at the start): a receiver keeps
the newest it has, so a late message never overwrites a newer one, and it
ignores a sender whose newest message is older than ``timeout_instants`` (a
silent neighbour leaves it on its own learning, not on stale data). Faults
(``hydromj.faults.CommFaults``) can block or delay messages. Each ram computes
its penalty locally from its own state and the messages it holds
(:func:`hydromj.agents.reward.penalty_n`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hydromj.agents.reward import penalty_n

if TYPE_CHECKING:
    from hydromj.faults import CommFaults

TOPOLOGIES = ("all", "neighbours")
"""Who hears whom."""

_DROP_BLOCK = 1024


def links(n_rams: int, topology: str) -> np.ndarray:
    """``(N, N)`` bool: ``[i, j]`` if ram i hears ram j (never itself)."""
    if topology not in TOPOLOGIES:
        raise ValueError(f"comm.topology={topology!r}: allowed: {', '.join(TOPOLOGIES)}")
    i, j = np.meshgrid(np.arange(n_rams), np.arange(n_rams), indexing="ij")
    if topology == "all":
        return i != j
    return np.abs(i - j) == 1


class CommChannel:
    """Periodic, lossy exchange of actuator errors between the N rams of B trials.

    Args:
      n_trials: B.
      n_rams: N.
      period_instants: send every this many learning instants (>= 1).
      drop_prob: probability that a message is lost, in [0, 1).
      seed: root seed; trial b's losses come from ``SeedSequence((seed, b, 1))``.
      trial_offset: global index of the first trial.
      gamma: penalty scale [1/mm] (Sec. 4.3: 0.025).
      cap: penalty cap (Eqs. 14-15: 0.5).
      topology: one of :data:`TOPOLOGIES`.
      timeout_instants: a held message older than this many learning instants is ignored (None: never).
      faults: scheduled message faults (``hydromj.faults.CommFaults``), or None.

    Attributes:
      received: ``(B, N, N)`` ``[b, i, j]`` ram i's last copy of ram j's error [mm] (0 before any).
      received_seq: ``(B, N, N)`` the sequence number (sending instant) of that copy (-1: none).
      has_message: ``(B, N, N)`` whether ram i has ever heard from ram j.
      timeouts: ``(B,)`` learning instants at which some ram ignored a timed-out sender.
    """

    def __init__(
        self,
        n_trials: int,
        n_rams: int = 2,
        *,
        period_instants: int,
        drop_prob: float,
        seed: int,
        trial_offset: int = 0,
        gamma: float,
        cap: float,
        topology: str = "all",
        timeout_instants: int | None = None,
        faults: CommFaults | None = None,
    ) -> None:
        self.n_trials = n_trials
        self.n_rams = n_rams
        self.period_instants = period_instants
        self.drop_prob = drop_prob
        self.gamma = gamma
        self.cap = cap
        self.links = links(n_rams, topology)
        self.received = np.zeros((n_trials, n_rams, n_rams))
        self.received_seq = np.full((n_trials, n_rams, n_rams), -1, dtype=np.int64)
        self.has_message = np.zeros((n_trials, n_rams, n_rams), dtype=bool)
        self.timeout_instants = timeout_instants
        self.timeouts = np.zeros(n_trials, dtype=np.int64)
        self.faults = faults if faults else None
        self._in_flight: list[tuple[np.ndarray, int, np.ndarray, np.ndarray]] = []  # (arrival, seq, values, mask)
        self._now = 0
        self.sent = 0
        self.delivered = 0
        # Every ordered pair (receiver i, sender j != i), receiver first: the order of the loss draws.
        off = ~np.eye(n_rams, dtype=bool)
        self._pairs = np.nonzero(off)
        self._rngs = [
            np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b, 1))) for b in range(n_trials)
        ]
        self._draws = np.empty((n_trials, 0, off.sum()))
        self._pos = 0

    def _delivered_mask(self) -> np.ndarray:
        """``(B, N, N)``: which messages of this sending instant arrive."""
        ok = np.zeros((self.n_trials, self.n_rams, self.n_rams), dtype=bool)
        if self.drop_prob <= 0.0:
            ok[:, self._pairs[0], self._pairs[1]] = True
        else:
            if self._pos >= self._draws.shape[1]:
                self._draws = np.stack([rng.random((_DROP_BLOCK, len(self._pairs[0]))) for rng in self._rngs])
                self._pos = 0
            ok[:, self._pairs[0], self._pairs[1]] = self._draws[:, self._pos] >= self.drop_prob
            self._pos += 1
        return ok & self.links

    def exchange(self, instant: int, actuator_errors_mm: np.ndarray, time_s: float = 0.0) -> None:
        """Deliver the messages due by ``instant``, then send every ram's error if it is a sending instant.

        Args:
          instant: learning-instant counter since learning started (the sequence number).
          actuator_errors_mm: ``(B, N)`` e^_i of each ram [mm].
          time_s: the run's time at this instant [s] (for scheduled faults).
        """
        self._now = instant
        if self._in_flight:
            self._arrive(instant)
        if instant % self.period_instants:
            return
        ok = self._delivered_mask()
        self.sent += int(self.links.sum()) * self.n_trials
        incoming = np.broadcast_to(actuator_errors_mm[:, None, :], ok.shape)  # [b, i, j] = e^_j
        if self.faults is None:
            self._accept(ok, instant, incoming)
            return
        blocked, delay = self.faults.at(time_s)
        ok &= ~blocked
        late = ok & (delay > 0)
        self._accept(ok & ~late, instant, incoming)
        if late.any():
            self._in_flight.append((instant + delay, instant, incoming.copy(), late))

    def _accept(self, arriving: np.ndarray, seq: int, values: np.ndarray) -> None:
        """Keep the arriving messages that are newer than the copies held (sequence numbers)."""
        newer = arriving & (seq > self.received_seq)
        self.received = np.where(newer, values, self.received)
        self.received_seq = np.where(newer, seq, self.received_seq)
        self.has_message |= newer
        self.delivered += int(arriving.sum())

    def _arrive(self, instant: int) -> None:
        still = []
        for arrival, seq, values, mask in self._in_flight:
            due = mask & (arrival <= instant)
            if due.any():
                self._accept(due, seq, values)
            mask = mask & ~due
            if mask.any():
                still.append((arrival, seq, values, mask))
        self._in_flight = still

    def heard(self) -> np.ndarray:
        """``(B, N, N)``: the senders each ram takes into account now (held, and not timed out)."""
        if self.timeout_instants is None:
            return self.has_message
        return self.has_message & (self._now - self.received_seq <= self.timeout_instants)

    def penalties(self, actuator_errors_mm: np.ndarray, corrections_mm: np.ndarray) -> np.ndarray:
        """``(B, N)`` penalties p_i, each from local data only (Eqs. 16-17 generalised).

        A ram takes no penalty from a sender it has not heard from, or whose
        newest message has timed out (counted in :attr:`timeouts`).
        """
        heard = self.heard()
        if heard is not self.has_message:
            self.timeouts += (self.has_message & ~heard).any(axis=(1, 2))
        return penalty_n(actuator_errors_mm, self.received, heard, corrections_mm, gamma=self.gamma, cap=self.cap)

    def from_others(self) -> np.ndarray:
        """``(B, N, N - 1)``: each ram's last copy of every other ram's error [mm], senders in order."""
        keep = ~np.eye(self.n_rams, dtype=bool)
        return self.received[:, keep].reshape(self.n_trials, self.n_rams, self.n_rams - 1)
