"""The package structure, from the code's own imports: no import cycle anywhere in ``linmpc``
and ``planners`` (between modules, or between rooms: a subpackage counts as one room), the
layers of the docs' design kept (``planners`` imports nothing of ``linmpc``; the core never
imports the composition layer), and no module or class too large to read.

The imports written inside functions count (a deferred import still ties the modules
together); those under ``if TYPE_CHECKING:`` do not (they never run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("linmpc", "planners")

CORE = {
    "linmpc.errors",
    "linmpc.defaults",
    "linmpc.weights",
    "linmpc.kernels",
    "linmpc.loops",
    "linmpc.step_loops",
    "linmpc.models",
    "linmpc.qp",
    "linmpc.solvers",
    "linmpc.obstacles",
    "linmpc.reference",
    "linmpc.clock",
    "linmpc.progress",
    "linmpc.config",
    "linmpc.controller",
    "linmpc.tracker",
    "linmpc.nonlinear",
}
"""The rooms people embed: they never import a composition room (scenarios, planning, runs,
plots, the command line) nor ``planners``."""

MAX_MODULE_LINES = 800
MAX_CLASS_LINES = 450


def modules() -> dict[str, Path]:
    """Every module of the packages, by dotted name (a package by its own name)."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def _runtime_imports(tree: ast.AST, mods: dict[str, Path]) -> set[str]:
    """The modules of ``mods`` imported anywhere in ``tree`` but under ``if TYPE_CHECKING:``:
    ``from x import y`` imports the module ``x.y`` if there is one, else ``x``."""

    def resolve(name: str) -> str:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in mods else resolve(node.module))
        elif isinstance(node, ast.Import):
            found.update(resolve(alias.name) for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found - {""}


def import_graph() -> dict[str, set[str]]:
    """Module -> the modules of the packages it imports at run time, anywhere in its body; a
    module's own parent packages do not count (Python runs them first whatever it imports)."""
    mods = modules()
    return {
        name: {
            d
            for d in _runtime_imports(ast.parse(path.read_text()), mods)
            if d != name and not name.startswith(d + ".")
        }
        for name, path in mods.items()
    }


def room(module: str) -> str:
    """The room of a module: its subpackage of ``linmpc`` (models, qp, solvers, obstacles),
    ``planners``, or the module itself."""
    parts = module.split(".")
    if parts[0] == "planners":
        return "planners"
    if len(parts) > 1 and (ROOT / "linmpc" / parts[1]).is_dir():
        return ".".join(parts[:2])
    return module


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of two or more nodes."""
    names = sorted(set(graph) | {d for deps in graph.values() for d in deps})
    index = {n: i for i, n in enumerate(names)}
    rows = [index[a] for a in graph for _ in graph[a]]
    cols = [index[b] for a in graph for b in graph[a]]
    adj = csr_matrix(([1] * len(rows), (rows, cols)), shape=(len(names), len(names)))
    count, labels = connected_components(adj, directed=True, connection="strong")
    groups = [[n for n in names if labels[index[n]] == c] for c in range(count)]
    return [g for g in groups if len(g) > 1]


def room_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    rooms: dict[str, set[str]] = {}
    for a, deps in graph.items():
        rooms.setdefault(room(a), set()).update(room(b) for b in deps if room(b) != room(a))
    return rooms


def test_no_import_cycles_between_modules():
    assert cycles(import_graph()) == []


def test_no_import_cycles_between_rooms():
    assert cycles(room_graph(import_graph())) == []


def test_the_graph_sees_deferred_imports_and_skips_type_only_ones():
    # The checks must be able to fail: grid imports maps at the top, and a deferred import back
    # from maps to grid would close a cycle; metrics names SimResult for its types only.
    graph = import_graph()
    assert "planners.maps" in graph["planners.grid"]
    assert "planners.astar" in graph["planners.generate"]
    assert "linmpc.nonlinear" in graph["linmpc.factory"]  # inside make_controller
    assert "linmpc.sim" not in graph["linmpc.metrics"]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_planners_import_nothing_of_linmpc():
    graph = import_graph()
    assert {
        (a, b)
        for a in graph
        if a.startswith("planners")
        for b in graph[a]
        if b.startswith("linmpc")
    } == set()


def test_the_core_imports_no_composition_room():
    rooms = room_graph(import_graph())
    assert set(rooms) >= CORE
    wrong = {(a, b) for a in CORE for b in rooms[a] if b not in CORE}
    assert wrong == set()


@pytest.mark.parametrize("path", sorted(modules().values()), ids=lambda p: p.name)
def test_modules_and_classes_stay_readable(path):
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ClassDef):
            assert node.end_lineno - node.lineno + 1 <= MAX_CLASS_LINES, node.name


def test_library_code_logs_and_never_prints():
    """Only the command line prints; the library reports through the ``linmpc`` logger."""
    offenders = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "cli.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders


def test_the_cli_shows_the_librarys_log_on_stderr(capsys):
    import logging

    from linmpc.cli import main

    assert main(["solvers"]) == 0
    capsys.readouterr()
    logging.getLogger("linmpc").info("dask dashboard: http://127.0.0.1:8787/status")
    assert capsys.readouterr().err == "linmpc: dask dashboard: http://127.0.0.1:8787/status\n"
