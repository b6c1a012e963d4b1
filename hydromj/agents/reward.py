"""Reinforcement signal r(|F|) of the paper's Fig. 4, and the penalties of Eqs. 14-17.

Fig. 4 is drawn, not given in closed form: piecewise continuous, r in [0, 1],
r = 0 at |F| >= F_max = 100 N, steeper as |F| -> 0. ``sqrt`` (the default) and
``piecewise`` both have that shape; ``linear`` does not steepen and is kept to
show why the shape matters (median 6.6 N rms after learning against 0.77 N with
``sqrt``, 100 trials; docs/learning.md).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

# Piecewise-linear knots of the ``piecewise`` shape, in units of F_max / 100 N.
_PIECEWISE_F = np.array([0.0, 2.0, 10.0, 100.0]) / 100.0
_PIECEWISE_R = np.array([1.0, 0.8, 0.5, 0.0])


def _sqrt(x: np.ndarray) -> np.ndarray:
    return 1.0 - np.sqrt(x)


def _piecewise(x: np.ndarray) -> np.ndarray:
    return np.interp(x, _PIECEWISE_F, _PIECEWISE_R)


def _linear(x: np.ndarray) -> np.ndarray:
    return 1.0 - x


REWARD_SHAPES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "sqrt": _sqrt,
    "piecewise": _piecewise,
    "linear": _linear,
}
"""``name -> r(|F| / F_max)`` on [0, 1]; outside it r is clipped to [0, 1]."""


def reward(force: np.ndarray, *, shape: str, max_force: float | np.ndarray) -> np.ndarray:
    """Reinforcement r in [0, 1] for measured force(s) ``force`` [N].

    Args:
      force: any shape [N].
      shape: a key of :data:`REWARD_SHAPES`.
      max_force: F_max [N], where r reaches 0 (or one per ram, broadcast against ``force``).
    """
    x = np.maximum(np.minimum(np.abs(force) / max_force, 1.0), 0.0)  # np.clip's numbers (NaN kept), cheaper
    return np.maximum(np.minimum(REWARD_SHAPES[shape](x), 1.0), 0.0)


def penalty_from_trajectory_errors(
    errors: np.ndarray, corrections: np.ndarray, *, gamma: float, cap: float
) -> np.ndarray:
    """Penalties p_i of N rams from every ram's trajectory error and correction (mm): the definition.

    ``p_i = min(gamma |sum_j (e_i - e_j) - sum_j dx_j|, cap)`` with
    e_j = x_j^d - x_j and dx_j along world x. For two rams these are Eqs. 14-15:
    p_1 = gamma |(e_1 - e_2) - (dx_1 + dx_2)|, p_2 = gamma |(e_2 - e_1) - (dx_1 + dx_2)|.
    Every p_i is zero exactly at the minimum-norm correction that removes all
    internal force, dx_i* = e^_i - mean_j e^_j with e^ = e + dx (all e equal,
    sum of dx zero).

    Args:
      errors: ``(..., N)`` each ram's position error [mm].
      corrections: ``(..., N)`` each ram's correction [mm].
    """
    e = np.asarray(errors, dtype=np.float64)
    dx = np.asarray(corrections, dtype=np.float64)
    spread = (e[..., :, None] - e[..., None, :]).sum(axis=-1)
    return np.minimum(gamma * np.abs(spread - dx.sum(axis=-1, keepdims=True)), cap)


def penalty_n(
    actuator_errors: np.ndarray,
    received: np.ndarray,
    has_message: np.ndarray,
    corrections: np.ndarray,
    *,
    gamma: float,
    cap: float,
) -> np.ndarray:
    """Each ram's penalty from what it knows locally (mm): Eqs. 16-17 for N rams.

    With e^_j = e_j + dx_j, ``sum_j (e_i - e_j) - sum_j dx_j = sum_j (e^_i - e^_j) - N dx_i``,
    so ram i needs only its own e^_i and dx_i and the messages e^_j it holds.
    For two rams: p_1 = gamma |-(e^_2 - e^_1) - 2 dx_1| (Eq. 16) and
    p_2 = gamma |(e^_2 - e^_1) - 2 dx_2| (Eq. 17). The sums run over the rams
    it has heard from (and itself); a ram that has heard from nobody takes no
    penalty.

    Args:
      actuator_errors: ``(B, N)`` each ram's own e^_i.
      received: ``(B, N, N)`` ``[b, i, j]`` ram i's last copy of e^_j.
      has_message: ``(B, N, N)`` whether ram i holds a message from ram j.
      corrections: ``(B, N)`` each ram's own dx_i.
    """
    n = actuator_errors.shape[-1]
    own = np.eye(n, dtype=bool)
    diff = np.where(own, 0.0, actuator_errors[:, :, None] - received)  # [b, i, j] = e^_i - e^_j
    spread = np.where(has_message, diff, 0.0).sum(axis=2)
    count = 1 + has_message.sum(axis=2)
    penalty = np.minimum(gamma * np.abs(spread - count * corrections), cap)
    return np.where(has_message.any(axis=2), penalty, 0.0)


def ideal_corrections(actuator_errors: np.ndarray) -> np.ndarray:
    """dx* = e^ - mean(e^) (``(..., N)``): the minimum-norm correction that removes all internal force."""
    e = np.asarray(actuator_errors, dtype=np.float64)
    return e - e.mean(axis=-1, keepdims=True)
