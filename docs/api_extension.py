"""Griffe extension for the API reference (``mkdocs.yml``: mkdocstrings' ``extensions``).

* **The package's public names.** ``hydromj/__init__.py`` imports its public names on first use (its
  ``_PUBLIC``: name -> module), so a static reading sees none of them. This extension makes each an alias
  member of ``hydromj`` pointing at the object that defines it (an alias such as
  ``RamParameters = CylinderParameters`` points at the class), and the package's exports exactly those
  names: ``::: hydromj`` then documents each name of ``hydromj.__all__`` with its defining object's
  docstring, and nothing of the lazy-import machinery.
* **Cross-references.** The docstrings write Sphinx roles (``:class:`Cylinder```, ``:meth:`step```,
  ``:func:`~hydromj.runner.run```, ...). Each becomes an autorefs cross-reference
  ``[`Cylinder`][hydromj.hydraulics.cylinder.Cylinder]``: the name is resolved from the docstring's object
  outwards (its members, its class's, its module's names and imports), then as an absolute path, and
  followed through aliases and re-bindings (``X = Y``) to the object the site renders. A name that resolves
  to nothing the site renders (a private name, an undocumented constant, another package) is written as
  code. ``~`` shows the last component only; ``title <target>`` shows the title.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|data|attr|exc|obj|const):`([^`]+)`")
"""A Sphinx Python-domain role; group 1 is its content (``target``, ``~target`` or ``title <target>``)."""

FENCE = re.compile(r"^(\s*```.*?^\s*```)", re.S | re.M)
"""A fenced code block of a docstring (its text is code, left as written)."""


def lazy_public_names(pkg: griffe.Module) -> dict[str, tuple[str, int]]:
    """``{name: (module, line)}`` of a package's ``_PUBLIC = {name: module, ...}`` literal ({} without one).

    Read from the source (the dictionary is a literal), in the order written; ``line`` is the key's line.
    """
    if isinstance(pkg.filepath, list):  # a namespace package
        return {}
    tree = ast.parse(pkg.filepath.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign | ast.AnnAssign) and isinstance(node.value, ast.Dict):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(target, ast.Name) and target.id == "_PUBLIC" for target in targets):
                return {
                    ast.literal_eval(key): (ast.literal_eval(value), key.lineno)
                    for key, value in zip(node.value.keys, node.value.values)
                    if key is not None
                }
    return {}


def lookup(collection: griffe.ModulesCollection, path: str) -> griffe.Object | griffe.Alias | None:
    """The loaded object at a dotted ``path``, or None."""
    try:
        return collection.get_member(path)
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def defining_object(obj: griffe.Object | griffe.Alias) -> griffe.Object | None:
    """The object that ``obj`` names: aliases (imports) followed to their target, and a module-level
    re-binding of a class or function (``RamParameters = CylinderParameters``) to that class or function."""
    seen: set[str] = set()
    current: griffe.Object | griffe.Alias | None = obj
    while current is not None and current.path not in seen:
        seen.add(current.path)
        if current.is_alias:
            try:
                current = current.final_target  # type: ignore[union-attr]
            except (griffe.AliasResolutionError, griffe.CyclicAliasError):
                return None
            continue
        value = getattr(current, "value", None) if current.is_attribute else None
        if isinstance(value, griffe.ExprName):
            bound = lookup(current.modules_collection, value.canonical_path)
            if bound is not None and (bound.is_class or bound.is_function or bound.is_alias):
                current = bound
                continue
        assert isinstance(current, griffe.Object)
        return current
    return None


def rendered(obj: griffe.Object) -> bool:
    """Whether the site renders ``obj`` under its own path (mkdocs.yml: members named ``_...`` are filtered
    out, members without docstrings are not shown; every module has its ``:::`` directive)."""
    if any(part.startswith("_") for part in obj.path.split(".")):
        return False
    if obj.is_module:
        return True
    parent = obj.parent
    if parent is None or parent.is_alias or not (parent.is_module or parent.is_class):
        return False
    return rendered(parent) and obj.has_docstrings


def resolve(scope: griffe.Object, name: str) -> griffe.Object | None:
    """The rendered object a role's ``name`` means in the docstring of ``scope``, or None.

    Relative to ``scope`` first (its members, then its parents' members and imports), then absolute.
    """
    name = name.lstrip(".")
    head, _, rest = name.partition(".")
    candidates = []
    try:
        base = scope.resolve(head)
    except griffe.NameResolutionError:
        pass
    else:
        candidates.append(f"{base}.{rest}" if rest else base)
    candidates.append(name)
    for path in candidates:
        found = lookup(scope.modules_collection, path)
        target = defining_object(found) if found is not None else None
        if target is not None and rendered(target):
            return target
    return None


def rewrite_roles(text: str, scope: griffe.Object) -> str:
    """``text`` with each Sphinx role a cross-reference to what it names, or code where nothing resolves."""

    def replace(match: re.Match[str]) -> str:
        content = match.group(1).strip()
        title = None
        explicit = re.fullmatch(r"(.*?)\s*<([^<>]+)>", content)
        if explicit:
            title, content = explicit.group(1), explicit.group(2)
        target = content.lstrip("~!")
        if title is None:
            title = target.rsplit(".", 1)[-1] if content.startswith("~") else target
        found = resolve(scope, target)
        return f"[`{title}`][{found.path}]" if found is not None else f"`{title}`"

    pieces = FENCE.split(text)
    return "".join(piece if i % 2 else ROLE.sub(replace, piece) for i, piece in enumerate(pieces))


def _objects(obj: griffe.Object) -> Iterator[griffe.Object]:
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)  # type: ignore[arg-type]


class HydromjAPI(griffe.Extension):
    """The lazily imported public names as members of their package, and Sphinx roles as cross-references."""

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        public = lazy_public_names(pkg)
        for name, (module, line) in public.items():
            found = lookup(loader.modules_collection, f"{module}.{name}")
            target = defining_object(found) if found is not None else None
            if target is None:
                raise griffe.ExtensionError(f"{pkg.path}._PUBLIC: {module}.{name} is not found")
            pkg.set_member(name, griffe.Alias(name, target, lineno=line, endlineno=line, parent=pkg))
        if public:
            pkg.exports = list(public)
        for obj in _objects(pkg):
            if obj.docstring is not None and ROLE.search(obj.docstring.value):
                obj.docstring.value = rewrite_roles(obj.docstring.value, obj)
                obj.docstring.__dict__.pop("parsed", None)  # parsed again from the new text
