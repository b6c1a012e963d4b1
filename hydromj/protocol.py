"""The protocol of a run: its phases in time (paper Sec. 4.2: baseline, learning, exploit).

A pure function of the task's durations and order; the run loop, the learners
and the figures all read the same phases.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

PHASES = ("baseline", "learning", "exploit")
"""The phase names, in the paper's order."""


@dataclasses.dataclass(frozen=True)
class Phase:
    """One protocol window [t_start, t_end) [s]."""

    name: str
    t_start_s: float
    t_end_s: float
    corrections: bool
    """Agents add their corrections to the references."""
    updates: bool
    """Agents update their weights."""


def phases(
    baseline_s: float, learn_s: float, exploit_s: float, order: Sequence[str] = PHASES, *, learning: bool = True
) -> list[Phase]:
    """The phases of a run, in ``order`` (baseline first); without ``learning`` only the baseline.

    Args:
      baseline_s: the baseline's duration [s]; a phase of zero length is skipped.
      learn_s: the learning phase's [s].
      exploit_s: the exploit phase's [s].
      order: the phase names, ``baseline`` first (the stop-start task exploits before it learns more).
      learning: whether the correction phases run at all.
    """
    durations = {"baseline": float(baseline_s), "learning": float(learn_s), "exploit": float(exploit_s)}
    out, t = [], 0.0
    for name in list(order) if learning else ["baseline"]:
        if durations[name] > 0:
            out.append(Phase(name, t, t + durations[name], corrections=name != "baseline", updates=name == "learning"))
            t += durations[name]
    return out


def first_correction_s(schedule: Sequence[Phase]) -> float:
    """When corrections begin [s]: the start of the first phase with corrections (0 if none)."""
    return next((p.t_start_s for p in schedule if p.corrections), 0.0)
