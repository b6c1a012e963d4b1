"""What each ram's computer measures: filtered load cell, quantised, biased encoders.

Paper Sec. 5.1: the load cell is read by each PC and conditioned in software by a
critically damped low-pass filter with two real poles at s = -25 rad/s; positions
come from cable-driven optical encoders. The filter is discretised exactly for a
signal held between physics steps (zero-order hold), so its step response equals
the closed form 1 - exp(-a t) (1 + a t) at every sample.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def encoder_reading(position, offset, resolution: float):
    """Encoder reading [m] of a true position [m]: offset added, then quantised (0: exact).

    Plain numpy on scalars or arrays; the coupled physics loop calls the same
    function compiled by numba (``hydromj.hydraulics.cylinder``).
    """
    value = position + offset
    if resolution > 0.0:
        return np.floor(value / resolution + 0.5) * resolution
    return value


@numba.njit(cache=True, nogil=True)
def _filter_samples(
    samples: np.ndarray,
    state: np.ndarray,
    e: np.ndarray,
    g1: np.ndarray,
    ade: np.ndarray,
    g2: np.ndarray,
    out: np.ndarray,
) -> None:
    for k in range(samples.shape[0]):
        for b in range(samples.shape[1]):
            u = samples[k, b]
            y1, y2 = state[b, 0], state[b, 1]
            state[b, 0] = e[b] * y1 + g1[b] * u
            state[b, 1] = ade[b] * y1 + e[b] * y2 + g2[b] * u
            out[k, b] = state[b, 1]


class LoadCellFilter:
    """Critically damped low-pass a^2 / (s + a)^2 on B load-cell signals.

    Args:
      pole_rad_s: a [rad/s] (two real poles at -a): one for all signals, or ``(B,)`` one each.
      dt: sample period [s] (the physics step).
      n_signals: B.
    """

    def __init__(self, pole_rad_s: float | np.ndarray, dt: float, n_signals: int) -> None:
        pole = np.broadcast_to(np.asarray(pole_rad_s, dtype=np.float64), (n_signals,))
        self.pole_rad_s = pole_rad_s
        e = np.array([math.exp(-a * dt) for a in pole])  # libm's exp, as for one pole
        self._e = e
        self._g1 = 1.0 - e
        self._ade = pole * dt * e
        self._g2 = 1.0 - e * (1.0 + pole * dt)
        self.state = np.zeros((n_signals, 2))

    def reset(self, value: np.ndarray) -> None:
        """Start at steady state on ``value`` ``(B,)``."""
        self.state[:, 0] = value
        self.state[:, 1] = value

    def __call__(self, samples: np.ndarray) -> np.ndarray:
        """Filter ``(n, B)`` samples [N]; returns the filtered ``(n, B)``."""
        out = np.empty_like(samples)
        _filter_samples(samples, self.state, self._e, self._g1, self._ade, self._g2, out)
        return out
