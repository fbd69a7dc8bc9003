"""No import circle among the modules of ``handeye_cli`` (issue 9, item 6).

The graph is read from the source with ``ast``, not by importing: an edge ``a -> b`` for every
import that runs when ``a`` is first imported (module level, including ``try`` and ``if``
blocks, but not ``if TYPE_CHECKING:`` nor imports inside functions, which run later and are how
the CLI stays lazy). Importing ``p.q.r`` also runs the ``__init__`` of ``p.q``, so that package is
an edge too, unless it encloses the importing module (Python has imported it already).
"""

from __future__ import annotations

import ast
from pathlib import Path

import handeye_cli

ROOT = Path(handeye_cli.__file__).parent
PACKAGE = "handeye_cli"


def _module_names() -> dict[str, Path]:
    names = {}
    for path in ROOT.rglob("*.py"):
        parts = (PACKAGE, *path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _run_time_imports(body: list[ast.stmt]) -> list[ast.Import | ast.ImportFrom]:
    found: list[ast.Import | ast.ImportFrom] = []
    for node in body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        elif isinstance(node, ast.If):
            if not _is_type_checking(node.test):
                found += _run_time_imports(node.body)
            found += _run_time_imports(node.orelse)
        elif isinstance(node, ast.Try):
            for block in (node.body, node.orelse, node.finalbody, *(h.body for h in node.handlers)):
                found += _run_time_imports(block)
        elif isinstance(node, ast.With):
            found += _run_time_imports(node.body)
    return found


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def import_graph() -> dict[str, set[str]]:
    """``module -> modules of handeye_cli its import runs``, read from the source."""
    modules = _module_names()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets: set[str] = set()
        for node in _run_time_imports(ast.parse(path.read_text(), str(path)).body):
            if isinstance(node, ast.Import):
                targets |= {alias.name for alias in node.names}
            else:
                base = _resolve(name, path.name == "__init__.py", node)
                targets.add(base)
                # `from pkg import sub` imports the submodule pkg.sub when there is one
                targets |= {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules}
        edges = set()
        for target in targets:
            if not target.startswith(PACKAGE + "."):
                continue
            parts = target.split(".")
            for i in range(2, len(parts) + 1):  # the target and the packages whose __init__ it runs
                step = ".".join(parts[:i])
                if step in modules and not (name == step or name.startswith(step + ".")):
                    edges.add(step)
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle as ``[a, b, ..., a]``, or None when the graph is acyclic."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)):
            return cycle
    return None


def test_the_graph_is_read_from_the_source():
    graph = import_graph()
    # a few edges we know exist, so an empty or wrong graph fails here and not silently below
    assert "handeye_cli.core.se3" in graph["handeye_cli.model"]
    assert "handeye_cli.core.names" in graph["handeye_cli.model"]
    assert "handeye_cli.core.se3" in graph["handeye_cli.core.chain"]
    assert graph["handeye_cli.core.names"] == set()  # the shared vocabulary imports nothing of ours
    # the CLI registers plain functions: app imports its commands lazily, and no command imports app
    assert "handeye_cli.cli.app" in graph["handeye_cli.__main__"]
    assert [m for m, edges in graph.items() if "handeye_cli.cli.app" in edges] == ["handeye_cli.__main__"]


def test_the_cycle_finder_finds_a_planted_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set()}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_circle_among_handeye_cli_modules():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle or [])


def test_core_needs_nothing_above_it_for_its_vocabulary():
    # core names configurations through core.names; model re-exports them for everyone else
    from handeye_cli import model
    from handeye_cli.core import names

    assert model.Configuration is names.Configuration and model.KINDS is names.KINDS
