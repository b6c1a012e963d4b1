"""Typed settings of the agents (torch-free, so the config schema mirrors them cheaply).

An agent is built from these and from callables in its
:class:`hydromj.agents.base.AgentContext`, never from the run config itself.
"""

from __future__ import annotations

import dataclasses
import math

from hydromj.errors import ConfigError

MAX_HIDDEN = 1000
"""Most neurons in a hidden layer of the SRV networks (the paper's sweep goes to 24)."""


@dataclasses.dataclass(frozen=True)
class SRVSettings:
    """Constants of the SRV learner (all are config values; paper defaults)."""

    hidden_control: int = 10
    """m, hidden units of the control network (Sec. 4.1: 10)."""
    hidden_estimator: int = 10
    """n, hidden units of the reinforcement estimator (Sec. 4.1: 10)."""
    exploration_scale: float = 1.0
    """lambda [mm] of Eq. 4, sigma = lambda (1 - r_hat) (Sec. 4.1: 1 mm)."""
    correction_gain: float = 1e-3
    """K_n [m/mm] (Sec. 3)."""
    output_rate: float = 0.5
    """Factor of sigma in Eq. 7 (0.5)."""
    input_rate: float = 0.5
    """Backpropagation rate of the control network's input layer (Sec. 3: 0.5)."""
    estimator_rate: float = 0.5
    """Gradient-descent rate of the estimator (Sec. 3: 0.5)."""
    init_range: float = 0.5
    """Weights start U[-init_range, init_range] (Sec. 4.2: [-0.5, 0.5])."""
    input_scale: float = 1.0
    """[1/N]: the networks' force inputs are input_scale * F. 1: newtons, as in the paper's simulations
    (forces of tens of N then saturate the logistic hidden units, so the learned map is nearly a relay);
    a rig whose computers read the load cell in other units (volts, ADC counts) sees a different scale."""

    def validate(self, prefix: str = "learn") -> None:
        """Raise :class:`~hydromj.errors.ConfigError` naming the first value the networks cannot use."""
        for name in ("hidden_control", "hidden_estimator"):
            if not 1 <= getattr(self, name) <= MAX_HIDDEN:
                raise ConfigError(f"{prefix}.{name}={getattr(self, name)}: must be an integer in [1, {MAX_HIDDEN}]")
        for name in ("exploration_scale", "correction_gain", "input_scale"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"{prefix}.{name}={getattr(self, name)}: must be a number > 0")
        for name in ("output_rate", "input_rate", "estimator_rate", "init_range"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ConfigError(f"{prefix}.{name}={getattr(self, name)}: must be a number >= 0")


@dataclasses.dataclass(frozen=True)
class AdmittanceSettings:
    """The admittance comparator (``agent=admittance``): dx_i = -s_i K_f F_i / (tau s + 1) on ram i's own cell."""

    gain: float = 0.0256
    """K_f [m/N] (tuned by ``scripts/tune_admittance.py`` on seed 1000: the best with a gain margin of 2)."""
    time_constant_s: float = 0.1
    """tau [s] of the first-order force filter (0: no filter; tuned with the gain)."""

    def validate(self, prefix: str = "admittance") -> None:
        """Raise :class:`~hydromj.errors.ConfigError` naming a gain or time constant that is negative or not finite."""
        if not (math.isfinite(self.gain) and self.gain >= 0):
            raise ConfigError(f"{prefix}.gain={self.gain}: must be a finite number >= 0 [m/N]")
        if not (math.isfinite(self.time_constant_s) and self.time_constant_s >= 0):
            raise ConfigError(f"{prefix}.time_constant_s={self.time_constant_s}: must be a finite number >= 0 [s]")
