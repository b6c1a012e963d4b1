"""The API reference (mkdocs + mkdocstrings, with the griffe extension ``docs/api_extension.py``).

* its front page documents each name of ``hydromj.__all__`` from the module that defines it, and none of
  the lazy-import machinery;
* the docstrings' Sphinx roles (``:class:`x```, ``:meth:`x```, ...) become cross-references to the object
  they name, resolved from the docstring's object outwards, or code where nothing rendered resolves;
* the built site (``mkdocs build --strict``, as ``.ci/run`` builds it) holds no role text.
"""

from __future__ import annotations

import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

griffe = pytest.importorskip("griffe")

ROOT = Path(__file__).resolve().parents[1]
ROLE_TEXT = re.compile(r":(?:class|meth|func|mod|data|attr|exc|obj|const):(?:<code>|`)")


def _extension():
    spec = importlib.util.spec_from_file_location("api_extension", ROOT / "docs" / "api_extension.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def package():
    """``hydromj`` as mkdocstrings reads it (this source tree, statically, with the extension)."""
    loader = griffe.GriffeLoader(extensions=griffe.load_extensions(_extension().HydromjAPI), search_paths=[str(ROOT)])
    pkg = loader.load("hydromj")
    loader.resolve_aliases()
    return pkg


def _shown(obj) -> list[str]:
    """The members mkdocstrings renders under ``obj`` (mkdocs.yml: ``filters: ["!^_"]``, documented members,
    imported ones only when exported; submodules have their own pages)."""
    return [
        name
        for name, member in obj.members.items()
        if not name.startswith("_")
        and (not member.is_imported or member.is_public)
        and not member.is_module
        and member.has_docstrings
    ]


def test_the_front_page_documents_each_public_name_from_its_defining_module(package):
    import hydromj

    assert sorted(_shown(package)) == sorted(hydromj.__all__)
    assert sorted(package.exports) == sorted(hydromj.__all__)  # the static reading's __all__ is the package's
    for name in hydromj.__all__:
        value = getattr(hydromj, name)
        target = package[name].final_target
        assert target.path == f"{value.__module__}.{value.__qualname__}", name  # the defining module's object
        assert target.docstring.value == _extension().rewrite_roles(inspect.cleandoc(value.__doc__), target), name
    # another name of an object shows that object: the alias, not the re-binding's one-line docstring
    assert package["RamParameters"].final_target.path == "hydromj.hydraulics.parameters.CylinderParameters"
    assert package["ForceProbe"].final_target.path == "hydromj.hydraulics.binding.ForceProbe"


def test_no_role_is_left_in_any_docstring(package):
    left = []

    def walk(obj):
        if obj.docstring is not None and ROLE_TEXT.search(obj.docstring.value):
            left.append(obj.path)
        for member in obj.members.values():
            if not member.is_alias:
                walk(member)

    walk(package)
    assert not left, left
    assert "[`Cylinder`][hydromj.hydraulics.cylinder.Cylinder]" in package.docstring.value
    sharded = package["simulator.ShardedSimulator.step"].docstring.value
    assert sharded.startswith("As [`RigSimulator.step`][hydromj.simulator.RigSimulator.step], ")


PACKAGE = {
    "__init__.py": '"""Top: :class:`Thing`, :func:`~pkg.b.helper`, :mod:`pkg.b`, :class:`its other <pkg.b.Other>`."""\n'
    "from pkg.b import Thing\n",
    "b.py": '"""B: :data:`UNDOCUMENTED`, :data:`DOCUMENTED`, :func:`_private`, :class:`Again`, :class:`Missing`."""\n'
    "UNDOCUMENTED = 1\n"
    "DOCUMENTED = 2\n"
    '"""A documented constant."""\n'
    "def helper():\n"
    '    """Help."""\n'
    "def _private():\n"
    '    """Private."""\n'
    "class Thing:\n"
    '    """A thing: :meth:`go`, :attr:`size`, :meth:`Thing.go`, :meth:`~pkg.b.Thing.go`."""\n'
    "    size: int = 1\n"
    '    """Its size."""\n'
    "    def go(self):\n"
    '        """Go (:meth:`go` again, :class:`Thing`)."""\n'
    "class Other:\n"
    '    """Another."""\n'
    "Again = Thing\n"
    '"""Another name of Thing."""\n',
}


def test_roles_resolve_from_the_docstring_outwards_or_become_code():
    with griffe.temporary_visited_package(
        "pkg", PACKAGE, extensions=griffe.load_extensions(_extension().HydromjAPI)
    ) as pkg:
        assert pkg.docstring.value == (
            "Top: [`Thing`][pkg.b.Thing], [`helper`][pkg.b.helper], [`pkg.b`][pkg.b], [`its other`][pkg.b.Other]."
        )
        b = pkg["b"]
        assert b.docstring.value == (
            "B: `UNDOCUMENTED`, [`DOCUMENTED`][pkg.b.DOCUMENTED], `_private`, [`Again`][pkg.b.Thing], `Missing`."
        )
        assert b["Thing"].docstring.value == (
            "A thing: [`go`][pkg.b.Thing.go], [`size`][pkg.b.Thing.size], [`Thing.go`][pkg.b.Thing.go], "
            "[`go`][pkg.b.Thing.go]."
        )
        assert b["Thing.go"].docstring.value == "Go ([`go`][pkg.b.Thing.go] again, [`Thing`][pkg.b.Thing])."


@pytest.mark.skipif(shutil.which("mkdocs", path=str(Path(sys.executable).parent)) is None, reason="no docs extra")
def test_the_site_builds_strict_with_the_public_names_and_no_role_text(tmp_path):
    site = tmp_path / "site"
    mkdocs = str(Path(sys.executable).parent / "mkdocs")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    res = subprocess.run(
        [mkdocs, "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    import hydromj

    front = (site / "reference" / "index.html").read_text()
    assert sorted(re.findall(r'<h2 id="hydromj\.(\w+)"', front)) == sorted(hydromj.__all__)
    assert "_PUBLIC" not in front and "__getattr__" not in front
    assert 'href="hydraulics/#hydromj.hydraulics.cylinder.Cylinder"' in front
    left = [str(p.relative_to(site)) for p in site.rglob("*.html") if ROLE_TEXT.search(p.read_text())]
    assert not left, left
    assert not (site / "api_extension.py").exists()
