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

import numpy as np

SHARING_BAND = (0.6, 1.4)
"""A trial shares well when every c_i / c_i* lies in this band."""


class PhaseStatistics:
    """Running statistics of one protocol phase for B rigs of N rams and S springs.

    Args:
      name: phase name (``baseline``, ``learning``, ``exploit``).
      t_start_s, t_end_s: phase window [s].
      n_rigs: B.
      n_rams: N.
      n_springs: S (default N - 1).
    """

    def __init__(self, name: str, t_start_s: float, t_end_s: float, n_rigs: int, n_rams: int,
                 n_springs: int | None = None) -> None:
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

    def add(self, force: np.ndarray, correction: np.ndarray, *, springs: np.ndarray | None = None,
            tracking_error: np.ndarray | None = None, task_error: np.ndarray | None = None,
            pressure_clips: np.ndarray | None = None, supply_pressure: np.ndarray | None = None) -> None:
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
        force = force[..., None] if force.ndim == 2 else force
        first = np.ascontiguousarray(force[..., 0])  # (n, B), laid out as a lone cell's samples
        n = first.shape[0]
        self.count += n
        self.force_sum += first.sum(axis=0)
        self.force_sumsq += np.einsum("kb,kb->b", first, first)
        np.minimum(self.force_min, first.min(axis=0), out=self.force_min)
        np.maximum(self.force_max, first.max(axis=0), out=self.force_max)
        self.cell_sumsq += np.einsum("kbn,kbn->bn", force, force)
        np.maximum(self.cell_max_abs, np.abs(force).max(axis=0), out=self.cell_max_abs)
        springs = force[..., :1] if springs is None else springs
        self.spring_sumsq += np.einsum("kbs,kbs->bs", springs, springs)
        np.minimum(self.spring_min, springs.min(axis=0), out=self.spring_min)
        np.maximum(self.spring_max, springs.max(axis=0), out=self.spring_max)
        self.correction_sumsq += n * correction * correction
        if tracking_error is not None:
            ideal = tracking_error - tracking_error.mean(axis=-1, keepdims=True)
            self.ideal_sumsq += np.einsum("kbn,kbn->bn", ideal, ideal)
        if task_error is not None:
            self.task_sumsq += np.einsum("kbn,kbn->bn", task_error, task_error)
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

    def summary(self, with_corrections: bool, sharing_target: np.ndarray | None = None) -> dict[str, np.ndarray | float]:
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
    return {"median": float(med), "mean": float(v.mean()), "q1": float(q1), "q3": float(q3),
            "min": float(v.min()), "max": float(v.max())}
