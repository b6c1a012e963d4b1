"""Per-phase force, correction and sharing statistics, accumulated online per rig.

Nothing per step is kept: sums, sums of squares and extremes are updated each
control period, so memory does not grow with run length or trial count.

Metrics of a phase (arrays over the B rigs; ``(B, N)`` where per ram):

* ``rms_force_N``, ``peak_abs_force_N``, ``p2p_force_N``, ``mean_force_N``: ram
  1's load cell as measured (after any sensor filter): for two rams, the
  paper's object force F;
* ``internal_rms_force_N``, ``internal_peak_force_N``, ``internal_p2p_force_N``:
  the true force in the object's springs (rms over springs and samples; the
  largest |F_j|; the largest p-p of any spring);
* ``cell_rms_force_N`` ``(B, N)``: each ram's load cell, rms;
* ``pressure_clips``: chamber pressures held at the cavitation floor (one per
  chamber and physics step; 0 unless ``hydraulics.cavitation_pressure`` is set);
  ``min_supply_pressure_Pa``: the lowest supply pressure at a period's end (the
  pump setting with the paper's ideal supply);
* ``tracking_rms_m`` ``(B, N)``: rms distance of each ram's rod end (each arm's
  grasp point) from its plan, without the corrections;
* with corrections: ``sharing`` ``(B, N)`` c_i = rms(dx_i) / sum_j rms(dx_j)
  (Eq. 13's c1 for i = 1, kept as ``c1``), ``rms_correction_<i>_m``, and
  ``sharing_ok``: every c_i / c_i* in [0.6, 1.4];
* ``sharing_target`` ``(B, N)``: c_i* computed the same way from the
  minimum-norm correction that removes all internal force along the P-only
  baseline, dx_i* = e_i - mean_j e_j (e: tracking errors along x); [0.5, 0.5]
  for two rams, so ``sharing_ok`` is Eq. 13's c1 in [0.3, 0.7].
"""

from __future__ import annotations

import numba
import numpy as np

SHARING_BAND = (0.6, 1.4)
"""A trial shares well when every c_i / c_i* lies in this band."""


class PhaseStatistics:
    """Running statistics of one protocol phase for B rigs of N rams and S springs.

    Args:
      name: phase name (``baseline``, ``learning``, ``exploit``).
      t_start_s: start of the phase [s].
      t_end_s: its end [s].
      n_rigs: B.
      n_rams: N.
      n_springs: S (default N - 1).
    """

    def __init__(
        self, name: str, t_start_s: float, t_end_s: float, n_rigs: int, n_rams: int, n_springs: int | None = None
    ) -> None:
        n_springs = n_rams - 1 if n_springs is None else n_springs
        self.name = name
        self.t_start_s = t_start_s
        self.t_end_s = t_end_s
        self.count = 0
        self.force_sum = np.zeros(n_rigs)
        self.force_sumsq = np.zeros(n_rigs)
        self.force_min = np.full(n_rigs, np.inf)
        self.force_max = np.full(n_rigs, -np.inf)
        self.cell_sumsq = np.zeros((n_rigs, n_rams))
        self.cell_max_abs = np.zeros((n_rigs, n_rams))
        self.spring_sumsq = np.zeros((n_rigs, n_springs))
        self.spring_min = np.full((n_rigs, n_springs), np.inf)
        self.spring_max = np.full((n_rigs, n_springs), -np.inf)
        self.correction_sumsq = np.zeros((n_rigs, n_rams))
        self.ideal_sumsq = np.zeros((n_rigs, n_rams))
        self.task_sumsq = np.zeros((n_rigs, n_rams))
        self.pressure_clips = np.zeros(n_rigs, dtype=np.int64)
        self.min_supply_pressure = np.full(n_rigs, np.inf)

    def add(
        self,
        force: np.ndarray,
        correction: np.ndarray,
        *,
        springs: np.ndarray | None = None,
        tracking_error: np.ndarray | None = None,
        task_error: np.ndarray | None = None,
        pressure_clips: np.ndarray | None = None,
        supply_pressure: np.ndarray | None = None,
    ) -> None:
        """Add one control period.

        Args:
          force: ``(n, B, N)`` each ram's load cell as measured [N] (``(n, B)``: one cell).
          correction: ``(B, N)`` trajectory corrections [m] held over the period.
          springs: ``(n, B, S)`` the springs' forces [N] (default: the first cell, one spring).
          tracking_error: ``(n, B, N)`` x^d - x along world x [m] (for the ideal sharing).
          task_error: ``(n, B, N)`` distance of each agent's grasp (rod end) from its plan [m].
          pressure_clips: ``(B,)`` cavitation clips during the period.
          supply_pressure: ``(B,)`` supply pressure at the period's end [Pa].
        """
        force = np.ascontiguousarray(force[..., None] if force.ndim == 2 else force, dtype=np.float64)
        n, n_rigs, n_rams = force.shape
        self.count += n
        springs = np.ascontiguousarray(force[..., :1] if springs is None else springs, dtype=np.float64)
        no_error = np.zeros((0, n_rigs, 1))  # no samples: that sum is not updated
        _accumulate(
            force,
            springs,
            no_error if tracking_error is None else np.ascontiguousarray(tracking_error),
            no_error if task_error is None else np.ascontiguousarray(task_error),
            np.ascontiguousarray(correction, dtype=np.float64),
            self.force_sum,
            self.force_sumsq,
            self.force_min,
            self.force_max,
            self.cell_sumsq,
            self.cell_max_abs,
            self.spring_sumsq,
            self.spring_min,
            self.spring_max,
            self.correction_sumsq,
            self.ideal_sumsq,
            self.task_sumsq,
        )
        if pressure_clips is not None:
            self.pressure_clips += pressure_clips
        if supply_pressure is not None:
            np.minimum(self.min_supply_pressure, supply_pressure, out=self.min_supply_pressure)

    def rms_force(self) -> np.ndarray:
        """``(B,)`` rms of ram 1's load cell [N] over the samples so far."""
        return np.sqrt(self.force_sumsq / max(self.count, 1))

    def cell_peak(self) -> np.ndarray:
        """``(B, N)`` largest |F| [N] each ram's load cell has read in this phase so far."""
        return self.cell_max_abs.copy()

    def ideal_sharing(self) -> np.ndarray:
        """``(B, N)`` c_i* of the minimum-norm correction dx* = e - mean(e) over this phase."""
        rms = np.sqrt(self.ideal_sumsq / max(self.count, 1))
        return _shares(rms)

    def summary(
        self, with_corrections: bool, sharing_target: np.ndarray | None = None
    ) -> dict[str, np.ndarray | float]:
        """Per-rig values of the metrics of ``metrics.json`` (see the module docstring).

        Args:
          with_corrections: add the correction and sharing keys.
          sharing_target: ``(B, N)`` c_i* (default: this phase's own, as for the baseline).
        """
        n = max(self.count, 1)
        target = self.ideal_sharing() if sharing_target is None else sharing_target
        out: dict[str, np.ndarray | float] = {
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "rms_force_N": self.rms_force(),
            "peak_abs_force_N": np.maximum(np.abs(self.force_min), np.abs(self.force_max)),
            "p2p_force_N": self.force_max - self.force_min,
            "mean_force_N": self.force_sum / n,
            "internal_rms_force_N": np.sqrt(self.spring_sumsq.sum(axis=1) / (n * self.spring_sumsq.shape[1])),
            "internal_peak_force_N": np.maximum(np.abs(self.spring_min), np.abs(self.spring_max)).max(axis=1),
            "internal_p2p_force_N": (self.spring_max - self.spring_min).max(axis=1),
            "cell_rms_force_N": np.sqrt(self.cell_sumsq / n),
            "tracking_rms_m": np.sqrt(self.task_sumsq / n),
            "pressure_clips": self.pressure_clips.astype(np.float64),
            "min_supply_pressure_Pa": self.min_supply_pressure.copy(),
            "sharing_target": target,
        }
        if with_corrections:
            rms_dx = np.sqrt(self.correction_sumsq / n)
            shares = _shares(rms_dx)
            out["sharing"] = shares
            out["c1"] = shares[:, 0]
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = shares / target
            lo, hi = SHARING_BAND
            out["sharing_ok"] = np.all((ratio >= lo) & (ratio <= hi), axis=1)
            for r in range(rms_dx.shape[1]):
                out[f"rms_correction_{r + 1}_m"] = rms_dx[:, r]
        return out


@numba.njit(cache=True, nogil=True)
def _accumulate(
    force,
    springs,
    tracking_error,
    task_error,
    correction,
    force_sum,
    force_sumsq,
    force_min,
    force_max,
    cell_sumsq,
    cell_max_abs,
    spring_sumsq,
    spring_min,
    spring_max,
    correction_sumsq,
    ideal_sumsq,
    task_sumsq,
) -> None:  # pragma: no cover - compiled
    """One period's samples into the running sums and extremes of :meth:`PhaseStatistics.add` (all rigs).

    Each sum over the period's samples is formed first (sample 0 + sample 1 +
    ...) and then added to its running total, as numpy's reductions along the
    sample axis do.
    """
    n, n_rigs, n_rams = force.shape
    n_springs = springs.shape[2]
    for b in range(n_rigs):
        for r in range(n_rams):
            f0 = force[0, b, r]
            total, sumsq, lo, hi = f0, f0 * f0, f0, f0
            for k in range(1, n):
                f = force[k, b, r]
                total += f
                sumsq += f * f
                lo = min(lo, f)
                hi = max(hi, f)
            cell_sumsq[b, r] += sumsq
            cell_max_abs[b, r] = max(cell_max_abs[b, r], max(hi, -lo))
            if r == 0:  # ram 1's cell is also the object force of the two-ram metrics
                force_sum[b] += total
                force_sumsq[b] += sumsq
                force_min[b] = min(force_min[b], lo)
                force_max[b] = max(force_max[b], hi)
        for r in range(correction.shape[1]):
            correction_sumsq[b, r] += n * correction[b, r] * correction[b, r]
        for r in range(task_error.shape[2] if task_error.shape[0] else 0):
            sumsq = 0.0
            for k in range(n):
                sumsq += task_error[k, b, r] * task_error[k, b, r]
            task_sumsq[b, r] += sumsq
        for j in range(n_springs):
            f0 = springs[0, b, j]
            sumsq, lo, hi = f0 * f0, f0, f0
            for k in range(1, n):
                f = springs[k, b, j]
                sumsq += f * f
                lo = min(lo, f)
                hi = max(hi, f)
            spring_sumsq[b, j] += sumsq
            spring_min[b, j] = min(spring_min[b, j], lo)
            spring_max[b, j] = max(spring_max[b, j], hi)
        n_errors = tracking_error.shape[2] if tracking_error.shape[0] else 0
        # The minimum-norm correction's share: each sample's errors about their mean over the rams.
        for r in range(n_errors):
            sumsq = 0.0
            for k in range(n):
                mean = tracking_error[k, b, 0]
                for q in range(1, n_errors):
                    mean += tracking_error[k, b, q]
                ideal = tracking_error[k, b, r] - mean / n_errors
                sumsq += ideal * ideal
            ideal_sumsq[b, r] += sumsq


def _shares(rms: np.ndarray) -> np.ndarray:
    """``(B, N)`` rms_i / sum_j rms_j (NaN where every rms is 0)."""
    total = rms.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, rms / np.where(total > 0, total, 1.0), np.nan)


def distribution(values: np.ndarray) -> dict[str, float]:
    """Median, mean, quartiles, min and max of per-trial values (NaNs ignored)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {k: float("nan") for k in ("median", "mean", "q1", "q3", "min", "max")}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {
        "median": float(med),
        "mean": float(v.mean()),
        "q1": float(q1),
        "q3": float(q3),
        "min": float(v.min()),
        "max": float(v.max()),
    }
