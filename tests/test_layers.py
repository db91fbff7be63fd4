"""The package's layers (docs/DESIGN.md §5): imports only downward, no cycle, a light top level."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "dualmm"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _import_graph() -> dict[str, set[str]]:
    """Every dualmm module → the dualmm modules it imports: function-local and TYPE_CHECKING
    imports included, ``from package import module`` resolved to the module."""
    paths = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in paths.items():
        is_package = path.name == "__init__.py"
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    prefix = ".".join(base + ([node.module] if node.module else []))
                else:
                    prefix = node.module or ""
                targets = [f"{prefix}.{alias.name}" for alias in node.names] + [prefix]
            for target in targets:
                while target and target not in paths:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    found.add(target)
        graph[name] = found
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for child in graph[node]:
            if child not in index:
                visit(child)
                low[node] = min(low[node], low[child])
            elif child in on_stack:
                low[node] = min(low[node], index[child])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_import_linter_layers_contract_is_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        pytest.fail(f"import-linter is not installed next to {sys.executable} (pip install -e '.[dev]')")
    done = subprocess.run(
        [str(lint), "--no-cache"], cwd=PACKAGE.parent, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "1 kept, 0 broken" in done.stdout


def test_no_import_cycle_anywhere_including_function_local_and_type_checking_imports():
    graph = _import_graph()
    cycles = [c for c in _cycles(graph) if not all(m.count(".") == 0 for m in c)]
    # a package's __init__ re-exporting its own modules is not a cycle between modules
    real = [c for c in cycles if not _package_reexport(c, graph)]
    assert real == []


def _package_reexport(component: list[str], graph: dict[str, set[str]]) -> bool:
    """Whether the component is only a package and its children importing each other through the
    package's ``__init__`` (``from . import x`` in a child that the package re-exports)."""
    packages = [m for m in component if any(o.startswith(m + ".") for o in component)]
    if len(packages) != 1:
        return False
    package = packages[0]
    children = [m for m in component if m != package]
    # remove the package node: if no cycle is left among the children, it was a re-export
    reduced = {m: {t for t in graph[m] if t in children} for m in children}
    return not _cycles(reduced)


def test_modules_stay_under_500_lines():
    long = {
        _module_name(p): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > 500
    }
    assert long == {}, f"split these modules (docs/DESIGN.md §5): {long}"


def test_import_dualmm_loads_no_numerical_library():
    code = (
        "import sys, dualmm; "
        "heavy = [m for m in ('numpy', 'numba', 'pinocchio', 'matplotlib', 'scipy') if m in sys.modules]; "
        "ours = sorted(m for m in sys.modules if m.startswith('dualmm')); "
        "print(heavy, ours)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[] ['dualmm', 'dualmm.errors']"


def test_public_names_resolve_lazily_to_their_modules():
    import dualmm

    for name in dualmm.__all__:
        assert getattr(dualmm, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        dualmm.nope
