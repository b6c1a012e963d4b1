"""Locations of the files that ship with the package (never the cwd)."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    # Installed wheel: hydromj/<name>; source checkout: <repo>/<name>.
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"hydromj data folder {name!r} not found next to {_PACKAGE}")


def assets_dir() -> Path:
    """Folder holding ``rig.xml``."""
    return _shipped("assets")


def tasks_dir() -> Path:
    """Folder holding the task configs ``<name>.yaml``."""
    return _shipped("tasks")


def rigs_dir() -> Path:
    """Folder holding the rig configs ``<name>.yaml``."""
    return _shipped("rigs")


def studies_dir() -> Path:
    """Folder holding the Monte Carlo study configs ``<name>.yaml``."""
    return _shipped("studies")


def rig_xml() -> Path:
    """Path of the dual-ram MJCF model."""
    return assets_dir() / "rig.xml"
