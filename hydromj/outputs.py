"""Writing a run's results: complete or not at all.

Everything goes to a hidden sibling folder first and is renamed into place at
the end, so an interrupted or failed run never leaves a folder that looks done.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """Numpy arrays/scalars -> lists/floats; NaN -> None (valid JSON)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def per_trial(value: Any, n_trials: int) -> Any:
    """A per-rig array ``(B,)`` or ``(B, N)``: for one trial its scalar (or its N values), else a list over trials."""
    if isinstance(value, np.ndarray):
        if n_trials == 1 and value.ndim >= 1 and value.shape[0] == 1:
            return value[0].item() if value.ndim == 1 else value[0].tolist()
        return value.tolist()
    return value


def write_json(path: Path, payload: Any) -> None:
    """Write JSON (numpy-aware, NaN as null)."""
    path.write_text(json.dumps(to_jsonable(payload), indent=2) + "\n")


def raise_on_file_size_limit() -> None:
    """Make a file-size limit (``ulimit -f``) an ``OSError`` (EFBIG) at the write instead of a killed process.

    The default action of SIGXFSZ terminates the process mid-write; ignored,
    the write fails and the entry point reports one line while the staged
    results are discarded and earlier ones survive.
    """
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def check_outdir(outdir: Path, key: str = "outdir") -> None:
    """Raise ``ValueError`` (one line naming ``key``) unless results can be staged next to ``outdir``."""
    parent = Path(outdir).expanduser().resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        probe = Path(tempfile.mkdtemp(prefix=f".{Path(outdir).name}.probe-", dir=parent))
        probe.rmdir()
    except OSError as exc:
        raise ValueError(f"{key}={outdir}: cannot write there ({exc.strerror or exc})") from None
    if Path(outdir).exists() and not Path(outdir).is_dir():
        raise ValueError(f"{key}={outdir}: exists and is not a folder")


def prepare_outdir(outdir: Path) -> bool:
    """An entry point's start of writing: file-size limits as errors, ``outdir`` checked (one line on failure).

    Returns False (after printing ``error: ...`` on stderr) if results cannot
    be written there; the caller then exits with status 2.
    """

    raise_on_file_size_limit()
    try:
        check_outdir(outdir)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return False
    return True


@contextlib.contextmanager
def staged_directory(outdir: Path) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``outdir`` only on success."""
    outdir = outdir.resolve()
    outdir.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.partial-", dir=outdir.parent))
    stage.chmod(0o755)  # mkdtemp makes it private; results are for everyone
    try:
        yield stage
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    if outdir.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-", dir=outdir.parent))
        os.replace(outdir, old / "x")
        os.replace(stage, outdir)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, outdir)
