"""The communication channel between rams (paper Sec. 4.3 and 5.1's UDP link), for N rams.

A message carries only the sender's actuator position error e^_j = x_j^d + dx_j - x_j
[mm], along world x. Messages are sent every ``period`` learning instants, from
every ram to every ram it is linked to (``topology``: ``all``, or
``neighbours``: the rams on either side along the object); each can be lost
with probability ``drop_prob``, in which case the receiver keeps the last
message it got from that sender. Each ram computes its penalty locally from its
own state and the messages it holds (:func:`hydromj.agents.reward.penalty_n`).
"""

from __future__ import annotations

import numpy as np

from hydromj.agents.reward import penalty_n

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

    Attributes:
      received: ``(B, N, N)`` ``[b, i, j]`` ram i's last copy of ram j's error [mm] (0 before any).
      has_message: ``(B, N, N)`` whether ram i has ever heard from ram j.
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
    ) -> None:
        self.n_trials = n_trials
        self.n_rams = n_rams
        self.period_instants = period_instants
        self.drop_prob = drop_prob
        self.gamma = gamma
        self.cap = cap
        self.links = links(n_rams, topology)
        self.received = np.zeros((n_trials, n_rams, n_rams))
        self.has_message = np.zeros((n_trials, n_rams, n_rams), dtype=bool)
        self.sent = 0
        self.delivered = 0
        # Every ordered pair (receiver i, sender j != i), receiver first: the order of the loss draws.
        off = ~np.eye(n_rams, dtype=bool)
        self._pairs = np.nonzero(off)
        self._rngs = [np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b, 1))) for b in range(n_trials)]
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

    def exchange(self, instant: int, actuator_errors_mm: np.ndarray) -> None:
        """Send every ram's error over its links if ``instant`` is a sending instant.

        Args:
          instant: learning-instant counter since learning started.
          actuator_errors_mm: ``(B, N)`` e^_i of each ram [mm].
        """
        if instant % self.period_instants:
            return
        ok = self._delivered_mask()
        incoming = np.broadcast_to(actuator_errors_mm[:, None, :], ok.shape)  # [b, i, j] = e^_j
        self.received = np.where(ok, incoming, self.received)
        self.has_message |= ok
        self.sent += int(self.links.sum()) * self.n_trials
        self.delivered += int(ok.sum())

    def penalties(self, actuator_errors_mm: np.ndarray, corrections_mm: np.ndarray) -> np.ndarray:
        """``(B, N)`` penalties p_i, each from local data only (Eqs. 16-17 generalised).

        A ram that has never received a message takes no penalty.
        """
        return penalty_n(actuator_errors_mm, self.received, self.has_message, corrections_mm,
                         gamma=self.gamma, cap=self.cap)

    def from_others(self) -> np.ndarray:
        """``(B, N, N - 1)``: each ram's last copy of every other ram's error [mm], senders in order."""
        keep = ~np.eye(self.n_rams, dtype=bool)
        return self.received[:, keep].reshape(self.n_trials, self.n_rams, self.n_rams - 1)
