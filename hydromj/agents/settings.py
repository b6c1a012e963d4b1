"""Constants of the SRV learner (torch-free, so configs can mirror them cheaply)."""

from __future__ import annotations

import dataclasses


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
