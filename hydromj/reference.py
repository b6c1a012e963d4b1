"""Centrally planned reference trajectories (the plan of each control period).

A profile maps times [s] to absolute rod-end references [m], one column per
ram; tasks choose a profile by name in their config (``task.profile``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

Profile = Callable[..., np.ndarray]


def sine(times: np.ndarray, *, amplitude: float, frequency_hz: float, offsets: list[float], **_: object) -> np.ndarray:
    """Formation-constrained sinusoid, paper Eqs. 11-12.

    Args:
      times: ``(T,)`` [s].
      amplitude: [m].
      frequency_hz: [Hz].
      offsets: per-ram centre [m], length N.

    Returns:
      ``(T, N)`` absolute references [m].
    """
    wave = amplitude * np.sin(2.0 * np.pi * frequency_hz * np.asarray(times, dtype=np.float64))
    return wave[:, None] + np.asarray(offsets, dtype=np.float64)[None, :]


PROFILES: dict[str, Profile] = {"sine": sine}


def get_profile(name: str) -> Profile:
    """Look up a reference profile by name; ``ValueError`` lists the valid ones."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"task.profile={name!r}: allowed: {', '.join(sorted(PROFILES))}") from None
