"""Learning-free comparators on the same rig, sensors and protocol as the SRV learners.

* :class:`POnlyAgent` (``agent=p_only``): no corrections; the P-control benchmark.
* :class:`AdmittanceAgent` (``agent=admittance``): classical decentralised
  force feedback on each ram's own load cell, dx_i = -s_i K_f H(s) F_i, with
  H(s) = 1 / (tau s + 1) discretised exactly at the learning period, and s_i
  the sign of dF_i / dx_i (identified once on the rig, see
  :func:`cell_sensitivity`). K_f and tau are ``admittance.gain`` and
  ``admittance.time_constant_s``; their defaults come from the tuning procedure
  of ``docs/compare.md`` (a grid on seeds not used for evaluation).
* :class:`OracleAgent` (``agent=oracle``): a centralised controller that knows
  every ram's servo tracking error e_i = x^d_i + dx_i - x_i and applies the
  minimum-norm correction that cancels the object's internal force,
  dx* = e - mean(e) (with the rams' lags fixed, the rod ends then keep the
  planned distances: D (x^d + dx - e) = D x^d since D dx = D e). The upper
  bound of what coordination can do with these servo loops.
"""

from __future__ import annotations

import math

import numpy as np

from hydromj.agents.base import AgentContext, FixedAgent, Observation, settings_of
from hydromj.agents.settings import AdmittanceSettings

MAX_CORRECTION_M = 0.05
"""The admittance law's corrections are clipped to +/- this [m] (the envs' nominal action bound)."""
IDENTIFICATION_STEP_M = 5e-4
"""Correction used to identify dF_i / dx_i [m] (small: the rig stays linear)."""
IDENTIFICATION_S = 1.0
"""How long the identification correction is held [s] (10 time constants of the servo loops, ~0.1 s each)."""


class POnlyAgent(FixedAgent):
    """No corrections: the servo loops alone (the paper's benchmark)."""

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:  # noqa: ARG002
        """Zero corrections ``(B, N)``."""
        return np.zeros_like(observation.force)


def cell_sensitivity(context: AgentContext) -> np.ndarray:
    """``(N,)`` dF_i / dx_i [N/m]: how each ram's load-cell reading responds to its own correction.

    Measured on the rig itself through ``context.respond``: N + 1 copies of the
    rig run the task's P-only start for :data:`IDENTIFICATION_S` with copy
    i + 1 holding a correction of :data:`IDENTIFICATION_STEP_M` on ram i only;
    the difference of ram i's reading from copy 0's, over the step, is the
    sensitivity. Its sign tells the admittance law which way relieves the
    force; its size is about the object's stiffness (one spring at an end of a
    chain, two inside).
    """
    if context.respond is None:
        raise ValueError("agent=admittance: identifies the rig, so its context needs respond (the run loop gives it)")
    n = context.n_rams
    correction = np.zeros((n + 1, n))
    correction[np.arange(1, n + 1), np.arange(n)] = IDENTIFICATION_STEP_M
    force = context.respond(correction, IDENTIFICATION_S)
    return (force[np.arange(1, n + 1), np.arange(n)] - force[0]) / IDENTIFICATION_STEP_M


class AdmittanceAgent(FixedAgent):
    """dx_i = -s_i K_f H(s) F_i on each ram's own load cell (no communication, nothing learned).

    Args:
      context: the run (``context.settings``: an :class:`AdmittanceSettings`, K_f [m/N] and tau [s]).
      sensitivity: ``(N,)`` dF_i / dx_i [N/m] (default: :func:`cell_sensitivity` of the rig).
    """

    def __init__(self, context: AgentContext, sensitivity: np.ndarray | None = None) -> None:
        super().__init__(context)
        settings = settings_of(context, AdmittanceSettings)
        self.gain = float(settings.gain)
        tau = float(settings.time_constant_s)
        self.pole = math.exp(-context.period_s / tau) if tau > 0 else 0.0
        measured = cell_sensitivity(context) if sensitivity is None else np.asarray(sensitivity, dtype=np.float64)
        if not np.all(np.abs(measured) > 0):
            raise ValueError(f"agent=admittance: a ram's load cell does not respond to its correction ({measured} N/m)")
        self.direction = np.sign(measured)
        self.filtered = np.zeros((context.n_trials, context.n_rams))

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:  # noqa: ARG002
        """``(B, N)`` corrections [m] from each ram's filtered force."""
        self.filtered = self.pole * self.filtered + (1.0 - self.pole) * observation.force
        self.signals = {"filtered_force_N": self.filtered.copy()}
        return np.clip(-self.direction * self.gain * self.filtered, -MAX_CORRECTION_M, MAX_CORRECTION_M)


class OracleAgent(FixedAgent):
    """Centralised: dx = e - mean(e) over the rams, e the servo tracking errors (every ram's, every instant)."""

    def act(self, observation: Observation, *, explore: bool) -> np.ndarray:  # noqa: ARG002
        """``(B, N)`` the minimum-norm corrections [m] that keep the planned distances."""
        error = observation.actuator_error
        return error - error.mean(axis=1, keepdims=True)
