"""numba's on-disk cache of a compiled function that compiles in code from other modules.

numba keys a cached function to its own source file alone, but the machine code it caches holds
every compiled function it calls, and every global it reads frozen to its value at compile time,
wherever those are defined. :func:`compiled_modules` walks the compiled functions an entry point
reaches (through the globals and module attributes their code reads, and their closures) and names
the package's modules each one is made from: its own, those of the compiled functions it reaches,
and those whose code makes the values it reads (followed through ``from m import name`` and
module-level assignments in the source). :func:`drop_stale_caches` keeps, beside the entry point's
cache, a hash of those sources for each function reached that is made of more than its own module,
and deletes the cached code of each one whose sources changed; numba then compiles it afresh, once.
A new helper module is covered as soon as compiled code reaches it: nothing is listed by hand.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
import json
import sys
from pathlib import Path
from types import CodeType, ModuleType
from typing import Any, cast

from numba.core.dispatcher import Dispatcher


def _names(code: CodeType) -> set[str]:
    """Global and attribute names that ``code`` reads, its nested code included."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, CodeType):
            names |= _names(const)
    return names


def _bound(statement: ast.stmt) -> list[str]:
    """The module-level names one statement binds."""
    if isinstance(statement, ast.Import | ast.ImportFrom):
        return [(a.asname or a.name).partition(".")[0] for a in statement.names]
    if isinstance(statement, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
        return [statement.name]
    targets: list[ast.expr] = []
    if isinstance(statement, ast.Assign):
        targets = list(statement.targets)
    elif isinstance(statement, ast.AnnAssign | ast.AugAssign):
        targets = [statement.target]
    return [node.id for target in targets for node in ast.walk(target) if isinstance(node, ast.Name)]


def _top_level(body: list[ast.stmt]) -> list[ast.stmt]:
    """The statements of a module's body, those inside module-level ``if``/``try``/``with`` blocks included."""
    out: list[ast.stmt] = []
    for statement in body:
        if isinstance(statement, ast.If | ast.Try | ast.With):
            for block in ("body", "orelse", "finalbody"):
                out += _top_level(getattr(statement, block, []))
            for handler in getattr(statement, "handlers", []):
                out += _top_level(handler.body)
        else:
            out.append(statement)
    return out


class _Origins:
    """Which of the package's modules make the module-level values of its modules (read from their source)."""

    def __init__(self, package: str) -> None:
        self.package = package
        self._bindings: dict[str, dict[str, list[ast.stmt]]] = {}

    def ours(self, name: str) -> bool:
        """Whether the module ``name`` belongs to the package."""
        return name == self.package or name.startswith(self.package + ".")

    def _statements(self, module: ModuleType) -> dict[str, list[ast.stmt]]:
        if module.__name__ not in self._bindings:
            table: dict[str, list[ast.stmt]] = {}
            file = getattr(module, "__file__", None)
            try:
                body = ast.parse(Path(file).read_bytes()).body if file and file.endswith(".py") else []
            except OSError:  # a source that cannot be read: its values' origins are its own
                body = []
            for statement in _top_level(body):
                for name in _bound(statement):
                    table.setdefault(name, []).append(statement)
            self._bindings[module.__name__] = table
        return self._bindings[module.__name__]

    def of(self, module: ModuleType, name: str, seen: set[tuple[str, str]] | None = None) -> set[str]:
        """The package's modules whose code makes ``module``'s global ``name`` (``module`` itself included)."""
        seen = set() if seen is None else seen
        if (module.__name__, name) in seen:
            return set()
        seen.add((module.__name__, name))
        out = {module.__name__}
        value = vars(module).get(name)
        if isinstance(value, ModuleType):
            out.add(value.__name__)
        elif isinstance(value, Dispatcher):
            out.add(value.py_func.__module__)
        elif inspect.isfunction(value) or inspect.isclass(value):
            out.add(value.__module__)
        else:
            for statement in self._statements(module).get(name, []):
                if isinstance(statement, ast.ImportFrom):
                    source = importlib.util.resolve_name(
                        "." * statement.level + (statement.module or ""), module.__package__
                    )
                    imported = next(a.name for a in statement.names if (a.asname or a.name) == name)
                    if source in sys.modules:
                        out |= self.of(sys.modules[source], imported, seen)
                    out.add(source)
                elif isinstance(statement, ast.Assign | ast.AnnAssign | ast.AugAssign) and statement.value:
                    for node in ast.walk(statement.value):
                        if isinstance(node, ast.Name):
                            out |= self.of(module, node.id, seen)
                        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                            owner = vars(module).get(node.value.id)
                            if isinstance(owner, ModuleType):
                                out |= self.of(owner, node.attr, seen)
        return {m for m in out if self.ours(m)}


def _references(function: Dispatcher, origins: _Origins) -> tuple[list[Dispatcher], set[str]]:
    """The compiled functions ``function``'s code calls and the package's modules it reads values from."""
    py_func = function.py_func
    module = sys.modules[py_func.__module__]
    scope = py_func.__globals__
    names = _names(py_func.__code__)
    calls = [c.cell_contents for c in py_func.__closure__ or () if isinstance(c.cell_contents, Dispatcher)]
    modules = {module.__name__}
    for name in sorted(names & scope.keys()):
        value = scope[name]
        if isinstance(value, Dispatcher):
            calls.append(value)
        elif isinstance(value, ModuleType):
            if not origins.ours(value.__name__):
                continue
            modules.add(value.__name__)
            for attribute in sorted(names & vars(value).keys()):  # servo.A1, servo.rk4_ram_steps, ...
                member = vars(value)[attribute]
                if isinstance(member, Dispatcher):
                    calls.append(member)
                else:
                    modules |= origins.of(value, attribute)
        else:
            modules |= origins.of(module, name)
    return calls, {m for m in modules if origins.ours(m)}


def compiled_modules(entry: Dispatcher) -> dict[Dispatcher, frozenset[str]]:
    """Every compiled function that ``entry`` reaches (``entry`` included), with the package's modules it is made of.

    The package is the top-level package of ``entry``'s module; a function's modules are its own,
    those of every compiled function it reaches, and those whose code makes any value they read.
    """
    origins = _Origins(entry.py_func.__module__.partition(".")[0])
    direct: dict[Dispatcher, tuple[list[Dispatcher], set[str]]] = {}
    todo = [entry]
    while todo:
        function = todo.pop()
        if function not in direct:
            direct[function] = _references(function, origins)
            todo += direct[function][0]
    out = {}
    for function in direct:
        reached, stack, modules = {function}, [function], set()
        while stack:
            calls, own = direct[stack.pop()]
            modules |= own
            for callee in calls:
                if callee not in reached:
                    reached.add(callee)
                    stack.append(callee)
        out[function] = frozenset(modules)
    return out


def _forget(function: Dispatcher) -> None:
    """Delete ``function``'s cached code for this Python (its index and data files); nothing if it is not cached."""
    cache = getattr(function, "_cache", None)  # numba's private cache object
    path, base = getattr(cache, "_cache_path", None), getattr(getattr(cache, "_impl", None), "filename_base", None)
    if path is None or base is None:  # compiled without cache=True (or another numba): nothing on disk
        return
    folder = Path(path)
    for cached in [*folder.glob(f"{base}.nbi"), *folder.glob(f"{base}.*.nbc")]:
        cached.unlink()


def _source_hash(module: str) -> str:
    """SHA-256 of the file the module ``module`` was loaded from ("" if it has none or it cannot be read)."""
    file = getattr(sys.modules.get(module), "__file__", None)
    try:
        return hashlib.sha256(Path(file).read_bytes()).hexdigest() if file else ""
    except OSError:
        return ""


def _key(function: Dispatcher) -> str:
    return f"{function.py_func.__module__}.{function.py_func.__qualname__}"


def drop_stale_caches(entry: Dispatcher) -> None:
    """Forget the cached code of each function ``entry`` reaches that compiles in another module whose source changed.

    Called as ``entry``'s module is imported, before anything is compiled. For each function reached
    that is made of more than its own module, the sources of those modules are hashed; the hashes are
    kept in ``<module>.<function>.sources`` beside ``entry``'s cache, and a function whose hash differs
    from the one kept there has its cached code deleted (numba compiles it afresh). A read-only cache
    folder is left as it is (numba then caches elsewhere or not at all).
    """
    graph = compiled_modules(entry)
    mixed = {_key(f): f for f, modules in graph.items() if modules - {f.py_func.__module__}}
    try:
        folder = Path(cast(Any, entry)._cache._cache_path)
    except AttributeError:  # not cached (or another numba): nothing on disk where we look
        return
    files = {name: _source_hash(name) for name in set().union(*(graph[f] for f in mixed.values()))}
    wanted = {
        key: hashlib.sha256(" ".join(f"{m}:{files[m]}" for m in sorted(graph[f])).encode()).hexdigest()
        for key, f in sorted(mixed.items())
    }
    stamp = folder / f"{Path(inspect.getfile(entry.py_func)).stem}.{entry.py_func.__qualname__}.sources"
    try:
        try:
            kept = json.loads(stamp.read_text())
        except (OSError, ValueError):  # none yet, or another format
            kept = {}
        if kept == wanted:
            return
        for key, function in mixed.items():
            if not isinstance(kept, dict) or kept.get(key) != wanted[key]:
                _forget(function)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(json.dumps(wanted, indent=1))
    except OSError:
        return
