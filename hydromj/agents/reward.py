"""Reinforcement signal r(|F|) of the paper's Fig. 4, and the penalties of Eqs. 14-17.

Fig. 4 is drawn, not given in closed form: piecewise continuous, r in [0, 1],
r = 0 at |F| >= F_max = 100 N, steeper as |F| -> 0. ``sqrt`` (the default) and
``piecewise`` both have that shape; ``linear`` does not steepen and is kept to
show why the shape matters (MODELLING.md: ~7.5 N rms after learning).
"""

from __future__ import annotations

from typing import Callable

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


def reward(force: np.ndarray, *, shape: str, max_force: float) -> np.ndarray:
    """Reinforcement r in [0, 1] for measured force(s) ``force`` [N].

    Args:
      force: any shape [N].
      shape: a key of :data:`REWARD_SHAPES`.
      max_force: F_max [N], where r reaches 0.
    """
    x = np.clip(np.abs(force) / max_force, 0.0, 1.0)
    return np.clip(REWARD_SHAPES[shape](x), 0.0, 1.0)


def penalty_from_trajectory_errors(
    e1: np.ndarray, e2: np.ndarray, dx1: np.ndarray, dx2: np.ndarray, *, gamma: float, cap: float
) -> tuple[np.ndarray, np.ndarray]:
    """Penalties (p_1, p_2) of Eqs. 14-15 (errors and corrections in mm).

    e_i = x_i^d - x_i are position trajectory errors, dx_i the corrections.
    """
    total = dx1 + dx2
    p1 = np.minimum(gamma * np.abs((e1 - e2) - total), cap)
    p2 = np.minimum(gamma * np.abs((e2 - e1) - total), cap)
    return p1, p2


def penalty_from_actuator_errors(
    own_error: np.ndarray, other_error: np.ndarray, own_correction: np.ndarray, ram: int, *, gamma: float, cap: float
) -> np.ndarray:
    """One ram's penalty of Eqs. 16-17 from what it knows locally (mm).

    Args:
      own_error: this ram's actuator position error e^_i = x_i^d + dx_i - x_i.
      other_error: the last received e^_j of the other ram.
      own_correction: dx_i.
      ram: 0 for actuator 1 (Eq. 16), 1 for actuator 2 (Eq. 17).
    """
    e_hat_1, e_hat_2 = (own_error, other_error) if ram == 0 else (other_error, own_error)
    sign = -1.0 if ram == 0 else 1.0
    return np.minimum(gamma * np.abs(sign * (e_hat_2 - e_hat_1) - 2.0 * own_correction), cap)
