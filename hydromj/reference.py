"""Centrally planned reference trajectories (the plan of each control period).

A profile maps times [s] to absolute rod-end references [m], one column per
ram; tasks choose a profile by name in their config (``task.profile``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hydromj.errors import ConfigError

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


def chirp(
    times: np.ndarray,
    *,
    amplitude: float,
    sweep_start_hz: float,
    sweep_end_hz: float,
    baseline_s: float,
    offsets: list[float],
    **_: object,
) -> np.ndarray:
    """A linear frequency sweep for identification: every ram the same, from its centre.

    x_d = offset + amplitude sin(phi(t)), the frequency rising linearly from
    ``sweep_start_hz`` at t = 0 to ``sweep_end_hz`` at ``baseline_s`` (the whole
    recording of a ``learn=false`` run), then held there (phase continuous).

    Args:
      times: ``(T,)`` [s].
      amplitude: [m].
      sweep_start_hz: the sweep's first frequency [Hz].
      sweep_end_hz: its last [Hz].
      baseline_s: the sweep's duration [s] (``task.baseline_s``).
      offsets: per-ram centre [m], length N.

    Returns:
      ``(T, N)`` absolute references [m].
    """
    t = np.asarray(times, dtype=np.float64)
    f0, f1, duration = float(sweep_start_hz), float(sweep_end_hz), float(baseline_s)
    inside = np.minimum(t, duration)
    phase = 2.0 * np.pi * (f0 * inside + 0.5 * (f1 - f0) / duration * inside**2 + f1 * (t - inside))
    return amplitude * np.sin(phase)[:, None] + np.asarray(offsets, dtype=np.float64)[None, :]


def minimum_jerk(fraction: np.ndarray) -> np.ndarray:
    """Normalised minimum-jerk move s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1].

    Position, velocity and acceleration are continuous at both ends (zero speed
    and acceleration there), so a chain of such moves and dwells is smooth.
    """
    tau = np.clip(fraction, 0.0, 1.0)
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def waypoint_path(times: np.ndarray, *, waypoints: np.ndarray, move_s: list[float], dwell_s: list[float]) -> np.ndarray:
    """Dwell at each waypoint, then a minimum-jerk move to the next, cyclically: ``(T, D)`` for ``(K, D)`` waypoints.

    The path dwells ``dwell_s[i]`` at ``waypoints[i]``, then moves to the next
    waypoint in ``move_s[i]``; the sequence repeats. Position, velocity and
    acceleration are continuous everywhere.
    """
    p = np.asarray(waypoints, dtype=np.float64)
    p = p[:, None] if p.ndim == 1 else p
    moves = np.asarray(move_s, dtype=np.float64)
    dwells = np.asarray(dwell_s, dtype=np.float64)
    if not (len(p) == len(moves) == len(dwells) >= 2):
        raise ValueError("task.waypoints, task.move_s and task.dwell_s need the same length >= 2")
    # Segment i: dwell at p[i] over [start_i, start_i + dwell_i), then move to p[i+1].
    durations = dwells + moves
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    cycle = durations.sum()
    t = np.mod(np.asarray(times, dtype=np.float64), cycle)
    seg = np.searchsorted(starts, t, side="right") - 1
    into = t - starts[seg]
    frac = (into - dwells[seg]) / moves[seg]
    target = p[(seg + 1) % len(p)]
    return p[seg] + (target - p[seg]) * minimum_jerk(frac)[:, None]


def stopstart(
    times: np.ndarray,
    *,
    offsets: list[float],
    waypoints: list[float],
    move_s: list[float],
    dwell_s: list[float],
    **_: object,
) -> np.ndarray:
    """Starts, stops and dwells (the generalisation test of Sec. 5.2.3, Fig. 14).

    The object dwells ``dwell_s[i]`` at ``waypoints[i]`` (relative to each ram's
    ``offsets``), then moves to the next waypoint in ``move_s[i]`` by a
    minimum-jerk profile; the sequence repeats. Both rams get the same motion
    (formation constrained).

    Args:
      times: ``(T,)`` [s].
      offsets: per-ram centre [m], length N.
      waypoints: K positions [m] relative to the centres.
      move_s: K move durations [s].
      dwell_s: K dwell durations [s].

    Returns:
      ``(T, N)`` absolute references [m].
    """
    rel = waypoint_path(times, waypoints=np.asarray(waypoints, dtype=np.float64), move_s=move_s, dwell_s=dwell_s)
    return rel + np.asarray(offsets, dtype=np.float64)[None, :]


def carry(
    times: np.ndarray,
    *,
    centre: list[float],
    amplitude: float,
    frequency_hz: float,
    lift: float = 0.0,
    tilt: float = 0.0,
    **_: object,
) -> np.ndarray:
    """The carried object's planned pose: a sinusoid along x, with an optional lift and tilt.

    x = x_c + amplitude sin(w t), z = z_c + lift sin(w t), phi = tilt sin(w t),
    w = 2 pi frequency_hz: a straight path (inclined when lifting) with the bar's
    axis rocking, the arms' counterpart of Eqs. 11-12.

    Args:
      times: ``(T,)`` [s].
      centre: ``(x_c, z_c)`` [m].
      amplitude: [m].
      lift: [m].
      tilt: [rad].
      frequency_hz: [Hz].

    Returns:
      ``(T, 3)`` poses (x, z, phi) [m, m, rad].
    """
    wave = np.sin(2.0 * np.pi * frequency_hz * np.asarray(times, dtype=np.float64))
    return np.stack([centre[0] + amplitude * wave, centre[1] + lift * wave, tilt * wave], axis=1)


def carry_stopstart(
    times: np.ndarray,
    *,
    centre: list[float],
    waypoints: list[list[float]],
    move_s: list[float],
    dwell_s: list[float],
    **_: object,
) -> np.ndarray:
    """The carried object dwells at and moves between poses [dx, dz, dphi] relative to ``centre`` (minimum jerk).

    Returns:
      ``(T, 3)`` poses (x, z, phi) [m, m, rad].
    """
    rel = waypoint_path(times, waypoints=np.asarray(waypoints, dtype=np.float64), move_s=move_s, dwell_s=dwell_s)
    if rel.shape[1] != 3:
        raise ValueError("task.waypoints: each carry waypoint is [dx, dz, dphi]")
    return rel + np.array([centre[0], centre[1], 0.0])[None, :]


PROFILES: dict[str, Profile] = {
    "sine": sine,
    "chirp": chirp,
    "stopstart": stopstart,
    "carry": carry,
    "carry_stopstart": carry_stopstart,
}


def check_task_arguments(args: dict) -> None:
    """Raise :class:`~hydromj.errors.ConfigError` naming the first ``task.*`` value no profile can use
    (non-finite, or of the wrong sign).

    Amplitudes are >= 0 [m] (their sign is the phase, given by the profile),
    frequencies > 0 [Hz], move times > 0 [s], dwell times >= 0 [s].
    """
    for key in ("lift", "tilt"):
        if args.get(key) is not None and not math.isfinite(float(args[key])):
            raise ConfigError(f"task.{key}={args[key]}: must be a finite number")
    rules = {
        "amplitude": (0.0, True),
        "frequency_hz": (0.0, False),
        "sweep_start_hz": (0.0, False),
        "sweep_end_hz": (0.0, False),
    }
    for key, (low, inclusive) in rules.items():
        value = args.get(key)
        if value is None:
            continue
        if not (math.isfinite(float(value)) and (value >= low if inclusive else value > low)):
            raise ConfigError(f"task.{key}={value}: must be a finite number {'>=' if inclusive else '>'} {low:g}")
    for key, inclusive in (("move_s", False), ("dwell_s", True)):
        values = args.get(key)
        if values is None:
            continue
        if not all(math.isfinite(float(v)) and (v >= 0 if inclusive else v > 0) for v in values):
            raise ConfigError(
                f"task.{key}={list(values)}: every value must be a finite number {'>= 0' if inclusive else '> 0'} [s]"
            )


def get_profile(name: str) -> Profile:
    """Look up a reference profile by name; ``ValueError`` lists the valid ones."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"task.profile={name!r}: allowed: {', '.join(sorted(PROFILES))}") from None
