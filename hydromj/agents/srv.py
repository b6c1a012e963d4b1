"""Stochastic real-valued (SRV) reinforcement-learning networks, batched in torch.

One network pair per ram (paper Sec. 3, Fig. 3b), for B trials x N rams at once
(every weight tensor has leading dimensions ``(B, N)``; one code path for one or
many):

* control network: inputs (1, s F(t), s F(t - dt)) (s: ``input_scale``, 1/N by default), m logistic hidden units, linear
  output mu [mm] (Eq. 5);
* reinforcement estimator: same inputs, n logistic hidden units, logistic
  output r_hat (Eq. 6);
* action dx = K_n * N(mu, sigma) [m], sigma = lambda (1 - r_hat) [mm] (Eq. 4).

Learning from reinforcement r of the action chosen one period earlier, using the
forward pass from when it was chosen:

* output layer: Eq. 7, w1 += 0.5 sigma S{r - r_hat} (dx - mu) z, with the sign
  function S of Eq. 8;
* input layer: error backpropagation of the same SRV error S{r - r_hat}(dx - mu)
  through the control network, by torch autograd, rate 0.5;
* estimator: gradient descent on (r - r_hat)^2 / 2 by autograd, rate 0.5 (the
  delta rule dv = 0.5 (r - r_hat) d r_hat / dv).

Torch runs what is differentiated (both forward passes, the backward pass);
the sample, the errors and the weight updates run in numpy on views of the same
memory: the same IEEE operations, a fraction of a torch call's cost at these
sizes.

Randomness is per trial (a numpy ``SeedSequence((seed, trial))`` stream each),
so trial i gives the same result whatever batch it runs in.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch

from hydromj.agents.base import AgentContext, settings_of
from hydromj.agents.settings import SRVSettings

__all__ = ["SRVSettings", "SRVTeam"]

_NOISE_BLOCK = 1024  # learning instants of noise drawn at once per trial
_HIDDEN = ("w0", "v0")  # the hidden layers' weights, one row of 3 input weights per unit


def _copy_rams(destination: np.ndarray, source: np.ndarray, mask: np.ndarray) -> None:
    """Copy the ``(B, N, ...)`` weights of the rams where ``mask`` ``(B, N)`` is true."""
    np.copyto(destination, source, where=mask.reshape(mask.shape + (1,) * (destination.ndim - 2)))


class _Action(NamedTuple):
    """One action's forward pass, kept for the update that its reinforcement brings."""

    mu: torch.Tensor  # (B, N) control outputs [mm], in the graph
    r_hat: torch.Tensor  # (B, N) estimator outputs, in the graph
    mu_mm: np.ndarray  # their values
    r_hat_value: np.ndarray
    sigma: np.ndarray  # (B, N) exploration [mm] (Eq. 4)
    action_mm: np.ndarray  # (B, N) the sample dx / K_n [mm]


class SRVTeam:
    """SRV learners of N rams in each of B trials.

    Args:
      n_trials: B.
      n_rams: N.
      settings: network sizes and rates.
      seed: root seed; trial b draws from ``SeedSequence((seed, b + trial_offset))``.
      trial_offset: global index of this batch's first trial (for chunked studies).
    """

    def __init__(self, n_trials: int, n_rams: int, settings: SRVSettings, *, seed: int, trial_offset: int = 0) -> None:
        self.settings = settings
        self.n_trials = n_trials
        self.n_rams = n_rams
        self._rngs = [np.random.default_rng(np.random.SeedSequence((seed, trial_offset + b))) for b in range(n_trials)]
        m, n = settings.hidden_control, settings.hidden_estimator
        self.shapes = {"w0": (m, 3), "w1": (m + 1,), "v0": (n, 3), "v1": (n + 1,)}
        # The weights live in four tensors (what ``weights`` shows, checkpoints hold and the safety rule
        # copies); the hidden layers' stored input-major, (B, N, 3, m), so each unit's sum over its three
        # inputs runs along a contiguous row of units (a 3-term reduction along the last axis costs torch
        # several times more). Autograd differentiates six views of them (each output layer's weights and
        # bias apart, so the backward pass has no slice nodes to undo). The same numbers either way.
        storage = {
            k: torch.zeros((n_trials, n_rams) + (s[::-1] if k in _HIDDEN else s), dtype=torch.float64)
            for k, s in self.shapes.items()
        }
        self.weights = {k: v.transpose(-1, -2) if k in _HIDDEN else v for k, v in storage.items()}
        """``(B, N) + shapes[k]`` views of the weights (the hidden layers' as ``(m, 3)``), writable."""
        self._leaves = {
            "w0": storage["w0"][:],
            "w1": storage["w1"][..., :m],
            "w1_bias": storage["w1"][..., m],
            "v0": storage["v0"][:],
            "v1": storage["v1"][..., :n],
            "v1_bias": storage["v1"][..., n],
        }
        for leaf in self._leaves.values():
            leaf.requires_grad_(True)
        # The same memory as numpy arrays: what is not differentiated (exploration, the SRV error, the
        # weight updates) runs in numpy, whose calls cost a fraction of torch's at these sizes (the same
        # IEEE operations, so the same numbers).
        self._leaf_arrays = {k: v.detach().numpy() for k, v in self._leaves.items()}
        self._leaf_tensors = tuple(self._leaves.values())
        self._weight_arrays = {k: v.numpy() for k, v in self.weights.items()}
        self.reinitialize(np.ones((n_trials, n_rams), dtype=bool))
        self._noise = np.empty((n_trials, 0, n_rams))
        self._noise_pos = 0
        self._pending: _Action | None = None
        self.signals: dict[str, np.ndarray] = {}

    # ----------------------------------------------------------------- weights
    def reinitialize(self, mask: np.ndarray) -> None:
        """Draw fresh U[-a, a] weights for the rams where ``mask`` ``(B, N)`` is true."""
        a = self.settings.init_range
        with torch.no_grad():
            for b in np.flatnonzero(mask.any(axis=1)):
                rng = self._rngs[b]
                rows = torch.from_numpy(mask[b])
                for k, shape in self.shapes.items():
                    fresh = torch.from_numpy(rng.uniform(-a, a, size=(self.n_rams,) + shape))
                    self.weights[k][b][rows] = fresh[rows]
        self._pending = None

    def snapshot(self) -> dict[str, torch.Tensor]:
        """A copy of all weights."""
        return {k: v.detach().clone() for k, v in self.weights.items()}

    def restore(self, saved: dict[str, torch.Tensor], mask: np.ndarray) -> None:
        """Copy ``saved`` weights back for the rams where ``mask`` ``(B, N)`` is true."""
        for k, weights in self._weight_arrays.items():
            _copy_rams(weights, saved[k].detach().numpy(), mask)
        self._pending = None

    def keep_snapshot(self, saved: dict[str, torch.Tensor], mask: np.ndarray) -> None:
        """Overwrite ``saved`` with the current weights where ``mask`` is true."""
        for k, weights in self._weight_arrays.items():
            _copy_rams(saved[k].detach().numpy(), weights, mask)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Weights for a checkpoint."""
        return self.snapshot()

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        """Load weights of shape ``(B, N, ...)`` or ``(1, N, ...)`` (broadcast to every trial)."""
        for k, shape in self.shapes.items():
            value = state[k].to(torch.float64)
            if value.shape[1:] != (self.n_rams,) + shape:
                raise ValueError(
                    f"init_from: weight {k} has shape {tuple(value.shape)}, run needs (B, {self.n_rams}, {shape})"
                )
            if value.shape[0] not in (1, self.n_trials):
                raise ValueError(f"init_from: checkpoint holds {value.shape[0]} trials, run has trials={self.n_trials}")
            with torch.no_grad():
                self.weights[k][:] = value.expand_as(self.weights[k])
        self._pending = None

    # ----------------------------------------------------------------- acting
    def _next_noise(self) -> np.ndarray:
        if self._noise_pos >= self._noise.shape[1]:
            self._noise = np.stack([rng.standard_normal((_NOISE_BLOCK, self.n_rams)) for rng in self._rngs])
            self._noise_pos = 0
        out = self._noise[:, self._noise_pos]
        self._noise_pos += 1
        return out

    def act(self, force: np.ndarray, previous_force: np.ndarray, *, explore: bool = True) -> np.ndarray:
        """Choose each ram's correction from its local force history.

        Args:
          force: ``(B, N)`` F(t) each ram measures [N].
          previous_force: ``(B, N)`` F(t - dt) [N].
          explore: sample N(mu, sigma); if false, dx = mu.

        Returns:
          ``(B, N)`` trajectory corrections dx [m].
        """
        w = self._leaves
        inputs = np.empty(np.shape(force) + (3, 1))
        inputs[..., 0, 0] = 1.0
        np.multiply(force, self.settings.input_scale, out=inputs[..., 1, 0])
        np.multiply(previous_force, self.settings.input_scale, out=inputs[..., 2, 0])
        x = torch.from_numpy(inputs)  # (B, N, 3, 1): each input against its row of hidden-unit weights
        z = torch.sigmoid((w["w0"] * x).sum(-2))  # (B, N, m), Eq. 5 hidden layer
        mu = (w["w1"] * z).sum(-1) + w["w1_bias"]
        h = torch.sigmoid((w["v0"] * x).sum(-2))  # Eq. 6 hidden layer
        r_hat = torch.sigmoid((w["v1"] * h).sum(-1) + w["v1_bias"])
        mu_mm, r_hat_value = mu.detach().numpy(), r_hat.detach().numpy()  # fresh each action, never written
        sigma = self.settings.exploration_scale * (1.0 - r_hat_value)
        action_mm = mu_mm + sigma * self._next_noise() if explore else mu_mm.copy()
        self._pending = _Action(mu, r_hat, mu_mm, r_hat_value, sigma, action_mm)
        self.signals = {"mu_mm": mu_mm, "r_hat": r_hat_value, "sigma_mm": sigma}
        return self.settings.correction_gain * action_mm

    # ---------------------------------------------------------------- learning
    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Update all weights from the reinforcement of the last action.

        Args:
          reinforcement: ``(B, N)`` r received by each ram for its last action.
          mask: ``(B, N)``; rams where false are not updated.
        """
        if self._pending is None:
            return
        p = self._pending
        self._pending = None
        estimator_error = np.asarray(reinforcement, dtype=np.float64) - p.r_hat_value
        # Eq. 8's sign S{r - r_hat} (0 where r = r_hat, and where it is NaN, as torch.sign) times (dx - mu)
        srv_error = np.subtract(estimator_error > 0, estimator_error < 0, dtype=np.float64)
        srv_error *= p.action_mm - p.mu_mm
        if mask is not None and not mask.all():
            keep = mask.astype(np.float64)
            srv_error *= keep
            estimator_error *= keep
        # Ascend srv_error * mu for the control net, descend (r - r_hat)^2 / 2 for the estimator: the
        # gradients of that objective at mu and r_hat are srv_error and (r - r_hat), which are exactly
        # those of this surrogate (both held constant), so autograd back-propagates the same numbers
        # through fewer graph nodes (and without grad_outputs, whose shape check imports sympy: 0.3-0.4 s
        # of every process that learns).
        surrogate = (p.mu * torch.from_numpy(srv_error) + p.r_hat * torch.from_numpy(estimator_error)).sum()
        w = self._leaf_arrays
        grads = dict(zip(w, (g.numpy() for g in torch.autograd.grad(surrogate, self._leaf_tensors))))
        s = self.settings
        output_step = s.output_rate * p.sigma  # Eq. 7: the output layer's rate times sigma
        w["w1"] += output_step[..., None] * grads["w1"]
        w["w1_bias"] += output_step * grads["w1_bias"]
        w["w0"] += s.input_rate * grads["w0"]
        w["v0"] += s.estimator_rate * grads["v0"]
        w["v1"] += s.estimator_rate * grads["v1"]
        w["v1_bias"] += s.estimator_rate * grads["v1_bias"]


class SRVAgent:
    """The SRV team as an :class:`hydromj.agents.base.Agent` (and :class:`~hydromj.agents.base.Recoverable`).

    Each ram's networks see only its own force history (the observation's
    ``force`` and ``previous_force``); communication reaches them through the
    reinforcement (Eqs. 16-17), not as an input.

    Args:
      context: the run (``context.settings``: an :class:`SRVSettings`; ``seed``; ``init_from``: a checkpoint to
        start from).
    """

    def __init__(self, context: AgentContext) -> None:
        from hydromj.checkpoint import load_checkpoint  # start-up: torch only when weights are loaded

        self.team = SRVTeam(
            context.n_trials,
            context.n_rams,
            settings_of(context, SRVSettings),
            seed=int(context.seed),
            trial_offset=context.trial_offset,
        )
        if context.init_from:
            self.team.load_state_dict(load_checkpoint(context.init_from)["weights"])
        self.n_trials, self.n_rams = context.n_trials, context.n_rams

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """mu, r_hat and sigma of the last action, ``(B, N)`` each."""
        return self.team.signals

    def act(self, observation, *, explore: bool) -> np.ndarray:
        """``(B, N)`` corrections [m]: K_n N(mu, sigma) (or K_n mu without exploring)."""
        return self.team.act(observation.force, observation.previous_force, explore=explore)

    def learn(self, reinforcement: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Eqs. 7-9 and the estimator's delta rule."""
        self.team.learn(reinforcement, mask=mask)

    def state(self) -> dict[str, torch.Tensor]:
        """The weights (``checkpoint.pt``)."""
        return self.team.state_dict()

    def load_state(self, state: dict[str, torch.Tensor]) -> None:
        """Weights of an earlier run."""
        self.team.load_state_dict(state)

    def snapshot(self) -> dict[str, torch.Tensor]:
        """A copy of all weights (for the safety rules)."""
        return self.team.snapshot()

    def restore(self, saved: dict[str, torch.Tensor], mask: np.ndarray) -> None:
        """Weights of ``saved`` back for the rams in ``mask``."""
        self.team.restore(saved, mask)

    def keep_snapshot(self, saved: dict[str, torch.Tensor], mask: np.ndarray) -> None:
        """Overwrite ``saved`` with the current weights where ``mask``."""
        self.team.keep_snapshot(saved, mask)

    def reinitialize(self, mask: np.ndarray) -> None:
        """Fresh U[-a, a] weights for the rams in ``mask``."""
        self.team.reinitialize(mask)
