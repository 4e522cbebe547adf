"""Measures of the package's shape, read from its source with `ast` (nothing of hand_design is imported).

Run ``python tests/house.py`` for the summary: package lines, modules over 400 lines, functions over 80
lines, import cycles among the package's own modules (top-level, in-function and ``TYPE_CHECKING``
imports all count), in-function imports of the package's own modules, and bare built-in exception raises.
`tests/test_house.py` holds the checks that must not regress.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

#: The repository root (this file lives in its ``tests/`` folder).
ROOT = Path(__file__).resolve().parent.parent
#: The package's top-level name.
PACKAGE = "hand_design"
#: A module longer than this many lines is listed.
MODULE_LINES = 400
#: A function longer than this many lines is listed.
FUNCTION_LINES = 80
#: Built-in exceptions the library must not raise bare at its API.
BARE = ("ValueError", "KeyError", "RuntimeError", "TypeError", "IndexError")


@dataclass(frozen=True)
class Import:
    """One import statement of a package module that names another package module.

    Attributes:
        source: The importing module (dotted name).
        target: The imported module (dotted name).
        line: The statement's line in the importing file.
        kind: ``"top"`` (module level), ``"function"`` (inside a function) or ``"type_checking"``.
    """

    source: str
    target: str
    line: int
    kind: str


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package by dotted name (a package's ``__init__.py`` is named after the package)."""
    found = {}
    for path in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        found[".".join(parts)] = path
    return found


def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _walk_imports(node: ast.AST, kind: str):
    """Yield (statement, kind) for every import under ``node``; kind changes inside functions and TYPE_CHECKING."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.Import, ast.ImportFrom)):
            yield child, kind
        elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            yield from _walk_imports(child, "function")
        elif isinstance(child, ast.If) and _is_type_checking(child.test) and kind == "top":
            for stmt in child.body:
                yield from _walk_imports(ast.Module(body=[stmt], type_ignores=[]), "type_checking")
            for stmt in child.orelse:
                yield from _walk_imports(ast.Module(body=[stmt], type_ignores=[]), kind)
        else:
            yield from _walk_imports(child, kind)


def _targets(name: str, is_package: bool, stmt: ast.Import | ast.ImportFrom, known: set[str]) -> list[str]:
    """The package modules one import statement of module ``name`` loads (the deepest existing module)."""
    if isinstance(stmt, ast.Import):
        out = []
        for alias in stmt.names:
            dotted = alias.name
            while dotted and dotted not in known:
                dotted = dotted.rpartition(".")[0]
            if dotted:
                out.append(dotted)
        return out
    if stmt.level:
        base = name.split(".") if is_package else name.split(".")[:-1]
        base = base[: len(base) - (stmt.level - 1)]
        parent = ".".join(base + ([stmt.module] if stmt.module else []))
    else:
        parent = stmt.module or ""
    out = []
    for alias in stmt.names:
        if f"{parent}.{alias.name}" in known:
            out.append(f"{parent}.{alias.name}")
        elif parent in known:
            out.append(parent)
    return out


def imports(root: Path = ROOT) -> list[Import]:
    """Every import of a package module by a package module, de-duplicated per statement and target."""
    found = modules(root)
    known = set(found)
    out = []
    for name, path in found.items():
        is_package = path.name == "__init__.py"
        for stmt, kind in _walk_imports(_parse(path), "top"):
            for target in dict.fromkeys(_targets(name, is_package, stmt, known)):
                out.append(Import(name, target, stmt.lineno, kind))
    return out


def cycles(edges: list[Import]) -> list[list[str]]:
    """Import cycles: strongly connected components of more than one module, or a module importing itself."""
    graph: dict[str, set[str]] = {}
    for edge in edges:
        graph.setdefault(edge.source, set()).add(edge.target)
        graph.setdefault(edge.target, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:  # Tarjan's algorithm; the graph is small, so recursion is fine
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph[node]):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1 or node in graph[node]:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(components)


def cycle_edges(edges: list[Import], component: list[str]) -> list[Import]:
    """The imports that run inside one cycle's modules."""
    members = set(component)
    return [e for e in edges if e.source in members and e.target in members]


def package_lines(root: Path = ROOT) -> int:
    """Physical lines of every module of the package."""
    return sum(len(path.read_text(encoding="utf-8").splitlines()) for path in modules(root).values())


def long_modules(root: Path = ROOT, limit: int = MODULE_LINES) -> list[tuple[str, int]]:
    """Modules over ``limit`` lines, longest first."""
    sizes = [(name, len(path.read_text(encoding="utf-8").splitlines())) for name, path in modules(root).items()]
    return sorted(((n, s) for n, s in sizes if s > limit), key=lambda item: (-item[1], item[0]))


def _functions(node: ast.AST, prefix: str):
    """Yield (qualified name, length) of every function under ``node``, methods and nested ones too."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            qual = f"{prefix}{child.name}"
            if not isinstance(child, ast.ClassDef):
                yield qual, child.end_lineno - child.lineno + 1
            yield from _functions(child, qual + ".")
        else:
            yield from _functions(child, prefix)


def long_functions(root: Path = ROOT, limit: int = FUNCTION_LINES) -> list[tuple[str, int]]:
    """Functions over ``limit`` lines as ``module:qualname``, longest first."""
    out = []
    for name, path in modules(root).items():
        out += [(f"{name}:{qual}", n) for qual, n in _functions(_parse(path), "") if n > limit]
    return sorted(out, key=lambda item: (-item[1], item[0]))


def bare_raises(root: Path = ROOT, names: tuple[str, ...] = BARE) -> list[tuple[str, int, str]]:
    """``raise X(...)`` or ``raise X`` of a built-in exception in ``names``, as (module, line, exception)."""
    out = []
    for name, path in modules(root).items():
        for node in ast.walk(_parse(path)):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if isinstance(exc, ast.Name) and exc.id in names:
                    out.append((name, node.lineno, exc.id))
    return sorted(out)


def function_imports(root: Path = ROOT) -> list[Import]:
    """In-function imports of the package's own modules."""
    return [e for e in imports(root) if e.kind == "function"]


def function_import_statements(root: Path = ROOT) -> list[tuple[str, int]]:
    """In-function import statements that name a package module, as (module, line)."""
    return sorted({(e.source, e.line) for e in function_imports(root)})


def summary(root: Path = ROOT) -> str:
    """The measures as text."""
    edges = imports(root)
    lines = [f"package lines: {package_lines(root)}"]
    big = long_modules(root)
    lines.append(f"modules over {MODULE_LINES} lines: {len(big)}")
    lines += [f"  {n}: {s}" for n, s in big]
    funcs = long_functions(root)
    lines.append(f"functions over {FUNCTION_LINES} lines: {len(funcs)}")
    lines += [f"  {n}: {s}" for n, s in funcs]
    found = cycles(edges)
    lines.append(f"import cycles: {len(found)}")
    for component in found:
        lines.append("  " + " , ".join(component))
        lines += [f"    {e.source}:{e.line} -> {e.target} ({e.kind})" for e in cycle_edges(edges, component)]
    statements = function_import_statements(root)
    lines.append(f"in-function imports of package modules: {len(statements)} statements")
    lines += [f"  {s}:{line}" for s, line in statements]
    raises = bare_raises(root)
    counts = {n: sum(1 for r in raises if r[2] == n) for n in BARE}
    lines.append(f"bare raises: {len(raises)} " + str({k: v for k, v in counts.items() if v}))
    lines += [f"  {m}:{line} {exc}" for m, line, exc in raises]
    return "\n".join(lines)


if __name__ == "__main__":
    print(summary(Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT))
