"""Per-phase force and correction statistics, accumulated online per rig.

Nothing per step is kept: sums, sums of squares and extremes are updated each
control period, so memory does not grow with run length or trial count.
"""

from __future__ import annotations

import numpy as np


class PhaseStatistics:
    """Running statistics of one protocol phase for B rigs and N rams.

    Args:
      name: phase name (``baseline``, ``learning``, ``exploit``).
      t_start_s, t_end_s: phase window [s].
      n_rigs: B.
      n_rams: N.
    """

    def __init__(self, name: str, t_start_s: float, t_end_s: float, n_rigs: int, n_rams: int) -> None:
        self.name = name
        self.t_start_s = t_start_s
        self.t_end_s = t_end_s
        self.count = 0
        self.force_sum = np.zeros(n_rigs)
        self.force_sumsq = np.zeros(n_rigs)
        self.force_min = np.full(n_rigs, np.inf)
        self.force_max = np.full(n_rigs, -np.inf)
        self.correction_sumsq = np.zeros((n_rigs, n_rams))

    def add(self, force: np.ndarray, correction: np.ndarray) -> None:
        """Add one control period.

        Args:
          force: ``(n, B)`` load-cell samples [N].
          correction: ``(B, N)`` trajectory corrections [m] held over the period.
        """
        n = force.shape[0]
        self.count += n
        self.force_sum += force.sum(axis=0)
        self.force_sumsq += np.einsum("kb,kb->b", force, force)
        np.minimum(self.force_min, force.min(axis=0), out=self.force_min)
        np.maximum(self.force_max, force.max(axis=0), out=self.force_max)
        self.correction_sumsq += n * correction * correction

    def rms_force(self) -> np.ndarray:
        """``(B,)`` rms force [N] over the samples so far."""
        return np.sqrt(self.force_sumsq / max(self.count, 1))

    def summary(self, with_corrections: bool) -> dict[str, np.ndarray | float]:
        """Per-rig values of the metrics of ``metrics.json``."""
        n = max(self.count, 1)
        out: dict[str, np.ndarray | float] = {
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "rms_force_N": self.rms_force(),
            "peak_abs_force_N": np.maximum(np.abs(self.force_min), np.abs(self.force_max)),
            "p2p_force_N": self.force_max - self.force_min,
            "mean_force_N": self.force_sum / n,
        }
        if with_corrections:
            rms_dx = np.sqrt(self.correction_sumsq / n)
            total = rms_dx.sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                out["c1"] = np.where(total > 0, rms_dx[:, 0] / total, np.nan)
            for r in range(rms_dx.shape[1]):
                out[f"rms_correction_{r + 1}_m"] = rms_dx[:, r]
        return out


def distribution(values: np.ndarray) -> dict[str, float]:
    """Median, mean, quartiles, min and max of per-trial values (NaNs ignored)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {k: float("nan") for k in ("median", "mean", "q1", "q3", "min", "max")}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "mean": float(v.mean()), "q1": float(q1), "q3": float(q3),
            "min": float(v.min()), "max": float(v.max())}
