"""The communication channel between rams (paper Sec. 4.3 and 5.1's UDP link).

A message carries only the sender's actuator position error e^_i [mm]. Messages
are sent every ``period`` learning instants; each can be lost with probability
``drop_prob``, in which case the receiver keeps the last message it got. Each ram
computes its penalty locally from its own state and the last message received.
"""

from __future__ import annotations

import numpy as np

from hydromj.agents.reward import penalty_from_actuator_errors

_DROP_BLOCK = 1024


class CommChannel:
    """Periodic, lossy exchange of actuator errors between the 2 rams of B trials.

    Args:
      n_trials: B.
      period_instants: send every this many learning instants (>= 1).
      drop_prob: probability that a message is lost, in [0, 1).
      seed: root seed; trial b's drops come from ``SeedSequence((seed, b, 1))``.
      trial_offset: global index of the first trial.
      gamma: penalty scale [1/mm] (Sec. 4.3: 0.025).
      cap: penalty cap (Eqs. 14-15: 0.5).
    """

    def __init__(
        self,
        n_trials: int,
        *,
        period_instants: int,
        drop_prob: float,
        seed: int,
        trial_offset: int = 0,
        gamma: float,
        cap: float,
    ) -> None:
        self.n_trials = n_trials
        self.period_instants = period_instants
        self.drop_prob = drop_prob
        self.gamma = gamma
        self.cap = cap
        self.received = np.zeros((n_trials, 2))  # ram i's last copy of the other's error [mm]
        self.has_message = np.zeros((n_trials, 2), dtype=bool)
        self.sent = 0
        self.delivered = 0
        self._rngs = [np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b, 1))) for b in range(n_trials)]
        self._draws = np.empty((n_trials, 0, 2))
        self._pos = 0

    def _delivered_mask(self) -> np.ndarray:
        if self.drop_prob <= 0.0:
            return np.ones((self.n_trials, 2), dtype=bool)
        if self._pos >= self._draws.shape[1]:
            self._draws = np.stack([rng.random((_DROP_BLOCK, 2)) for rng in self._rngs])
            self._pos = 0
        u = self._draws[:, self._pos]
        self._pos += 1
        return u >= self.drop_prob

    def exchange(self, instant: int, actuator_errors_mm: np.ndarray) -> None:
        """Send both rams' errors if ``instant`` is a sending instant.

        Args:
          instant: learning-instant counter since learning started.
          actuator_errors_mm: ``(B, 2)`` e^_i of each ram [mm].
        """
        if instant % self.period_instants:
            return
        ok = self._delivered_mask()  # ok[:, i]: the message to ram i arrived
        incoming = actuator_errors_mm[:, ::-1]
        self.received = np.where(ok, incoming, self.received)
        self.has_message |= ok
        self.sent += 2 * self.n_trials
        self.delivered += int(ok.sum())

    def penalties(self, actuator_errors_mm: np.ndarray, corrections_mm: np.ndarray) -> np.ndarray:
        """``(B, 2)`` penalties p_i (Eqs. 16-17), each from local data only.

        A ram that has never received a message takes no penalty.
        """
        out = np.empty_like(actuator_errors_mm)
        for ram in (0, 1):
            out[:, ram] = penalty_from_actuator_errors(
                actuator_errors_mm[:, ram], self.received[:, ram], corrections_mm[:, ram], ram, gamma=self.gamma, cap=self.cap
            )
        return np.where(self.has_message, out, 0.0)
