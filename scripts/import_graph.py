"""The package's import graph against its declared layers: cycles, back-edges, the largest modules.

    python scripts/import_graph.py            # a report
    python scripts/import_graph.py --json     # the same as JSON

Every import counts, at module level or inside a function (``TYPE_CHECKING``
blocks excepted, as in the import-linter contract). The layers are read from
``[tool.importlinter]`` in ``pyproject.toml`` (top first); a back-edge is an
import from a module into a higher layer, or between ``|``-separated siblings
of one layer. ``lint-imports`` enforces the same contract in CI; this script
shows the numbers behind it (docs/architecture.md).
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "hydromj"


def modules(root: Path) -> dict[str, Path]:
    """``{dotted name: file}`` of every module of the package (a package is its ``__init__``)."""
    out = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        if "__pycache__" in path.parts:
            continue
        name = ".".join(path.relative_to(root).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = path
    return out


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.dump(node.test)


def imports(name: str, path: Path, known: dict[str, Path]) -> set[tuple[str, bool]]:
    """``{(imported module, inside a function)}`` of one module, within the package."""
    found: set[tuple[str, bool]] = set()

    def resolve(target: str) -> str | None:
        while target and target not in known:
            target = target.rpartition(".")[0]
        return target or None

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if _is_type_checking(child):
                for sub in child.orelse:  # type: ignore[attr-defined]
                    visit(sub, in_function)
                continue
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parts = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                    base = ".".join(parts[: len(parts) - child.level + 1] + ([base] if base else []))
                targets = [f"{base}.{a.name}" for a in child.names] + [base]
            else:
                targets = []
            for target in targets:
                if target.startswith(PACKAGE):
                    module = resolve(target)
                    if module and module != name and module != PACKAGE and not name.startswith(module + "."):
                        found.add((module, in_function))
            visit(child, nested)

    visit(ast.parse(path.read_text()), False)
    return found


def layers(root: Path) -> list[list[tuple[str, bool]]]:
    """The declared layers, top first: each a list of ``(module, independent of its siblings)``."""
    config = tomllib.loads((root / "pyproject.toml").read_text())
    contract = next(c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers")
    out = []
    for layer in contract["layers"]:
        independent = "|" in layer
        out.append([(m.strip(), independent) for m in layer.replace("|", ":").split(":")])
    return out


def _layer_of(module: str, declared: list[list[tuple[str, bool]]]) -> tuple[int, str] | None:
    for index, layer in enumerate(declared):
        for top, _ in layer:
            if module == top or module.startswith(top + "."):
                return index, top
    return None


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Groups of more than one module that import each other, directly or not (Tarjan)."""
    sys.setrecursionlimit(10_000)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return groups


def report(root: Path = ROOT) -> dict:
    """Modules, import edges (and how many sit inside functions), cycles, back-edges, the largest modules."""
    known = modules(root)
    edges = {(a, b, inner) for a, path in known.items() for b, inner in imports(a, path, known)}
    graph: dict[str, set[str]] = {}
    for a, b, _ in edges:
        graph.setdefault(a, set()).add(b)
    declared = layers(root)
    back = []
    for a, b in sorted({(a, b) for a, b, _ in edges}):
        la, lb = _layer_of(a, declared), _layer_of(b, declared)
        if la is None or lb is None or la[1] == lb[1]:
            continue
        independent = any(top == la[1] and flag for top, flag in declared[la[0]])
        if lb[0] < la[0] or (lb[0] == la[0] and independent):
            back.append(f"{a} -> {b}")
    unlayered = sorted(m for m in known if _layer_of(m, declared) is None and m != PACKAGE)
    lines = {m: len(p.read_text().splitlines()) for m, p in known.items()}
    largest = sorted(lines.items(), key=lambda kv: -kv[1])[:5]
    return {
        "modules": len(known),
        "edges": len({(a, b) for a, b, _ in edges}),
        "function_level_edges": len({(a, b) for a, b, inner in edges if inner}),
        "cycles": strongly_connected(graph),
        "back_edges": back,
        "unlayered_modules": unlayered,
        "largest": largest,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--root", type=Path, default=ROOT, help="repository root (default: this checkout)")
    args = parser.parse_args(argv)
    r = report(args.root)
    if args.json:
        print(json.dumps(r, indent=1))
    else:
        print(
            f"{r['modules']} modules, {r['edges']} imports between them ({r['function_level_edges']} inside functions)"
        )
        print(f"cycles: {len(r['cycles'])}" + "".join(f"\n  {' -> '.join(c)}" for c in r["cycles"]))
        print(f"back-edges against the layers: {len(r['back_edges'])}" + "".join(f"\n  {e}" for e in r["back_edges"]))
        if r["unlayered_modules"]:
            print(f"modules in no layer: {', '.join(r['unlayered_modules'])}")
        print("largest modules: " + ", ".join(f"{m} ({n} lines)" for m, n in r["largest"]))
    return 1 if r["cycles"] or r["back_edges"] or r["unlayered_modules"] else 0


if __name__ == "__main__":
    sys.exit(main())
