"""Checkpoints of learned SRV weights (``checkpoint.pt``) and ``init_from``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydromj.errors import ConfigError

CHECKPOINT_NAME = "checkpoint.pt"


def resolve_checkpoint(path: str | Path) -> Path:
    """A run folder or a ``.pt`` file -> the checkpoint file; FileNotFoundError if absent."""
    p = Path(path).expanduser()
    if p.is_dir():
        p = p / CHECKPOINT_NAME
    if not p.is_file():
        raise FileNotFoundError(
            f"init_from={path}: no checkpoint there (expected a run folder or a {CHECKPOINT_NAME} file)"
        )
    return p


def save_checkpoint(path: Path, weights: dict[str, Any], meta: dict[str, Any]) -> None:
    """Write weights ``(B, N, ...)`` (torch tensors) and metadata (sizes, task, seed)."""
    import torch  # start-up: torch (~1 s) only where a network is built

    torch.save({"weights": {k: v.detach().clone() for k, v in weights.items()}, "meta": meta}, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    import torch  # start-up: torch (~1 s) only where a network is built

    return torch.load(resolve_checkpoint(path), map_location="cpu", weights_only=True)


def check_compatible(
    path: str | Path, *, n_trials: int, n_rams: int, hidden_control: int, hidden_estimator: int
) -> None:
    """Raise :class:`~hydromj.errors.ConfigError` (one line, naming ``init_from``) unless ``path`` holds
    weights a run can start from.

    The weights must be ``(B, N, ...)`` for this run's N rams and hidden sizes,
    with B = 1 (broadcast to every trial) or B = ``n_trials``.
    """
    try:
        state = load_checkpoint(path)
        weights = state["weights"]
        shapes = {k: tuple(weights[k].shape) for k in ("w0", "w1", "v0", "v1")}
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many kinds for a file that is not a checkpoint
        raise ConfigError(f"init_from={path}: not a hydromj checkpoint ({type(exc).__name__})") from None
    expected = {
        "w0": (n_rams, hidden_control, 3),
        "w1": (n_rams, hidden_control + 1),
        "v0": (n_rams, hidden_estimator, 3),
        "v1": (n_rams, hidden_estimator + 1),
    }
    for key, shape in expected.items():
        if shapes[key][1:] != shape:
            raise ConfigError(
                f"init_from={path}: weights {key} are {shapes[key][1:]} per trial, this run needs {shape} "
                f"({n_rams} rams, learn.hidden_control={hidden_control}, learn.hidden_estimator={hidden_estimator})"
            )
    held = shapes["w0"][0]
    if held not in (1, n_trials):
        raise ConfigError(f"init_from={path}: holds {held} trials; use trials={held} or a one-trial checkpoint")
