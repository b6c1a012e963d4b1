"""Each tutorial names the install it needs, and that install provides what its code imports.

A tutorial's ``**Install:**`` line names ``pip install .`` or ``pip install ".[extra,...]"`` (the extras of
pyproject's ``[project.optional-dependencies]``). Every package imported by the page's python blocks must
be the standard library, hydromj, or a distribution of the base dependencies or of those extras (mapped to
import names by ``importlib.metadata.packages_distributions``). The suite installs ``.[test]``, so running
the blocks (tests/test_docs.py) does not show an extra a reader would miss.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.md"))
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
INSTALL = re.compile(r'^\*\*Install:\*\* `pip install (?:\.|"\.\[([\w,-]+)\]")`', re.M)


def _normalized(distribution: str) -> str:
    return re.sub(r"[-_.]+", "-", distribution).lower()


def _requirement_name(requirement: str) -> str:
    match = re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement.strip())
    assert match, requirement
    return _normalized(match.group(0))


def import_names(distributions: set[str]) -> set[str]:
    """The top-level import names the (normalized) ``distributions`` provide: as installed here, else the
    distribution's name with ``-`` as ``_``."""
    provided = {name.replace("-", "_") for name in distributions}
    for name, owners in importlib.metadata.packages_distributions().items():
        if any(_normalized(owner) in distributions for owner in owners):
            provided.add(name)
    return provided


def imported_packages(code: str) -> set[str]:
    """The top-level packages a python block imports (absolute imports, anywhere in the block)."""
    found = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            found |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found


def named_extras(page: Path) -> list[str]:
    """The extras a tutorial's ``**Install:**`` line names ([] for the base install); exactly one line."""
    lines = INSTALL.findall(page.read_text())
    assert len(lines) == 1, f"{page.name}: needs one line '**Install:** `pip install .`' or '... \".[extra]\"`'"
    return [extra for extra in lines[0].split(",") if extra]


@pytest.mark.parametrize("page", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_each_tutorial_names_the_extras_that_provide_its_imports(page):
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = named_extras(page)
    unknown = sorted(set(extras) - set(project["optional-dependencies"]))
    assert not unknown, f"{page.name}: no such extra in pyproject.toml: {unknown}"
    requirements = list(project["dependencies"])
    for extra in extras:
        requirements += project["optional-dependencies"][extra]
    provided = import_names({_requirement_name(r) for r in requirements}) | set(sys.stdlib_module_names) | {"hydromj"}
    imported = set()
    for language, code in BLOCK.findall(page.read_text()):
        if language == "python":
            imported |= imported_packages(code)
    assert imported, f"{page.name}: no python block imports anything"
    missing = sorted(imported - provided)
    assert not missing, f"{page.name}: imports {missing}, which `pip install` of extras {extras or '(none)'} lacks"


def test_the_mapping_reads_pyproject_and_the_installed_distributions():
    assert "hydra" in import_names({"hydra-core"})  # an import name unlike its distribution's
    assert "stable_baselines3" in import_names({"stable-baselines3"})
    assert "stable_baselines3" not in import_names({"gymnasium"})
    assert imported_packages("import a.b\nfrom c.d import e\nfrom . import f\ndef g():\n    import h\n") == {
        "a",
        "c",
        "h",
    }
