"""The physics step's share of a fit's uncertainty: refit at half ``sim.dt``, widen the sds, flag what moves.

A parameter that acts as a lag absorbs the integration's own error at the step h: refit from the fitted point
at h / 2, its move estimates that bias (docs/identification.md, "The physics step's share").
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from hydromj.identify.fit import STEP_BIAS_FACTOR, Batches, FitResult, Signals, refine, z_box
from hydromj.identify.parameters import Candidate
from hydromj.identify.replay import Prediction

STEP_SENSITIVE_SDS = 2.0
"""A parameter whose value moves from h to h / 2 by more than this many of its noise sds (and more than
``STEP_SENSITIVE_FLOOR``) is flagged *step-sensitive*, not identified."""
STEP_SENSITIVE_FLOOR = 0.01
"""...and by more than this in the fit's coordinate (1 % of a positive value, 1 % of a linear one's range): a
smaller move only widens the sd."""


def half_step_refit(
    result: FitResult,
    machine: Callable[[np.ndarray], Candidate],
    predict: Callable[[list[Candidate]], Prediction],
    signals: Signals,
    *,
    step: float = 0.1,
    max_evaluations: int = 3,
    progress: Callable[[str, float], None] | None = None,
) -> tuple[np.ndarray, Batches]:
    """The fit's parameters refit by ``predict`` (the same replay at half the physics step) from the fit's point,
    ``max_evaluations`` Gauss-Newton evaluations at most (:func:`refine`): ``(z at h / 2 (P,), its batches)``."""
    evaluate = Batches(result.free, machine, predict, signals, progress)
    low, high = z_box(result.free)
    z_fit = np.array([float(p.to_z(v)) for p, v in zip(result.free, result.value)])
    solution, _ = refine(evaluate, z_fit, low, high, step=step, max_evaluations=max_evaluations, stage="half step")
    return np.asarray(solution.x, dtype=np.float64), evaluate


def with_step_bias(result: FitResult, z_half: np.ndarray, half_step_s: float, *, max_sd: float = 0.1) -> FitResult:
    """``result`` with the physics step's share in its uncertainty, from ``z_half``, its parameters refit at
    half the step ``half_step_s`` [s].

    The move d = z(h) - z(h / 2) estimates the step's bias as ``STEP_BIAS_FACTOR`` d (first order); each sd
    becomes sqrt(sd_noise^2 + (STEP_BIAS_FACTOR d)^2). An identified parameter that moved by more than
    ``STEP_SENSITIVE_SDS`` noise sds and ``STEP_SENSITIVE_FLOOR`` is flagged *step-sensitive*: its value is what
    compensates this step's discretisation (right for runs at this step), not the machine's; one whose total sd
    reaches ``max_sd`` is flagged as any other. The correlations stay the noise's. Flags for other reasons stay.
    """
    z_fit = np.array([float(p.to_z(v)) for p, v in zip(result.free, result.value)])
    shift = z_fit - np.asarray(z_half, dtype=np.float64)
    noise = result.sd_z.copy()
    total = np.sqrt(noise**2 + (STEP_BIAS_FACTOR * shift) ** 2)
    identified = result.identified.copy()
    reasons = list(result.reasons)
    for i, p in enumerate(result.free):
        if not identified[i]:
            continue
        moved = abs(float(shift[i]))
        if moved > STEP_SENSITIVE_SDS * noise[i] and moved > STEP_SENSITIVE_FLOOR:
            identified[i] = False
            half = float(p.from_z(z_fit[i] - shift[i]))
            move = f"{100 * (result.value[i] / half - 1):+.2g} %" if p.logarithmic else f"{result.value[i] - half:+.3g}"
            reasons[i] = (
                f"step-sensitive: {move} from sim.dt={2 * half_step_s:g} s to {half_step_s:g} s, "
                f"{moved / max(noise[i], 1e-300):.0f} noise sds (the value absorbs this step's discretisation)"
            )
        elif total[i] >= max_sd:
            identified[i] = False
            unit = "ln value" if p.logarithmic else "range"
            reasons[i] = f"sd {total[i]:.2g} >= {max_sd:g} in {unit} with the step's share"
    return dataclasses.replace(
        result,
        sd_z=total,
        identified=identified,
        reasons=reasons,
        noise_sd_z=noise,
        step_shift_z=shift,
        half_step_s=float(half_step_s),
    )


def step_check(
    result: FitResult,
    machine: Callable[[np.ndarray], Candidate],
    predict: Callable[[list[Candidate]], Prediction],
    signals: Signals,
    half_step_s: float,
    *,
    step: float = 0.1,
    max_evaluations: int = 3,
    max_sd: float = 0.1,
    progress: Callable[[str, float], None] | None = None,
) -> FitResult:
    """:func:`half_step_refit` then :func:`with_step_bias`; its batched simulations and time counted in."""
    began = time.perf_counter()
    z_half, batches = half_step_refit(
        result, machine, predict, signals, step=step, max_evaluations=max_evaluations, progress=progress
    )
    checked = with_step_bias(result, z_half, half_step_s, max_sd=max_sd)
    return dataclasses.replace(
        checked,
        evaluations=result.evaluations + batches.evaluations,
        rigs=result.rigs + batches.rigs,
        wall_s=result.wall_s + time.perf_counter() - began,
    )
