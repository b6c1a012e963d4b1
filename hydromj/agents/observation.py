"""What a central or per-ram policy sees, and the fixed units between the rig and a network.

The RL front ends (``hydromj.envs``) and the frozen-policy agent
(:class:`hydromj.agents.policy.PolicyAgent`) share these, so a policy trained on
an environment is evaluated on exactly the observation it learned from.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def flat_observation(per_ram: np.ndarray) -> np.ndarray:
    """``(B, obs)`` the central (Gymnasium) observation of B rigs from the per-ram ones ``(B, N, k)``.

    Order: every ram's force history first, (F1, F1', F2, F2', ...) [N], then
    each ram's other entries (its messages [mm], then its pressures [MPa]),
    ram 1's first.
    """
    b = per_ram.shape[0]
    history = per_ram[..., :2].reshape(b, -1)
    if per_ram.shape[2] == 2:
        return history
    return np.concatenate([history, per_ram[..., 2:].reshape(b, -1)], axis=1)


def per_ram_observation(
    force: np.ndarray,
    previous_force: np.ndarray,
    messages_mm: np.ndarray | None = None,
    pressures_mpa: np.ndarray | None = None,
) -> np.ndarray:
    """``(B, N, k)`` each ram's observation: F(t), F(t - dt) [N], its messages [mm], its pressures [MPa]."""
    columns = [force[..., None], previous_force[..., None]]
    for extra in (messages_mm, pressures_mpa):
        if extra is not None:
            columns.append(extra)
    return np.concatenate(columns, axis=2)


class PolicyUnits:
    """Fixed units between the env and a network: observation / ``observation_unit``, action * ``action_unit_m``.

    Deep-RL policies start with unit-variance actions and expect inputs of
    order one; the env's are newtons (tens) and metres (millimetres). A policy
    action ``a`` is the correction ``action_unit_m * clip(a, -A, A)`` [m] with
    ``A = action_limit_m / action_unit_m``: the unit sets the scale a network
    starts at, the limit the range it may use (its action space is
    ``Box(-A, A)``). The same units must be used when the trained policy is
    evaluated (:class:`hydromj.agents.policy.PolicyAgent` reads them from the
    ``.units.json`` saved next to the policy).

    Attributes:
      observation_unit: ``(obs,)`` divisor of each observation entry (forces [N], messages [mm], pressures [MPa]).
      action_unit_m: a policy action of 1 is this correction [m].
      action_limit_m: corrections are clipped to +/- this [m] (default: one unit).
    """

    def __init__(self, observation_unit: np.ndarray, action_unit_m: float, action_limit_m: float | None = None) -> None:
        self.observation_unit = np.asarray(observation_unit, dtype=np.float64)
        self.action_unit_m = float(action_unit_m)
        self.action_limit_m = float(action_unit_m if action_limit_m is None else action_limit_m)

    @property
    def action_bound(self) -> float:
        """A: the bound of the policy's actions [policy units]."""
        return self.action_limit_m / self.action_unit_m

    def observation(self, obs: np.ndarray) -> np.ndarray:
        """An env observation in the policy's units (float32, as SB3 expects)."""
        return (obs / self.observation_unit).astype(np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        """A policy action -> the correction [m], clipped to +/- ``action_limit_m``."""
        bound = self.action_bound
        return self.action_unit_m * np.clip(np.asarray(action, dtype=np.float64), -bound, bound)

    def save(self, path: str | Path) -> None:
        """``.units.json`` beside a policy."""
        Path(path).write_text(
            json.dumps(
                {
                    "observation_unit": self.observation_unit.tolist(),
                    "action_unit_m": self.action_unit_m,
                    "action_limit_m": self.action_limit_m,
                }
            )
        )

    @classmethod
    def load(cls, path: str | Path) -> PolicyUnits:
        """The units saved by :meth:`save`."""
        data = json.loads(Path(path).read_text())
        return cls(np.asarray(data["observation_unit"]), data["action_unit_m"], data.get("action_limit_m"))
