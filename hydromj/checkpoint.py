"""Checkpoints of learned SRV weights (``checkpoint.pt``) and ``init_from``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

CHECKPOINT_NAME = "checkpoint.pt"


def resolve_checkpoint(path: str | Path) -> Path:
    """A run folder or a ``.pt`` file -> the checkpoint file; FileNotFoundError if absent."""
    p = Path(path).expanduser()
    if p.is_dir():
        p = p / CHECKPOINT_NAME
    if not p.is_file():
        raise FileNotFoundError(f"init_from={path}: no checkpoint there (expected a run folder or a {CHECKPOINT_NAME} file)")
    return p


def save_checkpoint(path: Path, weights: dict[str, Any], meta: dict[str, Any]) -> None:
    """Write weights ``(B, N, ...)`` (torch tensors) and metadata (sizes, task, seed)."""
    import torch

    torch.save({"weights": {k: v.detach().clone() for k, v in weights.items()}, "meta": meta}, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    import torch

    return torch.load(resolve_checkpoint(path), map_location="cpu", weights_only=True)
