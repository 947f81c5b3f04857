"""The package's import graph has no circle: no module imports, directly or through others,
a module that imports it.

Every ``import`` statement counts, at module level or inside a function (a lazy import is
still a dependency); only ``if TYPE_CHECKING:`` blocks, which never run, are left out.
Importing ``a.b.c`` also runs the packages ``a`` and ``a.b``, so those are edges too, except
the importing module's own parent packages (Python runs them before the module itself).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("attn_cli", "hydra_plugins")


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = f.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = f
    return out


def _imports(tree: ast.AST):
    """Import nodes, skipping ``if TYPE_CHECKING:`` bodies."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If):
            test = node.test
            name = getattr(test, "id", None) or getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                stack.extend(node.orelse)
                continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        own = {*_ancestors(mod), mod}
        for node in _imports(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                base = node.module or ""
                if node.level:
                    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    pkg = pkg[: len(pkg) - node.level + 1]
                    base = ".".join([*pkg, base] if base else pkg)
                names = [base] + [f"{base}.{a.name}" for a in node.names]
            for n in names:
                while n and n not in mods:
                    n = n.rpartition(".")[0]
                if not n or n in own:
                    continue
                graph[mod].add(n)
                graph[mod].update(a for a in _ancestors(n) if a in mods and a not in own)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read_correctly():
    """The reader sees lazy, relative and package imports (a circle it would miss is a
    circle the main test would miss)."""
    mods = modules()
    g = import_graph(mods)
    assert "attn_cli.policies.base" in g["attn_cli.policies.arvi"]
    assert "attn_cli.env.maps" in g["attn_cli.env.tracking_env"]
    # lazy import inside render(): tracking_env -> render
    assert "attn_cli.env.render" in g["attn_cli.env.tracking_env"]
    # importing attn_cli.env.maps also runs the package attn_cli.env
    assert "attn_cli.env" in g["attn_cli.evaluation.tasks"]
    # and a made-up circle is found
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_no_import_circles(pkg):
    found = [c for c in cycles(import_graph(modules())) if any(m.startswith(pkg) for m in c)]
    assert found == [], f"import circles: {found}"


def test_no_module_over_650_lines():
    """Each module has one job; the longest (the simulator, ARVI, the aggregation) stay under
    650 lines."""
    long = {m: n for m, p in modules().items() if (n := len(p.read_text().splitlines())) > 650}
    assert long == {}
