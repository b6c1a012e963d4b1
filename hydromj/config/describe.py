"""Every key of an app with its default and meaning, as ``--help`` prints them.

The meaning of a key is the docstring under its field in the schema (or, for
a section that mirrors a typed object of a lower layer, under that object's
field), so the help cannot drift from the code.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
from functools import cache
from typing import Any

from hydromj.agents.settings import AdmittanceSettings, SRVSettings
from hydromj.config import schema
from hydromj.hydraulics.parameters import CylinderParameters, SupplyParameters

_MIRRORS: dict[type, tuple[type, ...]] = {
    schema.HydraulicsConfig: (CylinderParameters,),
    schema.SupplyConfig: (SupplyParameters,),
    schema.LearnConfig: (SRVSettings,),
    schema.AdmittanceConfig: (AdmittanceSettings,),
}
"""Sections built with ``make_dataclass``: where their fields' docstrings live."""


@cache
def field_docs(cls: type) -> dict[str, str]:
    """``{field: docstring}`` of a dataclass: the string literal under each field (attribute docstrings).

    A mirrored section takes its fields' docstrings from the object it mirrors;
    a section whose class docstring lists ``name: text`` lines (``LearnConfig``)
    adds those.
    """
    docs: dict[str, str] = {}
    for source in _MIRRORS.get(cls, ()) + tuple(c for c in cls.__mro__ if c not in (object,) and c not in _MIRRORS):
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(source)))
        except (OSError, TypeError):  # built by make_dataclass: no source of its own
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, after in zip(body, body[1:]):
            if (
                isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs.setdefault(node.target.id, " ".join(after.value.value.split()))
    for line in textwrap.dedent(cls.__doc__ or "").splitlines():
        name, sep, text = line.strip().partition(": ")
        if sep and name in {f.name for f in dataclasses.fields(cls)}:
            docs.setdefault(name, text.strip())
    return docs


def describe(config_name: str = "train") -> list[tuple[str, Any, str]]:
    """``(key, default, meaning)`` for every leaf key of an app (see :func:`hydromj.config.schema.schema_leaves`)."""
    out = []

    def walk(cls: type, prefix: str) -> None:
        docs = field_docs(cls)
        for f in dataclasses.fields(cls):
            if f.name == "defaults":
                continue
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            if dataclasses.is_dataclass(default):
                walk(type(default), f"{prefix}{f.name}.")
            else:
                out.append((prefix + f.name, default, docs.get(f.name, "")))

    walk(schema.APPS[config_name], "")
    return out


def help_text(usage: str, config_name: str, width: int = 110) -> str:
    """``usage`` followed by every key of the app, grouped by section: ``key=default  meaning``."""
    lines = [usage.rstrip(), "", "Keys (key=default, then what it means; set any as key=value):"]
    section = None
    for key, default, meaning in describe(config_name):
        head = key.split(".")[0] if "." in key else ""
        if head != section:
            section = head
            lines.append("")
            lines.append(f"  {head}:" if head else "  top level:")
        shown = "null" if default is None else str(default).lower() if isinstance(default, bool) else default
        entry = f"    {key}={shown}"
        text = textwrap.wrap(meaning, width=width - 8) or [""]
        lines.append(entry if not meaning else f"{entry}\n" + "\n".join(f"        {t}" for t in text))
    return "\n".join(lines) + "\n"
