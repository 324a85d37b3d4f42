"""The house keeps its shape: rooms import only downwards, no circles, the kernel alone.

Read from the source (every import statement, also those inside functions), so a change that
climbs back up a room, closes an import circle, or grows a module or a function past the
limits fails here with the names to look at.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("testbench", "controllers", "models")

ALLOWED = {
    # room: the rooms it may import (besides itself)
    "core": set(),
    "controllers": {"core"},
    "models": {"core"},
    "master": {"core"},
    "recording": {"core"},
    "fmi": {"core", "models"},
    "requirements": {"core"},
    "config": {"core", "controllers", "models", "fmi", "requirements"},
    "assembly": {"core", "controllers", "models", "master", "fmi", "config", "recording",
                 "requirements"},
    "studies": {"core", "controllers", "models", "master", "fmi", "config", "recording",
                "assembly", "requirements"},
    # falsify searches with the sweep's machinery, so it sits above the other studies
    "falsify": {"core", "controllers", "models", "master", "fmi", "config", "recording",
                "assembly", "requirements", "studies"},
    "cli": {"core", "controllers", "models", "master", "fmi", "config", "recording",
            "assembly", "studies", "requirements", "falsify"},
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _room(module: str) -> str:
    parts = module.split(".")
    if parts[0] != "testbench":
        return parts[0]
    if len(parts) == 1 or parts[1] in ("__main__",):
        return "cli"
    if parts[1:3] == ["studies", "falsify"]:
        return "falsify"
    return {"commands": "cli", "scenarios": "config"}.get(parts[1], parts[1])


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")}


def _imports(path: Path, module: str, known: set[str]) -> set[str]:
    """The project modules that ``path`` imports, anywhere in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for name in names:
            while name and name not in known:
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules)
    return {m: _imports(p, m, known) for m, p in modules.items()}


def _is_parent(a: str, b: str) -> bool:
    """A package's ``__init__`` and its own modules: importing a parent package is not a
    dependency on the modules beside you."""
    return b.startswith(a + ".") or a.startswith(b + ".")


def test_rooms_import_only_the_rooms_below_them(graph: dict[str, set[str]]) -> None:
    wrong = []
    for module, imported in sorted(graph.items()):
        room = _room(module)
        if module == "testbench":  # the package's face: testbench.run loads the assembly lazily
            continue
        for other in sorted(imported):
            target = _room(other)
            if target != room and target not in ALLOWED[room] and other != "testbench":
                wrong.append(f"{module} ({room}) imports {other} ({target})")
    assert not wrong, "imports that climb up or sideways:\n" + "\n".join(wrong)


def test_no_import_circles(graph: dict[str, set[str]]) -> None:
    edges = {m: {o for o in imported if not _is_parent(o, m) and o != "testbench"}
             for m, imported in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    circles: list[list[str]] = []

    def visit(node: str) -> None:  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in edges.get(node, ()):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for node in sorted(edges):
        if node not in index:
            visit(node)
    assert not circles, f"import circles: {circles}"


def test_no_module_is_over_500_lines() -> None:
    big = [(len(p.read_text(encoding="utf-8").splitlines()), str(p.relative_to(ROOT)))
           for p in _modules().values()]
    assert not [b for b in big if b[0] > 500], sorted(b for b in big if b[0] > 500)


@pytest.mark.parametrize("room", ["master", "fmi", "config"])
def test_no_function_over_80_lines_in(room: str) -> None:
    long = []
    for path in (ROOT / "testbench" / room).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > 80:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} {lines}")
    assert not long, long


def test_the_kernel_imports_alone() -> None:
    """A user's own block is written against testbench.core: importing it must not pull in
    fmpy, the solvers, rerun, or any other room of the project (only the package's own first
    step, which pins the float kernels before numpy loads)."""
    code = ("import sys, testbench.core; "
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('fmpy', 'daqp', 'casadi', 'rerun', 'scipy', 'controllers', 'models') "
            "or (m.startswith('testbench.') and not m.startswith('testbench.core') "
            "and m != 'testbench.float_kernels'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.split()
    assert out == []
