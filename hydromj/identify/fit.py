"""The fit: a batched screen of the bounds, then bounded Gauss-Newton with a batched Jacobian.

The loss is, per signal s (positions, load cells, pressures: those logged and
chosen), the mean square of (prediction - recording) / sigma_s over its samples
and channels, summed over the signals: each residual in units of that sensor's
noise (``identify.sigma_*``, physical units), each signal counting equally
however densely it was sampled. It is minimised over z, the parameters'
coordinates (:class:`~hydromj.identify.parameters.FreeParameter`):

1. *screen*: a scrambled Sobol sample of ``identify.population`` points of the
   box, and the start, simulated as one batch of rigs; the best is the start
   of step 2;
2. *refine*: scipy's trust-region-reflective ``least_squares`` within the
   bounds, each evaluation one batch of 2P + 1 rigs (the point and a central
   difference along every coordinate), so the Jacobian costs one batched run.
   The difference step is wide (``identify.step``, 0.1 in z: +/- 10 %): the
   encoders' quantisation inside the P loops makes the response jump at fine
   parameter changes, and a 1 % difference measured a derivative 2-6 times
   too steep there, whose Gauss-Newton steps fell 8 times short. It stays
   centred on the point, narrowing near a bound.

Uncertainty: the sandwich covariance A^-1 (sum_s q_s tau_s J_s^T J_s) A^-1 of
the weighted least-squares estimate, A = J^T J, with q_s each signal's residual
variance and tau_s its residuals' integrated autocorrelation time in samples
(correlated residuals carry less information than their count suggests).
A direction A cannot see (an eigenvalue below 1e-9 of the largest) leaves the
parameters on it without a standard deviation; a parameter is *identified*
when its standard deviation in z is below ``identify.max_sd`` and it is not
at a bound.

The physics step's share (:func:`~hydromj.identify.step_share.step_check`): the fit's point refit by the
same replay at half the step; twice each parameter's move (first order) is
added to its standard deviation, and one that moves well beyond its noise is
flagged *step-sensitive* (:func:`~hydromj.identify.step_share.with_step_bias`).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hydromj.identify.parameters import Candidate, FreeParameter
from hydromj.identify.replay import Prediction

RANK_TOLERANCE = 1e-9
"""Eigenvalues of J^T J below this fraction of the largest are directions the recording does not see."""
MIN_STEP = 0.05
"""The Jacobian's step shrinks towards a bound down to this fraction of ``identify.step`` (then one-sided)."""
BLIND_RISE = 0.01
"""A direction along which the loss rises by less than this fraction of the fit's loss at 3 alpha is not seen."""
CORRELATED = 0.95
"""|correlation| above this is reported as a pair the recording does not tell apart."""
STEP_BIAS_FACTOR = 2.0
"""A parameter's bias from the physics step h, theta(h) - theta(0), over its move from h to h / 2,
theta(h) - theta(h / 2): 1 / (1 - 2^-p) for an error of order p in the step, 2 for first order (4/3 for second).
First order is assumed although the coupled loop converges at second order (``docs/modelling.md``: 4/3 would do
there): parts of a machine stay first order (a tendon's damping, MuJoCo's soft end stops and friction-loss
constraints), and for a second-order error the factor 2 overstates the bias 1.5 times, on the safe side."""
BATCH_BYTES = 3.0e8
"""Most bytes of predictions and residuals one batched simulation holds at once (more rigs: run in turns)."""
AT_BOUND = 0.01
"""A fitted coordinate within this fraction of its bounds' range (in the fit's coordinates) is at a bound."""


@dataclasses.dataclass(frozen=True)
class Signals:
    """The recorded signals a fit compares: name -> ``(samples, channels)`` values and sigma [their unit]."""

    observed: dict[str, np.ndarray]
    sigma: dict[str, float]

    def residuals(self, prediction: Prediction) -> np.ndarray:
        """``(B, m)`` weighted residuals of every candidate (sum of squares = the loss), written in place (no
        temporaries of their size)."""
        out = np.empty((prediction.diverged.size, self.size))
        for (name, values), where in zip(self.observed.items(), self.slices().values()):
            if values.size == 0:  # a signal with no sample compared: no residuals
                continue
            view = out[:, where].reshape(out.shape[0], *values.shape)
            assert np.shares_memory(view, out)  # a view: the columns of one signal are contiguous per row
            np.subtract(prediction.signal(name), values[None], out=view)
            view /= self.sigma[name] * math.sqrt(values.size)
        return out

    @property
    def size(self) -> int:
        """Residuals a candidate has (every sample's every channel)."""
        return int(sum(values.size for values in self.observed.values()))

    def slices(self) -> dict[str, slice]:
        """Where each signal's residuals lie in a residual vector."""
        out, start = {}, 0
        for name, values in self.observed.items():
            out[name] = slice(start, start + values.size)
            start += values.size
        return out

    def rms(self, prediction: Prediction, b: int = 0) -> dict[str, float]:
        """Each signal's rms error of candidate ``b`` [its unit]."""
        return {
            name: float(np.sqrt(np.mean((prediction.signal(name)[b] - values) ** 2)))
            for name, values in self.observed.items()
        }


@dataclasses.dataclass
class FitResult:
    """What a fit found.

    Attributes:
      free: the fitted parameters.
      start, value: their start and fitted values.
      sd_z: standard deviation of each coordinate (inf: not seen by the recording).
      correlation: ``(P, P)`` (nan where a standard deviation is inf).
      identified: per parameter, and ``reasons`` why not.
      loss_start, loss: the loss at the start and at the fit.
      evaluations: batched simulations run; rigs: rigs simulated in all.
      wall_s: seconds.
      converged: the refinement met its tolerances (False: stopped at ``max_evaluations``).
      history: the best loss after each batched simulation of the screen and the refinement.
      direction_ratio: per eigen-direction of J^T J (weakest first), the simulated rise of the loss over the
        rise J predicts (:func:`direction_check`; below 1 the variance along it was divided by it, 0: not seen).
      noise_sd_z: the noise's share of ``sd_z`` (the sandwich, checked by simulation); ``sd_z`` adds the step's
        (:func:`~hydromj.identify.step_share.with_step_bias`; empty: the step not checked, ``sd_z`` is the
        noise's alone).
      step_shift_z: theta(h) - theta(h / 2) in z, the fit's point refit at half the physics step (empty: not checked).
      half_step_s: that half step h / 2 [s] (nan: not checked).
    """

    free: tuple[FreeParameter, ...]
    start: np.ndarray
    value: np.ndarray
    sd_z: np.ndarray
    correlation: np.ndarray
    identified: np.ndarray
    reasons: list[str]
    loss_start: float
    loss: float
    evaluations: int
    rigs: int
    wall_s: float
    history: list[float]
    converged: bool = True
    direction_ratio: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    noise_sd_z: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    step_shift_z: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    half_step_s: float = math.nan

    def interval(self, i: int, width: float = 1.96) -> tuple[float, float]:
        """A ~95 % interval of parameter ``i`` (its coordinate +/- 1.96 sd, back in its unit)."""
        p, z = self.free[i], float(self.free[i].to_z(self.value[i]))
        if not math.isfinite(self.sd_z[i]):
            return (math.nan, math.nan)
        lo, hi = z - width * self.sd_z[i], z + width * self.sd_z[i]
        if p.logarithmic:
            return (math.exp(lo), math.exp(hi))
        scale = p.upper - p.lower
        return (lo * scale, hi * scale)

    def sd(self, i: int) -> float:
        """Standard deviation of parameter ``i`` in its own unit (first order)."""
        return self._in_unit(i, float(self.sd_z[i]))

    def _in_unit(self, i: int, dz: float) -> float:
        """A spread ``dz`` of coordinate ``i`` in the parameter's unit (first order)."""
        p = self.free[i]
        return float(dz * (self.value[i] if p.logarithmic else p.upper - p.lower))

    def step_rows(self, i: int) -> dict[str, float]:
        """Parameter ``i``'s discretisation columns: its noise sd, its value refit at ``half_step_s`` and the
        step's bias estimate (``STEP_BIAS_FACTOR`` times the move) [its unit]; nan where the step was not
        checked."""
        if self.step_shift_z.size == 0:
            return {"noise_sd": self.sd(i), "value_half_step": math.nan, "step_bias": math.nan}
        p, shift = self.free[i], float(self.step_shift_z[i])
        return {
            "noise_sd": self._in_unit(i, float(self.noise_sd_z[i])),
            "value_half_step": float(p.from_z(p.to_z(self.value[i]) - shift)),
            "step_bias": self._in_unit(i, STEP_BIAS_FACTOR * shift),
        }

    def table(self) -> list[dict[str, Any]]:
        """One row per parameter: key, start, value, sd, interval, identified, reason."""
        rows = []
        for i, p in enumerate(self.free):
            lo, hi = self.interval(i)
            rows.append(
                {
                    "key": p.key,
                    "start": float(self.start[i]),
                    "value": float(self.value[i]),
                    "sd": self.sd(i),
                    "relative_sd": float(self.sd(i) / abs(self.value[i])) if self.value[i] else math.nan,
                    "ci95": [lo, hi],
                    "bounds": [p.lower, p.upper],
                    "identified": bool(self.identified[i]),
                    "reason": self.reasons[i],
                    **self.step_rows(i),
                }
            )
        return rows


def autocorrelation_time(series: np.ndarray) -> float:
    """Integrated autocorrelation time [samples] of a residual series ``(n,)``: 1 + 2 sum rho_k, up to its first
    drop below 0.05 (1 for white residuals)."""
    x = np.asarray(series, dtype=np.float64) - np.mean(series)
    n = x.size
    var = float(x @ x)
    if n < 4 or var == 0.0:
        return 1.0
    spectrum = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[: n // 4] / var
    below = np.flatnonzero(acf[1:] < 0.05)
    last = int(below[0]) if below.size else acf.size - 1
    return float(max(1.0, 1.0 + 2.0 * acf[1 : last + 1].sum()))


def covariance(jacobian: np.ndarray, residual: np.ndarray, signals: Signals) -> tuple[np.ndarray, np.ndarray]:
    """``(covariance (P, P) of z, seen (P,))``: the sandwich estimate (module docstring); ``seen`` False for a
    parameter on a direction the recording does not see (its row and column of the covariance inf)."""
    a = jacobian.T @ jacobian
    eigenvalues, vectors = np.linalg.eigh(a)
    blind = eigenvalues < RANK_TOLERANCE * max(float(eigenvalues.max()), 1e-300)
    seen = ~(np.abs(vectors[:, blind]) > 0.1).any(axis=1)
    inverse = (vectors[:, ~blind] / eigenvalues[~blind]) @ vectors[:, ~blind].T
    meat = np.zeros_like(a)
    for name, where in signals.slices().items():
        r, j = residual[where], jacobian[where]
        channels = signals.observed[name].shape[1]
        per_channel = r.reshape(-1, channels)
        tau = float(np.mean([autocorrelation_time(per_channel[:, c]) for c in range(channels)]))
        q = float(np.mean(r**2))
        meat += q * tau * (j.T @ j)
    cov = inverse @ meat @ inverse
    cov[~seen, :] = np.inf
    cov[:, ~seen] = np.inf
    return cov, seen


def direction_check(
    jac: np.ndarray,
    cov: np.ndarray,
    z_fit: np.ndarray,
    loss_fit: float,
    low: np.ndarray,
    high: np.ndarray,
    losses: Callable[[np.ndarray], np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """The covariance with each of J^T J's eigen-directions checked by simulation: ``(covariance, ratios)``.

    Along eigen-direction v_k (eigenvalue lambda_k) the fit's point is moved by
    +/- alpha and +/- 3 alpha, with lambda_k alpha^2 the fit's own loss (alpha at
    most 0.15; one batch of 4P rigs). Where J is right the loss rises quadratically, by lambda_k alpha^2
    and 9 times that. A rough response (the encoders' quantisation switching
    counts) can give J a slope along a direction the recording does not see at
    all (two parameters entering only as a product): there the loss rises by
    only the jitter of the counts. A direction along which the loss rises by less
    than ``BLIND_RISE`` of the fit's loss even at 3 alpha is not seen (its
    parameters' variances infinite); one that rises less than J predicts at
    alpha has its variance divided by the ratio (a loss that grows slower than
    quadratically farther out, as ln(bulk modulus) does, is not penalised).
    Returns the ratios (simulated over predicted rise at alpha; about 1 where J
    holds, 0 for a direction not seen).
    """
    n = z_fit.size
    eigenvalues, vectors = np.linalg.eigh(jac.T @ jac)
    points, moves = [], []
    target = max(loss_fit, 1e-6)  # a rise as large as the fit's own loss: well above the response's jitter
    for k in range(n):
        v = vectors[:, k]
        alpha = float(np.clip(math.sqrt(target / eigenvalues[k]), 1e-3, 0.15)) if eigenvalues[k] > 0 else 0.15
        for scale in (1.0, 3.0):
            for sign in (1.0, -1.0):
                d = sign * scale * alpha * v
                with np.errstate(divide="ignore", invalid="ignore"):
                    room = np.where(d > 0, (high - z_fit) / d, np.where(d < 0, (low - z_fit) / d, np.inf))
                fraction = float(min(1.0, room.min()))
                points.append(z_fit + fraction * d)
                moves.append(fraction * scale * alpha)
    rise = (losses(np.array(points)) - loss_fit).reshape(n, 2, 2).sum(axis=2)  # (direction, near / far)
    moved = (np.array(moves) ** 2).reshape(n, 2, 2).sum(axis=2)
    ratios = np.ones(n)
    out = cov.copy()
    for k in range(n):
        v = vectors[:, k]
        predicted = moved[k] * eigenvalues[k]
        if predicted[1] <= 0:
            continue
        seen = rise[k, 1] > BLIND_RISE * target
        ratios[k] = float(rise[k, 0] / predicted[0]) if seen and rise[k, 0] > 0 else 0.0
        if ratios[k] <= 0.0:
            blind = np.abs(v) > 0.1
            out[blind, :] = np.inf
            out[:, blind] = np.inf
        elif ratios[k] < 1.0:
            out = out + (1.0 / ratios[k] - 1.0) * float(v @ cov @ v) * np.outer(v, v)
    return out, ratios


def z_box(free: Sequence[FreeParameter]) -> tuple[np.ndarray, np.ndarray]:
    """The bounds of ``free`` in the fit's coordinates: ``(lower (P,), upper (P,))``."""
    return np.array([p.z_bounds[0] for p in free]), np.array([p.z_bounds[1] for p in free])


class Batches:
    """Points z of the fit's coordinates -> one batched simulation: each point's weighted residuals and loss.

    Counts the batched simulations (``evaluations``) and rigs, and keeps the best loss of each (``history``,
    not the direction check's, whose points are moved off the fit on purpose).
    """

    def __init__(
        self,
        free: Sequence[FreeParameter],
        machine: Callable[[np.ndarray], Candidate],
        predict: Callable[[list[Candidate]], Prediction],
        signals: Signals,
        progress: Callable[[str, float], None] | None = None,
    ) -> None:
        self.free = tuple(free)
        self.machine, self.predict, self.signals, self.progress = machine, predict, signals, progress
        self.evaluations = 0
        self.rigs = 0
        self.history: list[float] = []

    def values(self, z: np.ndarray) -> np.ndarray:
        """The parameters' values (their units) at coordinates ``z`` ``(P,)``."""
        return np.array([float(p.from_z(v)) for p, v in zip(self.free, z)])

    def __call__(self, points: np.ndarray, stage: str) -> tuple[np.ndarray, np.ndarray]:
        """``(residuals (B, m), losses (B,))`` of ``points`` ``(B, P)``; ``stage`` names it for ``progress``.

        Simulated in turns of at most ``BATCH_BYTES`` of predictions and residuals; the screen and the
        direction check keep only the losses (their residuals are ``(B, 0)``: a long recording's residuals
        of 33 rigs are GBs).
        """
        machines = [self.machine(self.values(z)) for z in points]
        size = max(1, int(BATCH_BYTES // (16 * max(1, self.signals.size))))
        parts, losses = [], []
        for first in range(0, len(machines), size):
            prediction = self.predict(machines[first : first + size])
            r = self.signals.residuals(prediction)
            r[prediction.diverged] = 1e3  # a machine that blows up explains nothing
            del prediction
            losses.append(np.einsum("ij,ij->i", r, r))
            if stage not in ("screen", "check"):
                parts.append(r)
        r = (parts[0] if len(parts) == 1 else np.concatenate(parts)) if parts else np.zeros((len(machines), 0))
        self.evaluations += 1
        self.rigs += len(points)
        loss = np.concatenate(losses)
        if stage != "check":  # the direction check's points are moved off the fit on purpose
            self.history.append(float(loss.min()))
        if self.progress is not None:
            self.progress(stage, float(loss.min()))
        return r, loss


def refine(
    evaluate: Batches,
    z0: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    *,
    step: float,
    max_evaluations: int,
    stage: str = "refine",
) -> tuple[Any, Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]]:
    """Bounded Gauss-Newton from ``z0``: ``(scipy's OptimizeResult, stencil)``.

    scipy's trust-region-reflective ``least_squares`` within ``[low, high]``, each evaluation one batch of
    2P + 1 rigs (``stencil(z)``: the residuals at z and the central-difference Jacobian, step ``step`` in z,
    narrower near a bound; the last one cached).
    """
    from scipy.optimize import least_squares  # start-up: scipy only when fitting

    n_params = z0.size
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def stencil(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = z.tobytes()
        if key not in cache:
            # Centred on z always (a lopsided stencil at a bound measures the slope somewhere else, which
            # breaks the exact degeneracy of parameters that enter only as a product); narrower near a bound.
            room = np.minimum(z - low, high - z)
            h = np.minimum(step, np.maximum(room, MIN_STEP * step))
            plus = np.minimum(z + h, high)
            minus = np.maximum(z - h, low)
            points = np.vstack([z, z + np.diag(plus - z), z + np.diag(minus - z)])
            r, _ = evaluate(points, stage)
            jac = (r[1 : 1 + n_params] - r[1 + n_params :]).T / (plus - minus)
            cache.clear()
            cache[key] = (r[0], jac)
        return cache[key]

    solution = least_squares(
        lambda z: stencil(z)[0],
        np.clip(z0, low, high),
        jac=lambda z: stencil(z)[1],
        bounds=(low, high),
        method="trf",
        max_nfev=max_evaluations,
        x_scale="jac",
        xtol=1e-4,
        ftol=1e-6,
        gtol=1e-8,
    )
    return solution, stencil


def fit(
    free: Sequence[FreeParameter],
    machine: Callable[[np.ndarray], Candidate],
    predict: Callable[[list[Candidate]], Prediction],
    signals: Signals,
    *,
    population: int = 24,
    max_evaluations: int = 30,
    step: float = 0.1,
    max_sd: float = 0.1,
    seed: int = 0,
    progress: Callable[[str, float], None] | None = None,
) -> FitResult:
    """Fit ``free`` so that ``predict`` of the machine matches ``signals`` (module docstring).

    Args:
      free: the parameters, with bounds and start values.
      machine: values ``(P,)`` in their units -> the candidate machine.
      predict: a batch of candidates -> their prediction (one batched simulation).
      signals: the recorded signals and their sigmas.
      population: screen points (0: start the refinement at the start values).
      max_evaluations: most batched evaluations of the refinement.
      step: central-difference step in z.
      max_sd: a parameter is identified when its sd in z is below this (not at a bound, the fit converged).
      seed: the screen's Sobol scramble.
      progress: called with (stage, loss) after every batched evaluation.
    """
    from scipy.stats import qmc  # start-up: scipy only when fitting

    began = time.perf_counter()
    free = tuple(free)
    n_params = len(free)
    low, high = z_box(free)
    z_start = np.array([float(p.to_z(p.start)) for p in free])
    evaluate = Batches(free, machine, predict, signals, progress)
    to_values = evaluate.values

    z0 = z_start
    if population > 0:
        with warnings.catch_warnings():  # balance needs a power of 2 (the default 32 is one)
            warnings.simplefilter("ignore", UserWarning)
            sobol = qmc.Sobol(n_params, scramble=True, seed=seed).random(population)
        points = np.vstack([z_start, low + sobol * (high - low)])
        _, losses = evaluate(points, "screen")
        loss_start = float(losses[0])
        z0 = points[int(np.argmin(losses))]
    else:
        loss_start = float("nan")
    solution, stencil = refine(evaluate, z0, low, high, step=step, max_evaluations=max_evaluations)
    z_fit = solution.x
    residual, jac = stencil(z_fit)
    if math.isnan(loss_start):
        loss_start = float((stencil(z_start)[0] ** 2).sum())
    cov, seen = covariance(jac, residual, signals)
    loss_fit = float((residual**2).sum())
    finite = np.isfinite(cov).all()
    if finite:
        cov, ratio = direction_check(jac, cov, z_fit, loss_fit, low, high, lambda p: evaluate(p, "check")[1])
    else:
        ratio = np.full(n_params, np.nan)
    seen = seen & np.isfinite(np.diag(cov))
    sd_z = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = cov / np.outer(sd_z, sd_z)
    correlation[~seen, :] = np.nan
    correlation[:, ~seen] = np.nan
    identified = np.zeros(n_params, dtype=bool)
    reasons = []
    at_bounds = np.minimum(z_fit - low, high - z_fit) <= AT_BOUND * (high - low)
    for i, p in enumerate(free):
        partners = [free[j].key for j in range(n_params) if j != i and abs(correlation[i, j]) > CORRELATED]
        at_bound = bool(at_bounds[i])
        # Tied to a parameter stopped at its bound, a value holds only for that bound (which the parameter may
        # lie beyond): its sd, computed as if the bound were the value, says nothing of that.
        pinned = [j for j in range(n_params) if j != i and at_bounds[j] and abs(correlation[i, j]) > CORRELATED]
        if solution.status <= 0:
            reasons.append(f"the fit stopped at {max_evaluations} evaluations before converging")
        elif not seen[i]:
            blind = [free[j].key for j in range(n_params) if j != i and not seen[j]]
            reasons.append("not seen by the recording" + (f" (only together with {', '.join(blind)})" if blind else ""))
        elif at_bound:
            reasons.append("at a bound")
        elif pinned:
            ties = ", ".join(f"{free[j].key} ({correlation[i, j]:+.2f})" for j in pinned)
            reasons.append(f"correlated with {ties} at a bound: the value holds only for that bound")
        elif sd_z[i] >= max_sd:
            reasons.append(
                f"sd {sd_z[i]:.2g} >= {max_sd:g} in {'ln value' if p.logarithmic else 'range'}"
                + (f"; correlated with {', '.join(partners)}" if partners else "")
            )
        else:
            identified[i] = True
            reasons.append("")
    return FitResult(
        free=free,
        start=to_values(z_start),
        value=to_values(z_fit),
        sd_z=sd_z,
        correlation=correlation,
        identified=identified,
        reasons=reasons,
        loss_start=loss_start,
        loss=loss_fit,
        evaluations=evaluate.evaluations,
        rigs=evaluate.rigs,
        wall_s=time.perf_counter() - began,
        history=evaluate.history,
        converged=bool(solution.status > 0),
        direction_ratio=ratio,
    )
