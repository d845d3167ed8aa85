"""The package structure, from the code's own imports: the rooms of ``linmpc`` (its
subpackages, and the few modules at its top) in layers, each importing only rooms of the
layers below it, type-only imports included; no import cycle anywhere in ``linmpc`` and
``planners``; ``planners`` imports nothing of ``linmpc`` and the core imports ``planners`` only
for its types; no module, function or class too large to read (see
docs/concepts/structure.md).

The imports written inside functions count (a deferred import still ties the modules
together), and so do those under ``if TYPE_CHECKING:`` for the layers and the cycles: a type a
module names is a module it depends on.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("linmpc", "planners")

LAYERS = (
    "planners",
    "linmpc.errors",
    "linmpc.defaults",
    "linmpc.io",
    "linmpc.solvers",
    "linmpc.models",
    "linmpc.compiled",
    "linmpc.reference",
    "linmpc.obstacles",
    "linmpc.constraints",
    "linmpc.qp",
    "linmpc.control",
    "linmpc.scenarios",
    "linmpc.sim",
    "linmpc.experiments",
    "linmpc.viz",
    "linmpc.cli",
    "linmpc",
)
"""The rooms, bottom up: each imports only rooms before it (or its own modules)."""

CORE = LAYERS[1 : LAYERS.index("linmpc.control") + 1]
"""The rooms people embed, up to the controllers: they import no composition room (scenarios,
simulation, experiments, figures, the command line) at all, and ``planners`` only for types."""

TOP_LEVEL = {"__init__", "errors", "defaults", "io", "cli"}
"""The modules at ``linmpc/``'s top; everything else lives in a room."""

MAX_MODULE_LINES = 800
MAX_CLASS_LINES = 400
MAX_FUNCTION_LINES = 80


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


def _imports(tree: ast.AST, mods: dict[str, Path], typing: bool) -> set[str]:
    """The modules of ``mods`` imported anywhere in ``tree``, those under ``if TYPE_CHECKING:``
    only with ``typing``: ``from x import y`` imports the module ``x.y`` if there is one, else
    ``x``."""

    def resolve(name: str) -> str:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if not typing and isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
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


def import_graph(typing: bool = True) -> dict[str, set[str]]:
    """Module -> the modules of the packages it imports, anywhere in its body (with ``typing``,
    those for type checkers too); a module's own parent packages do not count (Python runs them
    first whatever it imports)."""
    mods = modules()
    return {
        name: {
            d
            for d in _imports(ast.parse(path.read_text()), mods, typing)
            if d != name and not name.startswith(d + ".")
        }
        for name, path in mods.items()
    }


def room(module: str) -> str:
    """The room of a module: ``planners``, a subpackage of ``linmpc``, or a top-level module."""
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


def upward(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """The imports that go to a room of the same layer or above."""
    return {
        (a, b)
        for a, deps in graph.items()
        for b in deps
        if room(a) != room(b) and LAYERS.index(room(b)) >= LAYERS.index(room(a))
    }


def test_every_room_has_its_layer():
    assert set(room_graph(import_graph())) == set(LAYERS)


def test_the_structure_page_names_every_room_in_its_layer():
    """docs/concepts/structure.md's picture lists the rooms top down, in the layers' order."""
    page = (ROOT / "docs" / "concepts" / "structure.md").read_text()
    picture = page.split("```")[1]
    rooms = [name.removeprefix("linmpc.") for name in LAYERS if name != "linmpc"]
    found = []
    for line in picture.splitlines():
        for word in line.replace(",", " ").split():
            if word.rstrip("/") in rooms and word.rstrip("/") not in found:
                found.append(word.rstrip("/"))
    foundation = {"errors", "defaults", "io"}  # one line of the picture: they import nothing
    assert set(found) == set(rooms)
    assert [r for r in found[::-1] if r not in foundation] == [
        r for r in rooms if r not in foundation
    ]


def test_every_import_goes_down_the_layers():
    assert upward(import_graph()) == set()


def test_the_layers_can_be_broken():
    # The checks must be able to fail: a model that named a controller, or a room that
    # imported itself in a ring, would be found.
    graph = import_graph()
    assert "linmpc.qp.layout" in graph["linmpc.control.tracker"]
    assert "linmpc.models" in graph["linmpc.control.config"]
    broken = {**graph, "linmpc.models.base": {"linmpc.control.tracker"}}
    assert ("linmpc.models.base", "linmpc.control.tracker") in upward(broken)
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycles_between_modules_type_only_ones_included():
    assert cycles(import_graph()) == []


def test_the_graph_sees_deferred_and_type_only_imports():
    graph, run_time = import_graph(), import_graph(typing=False)
    assert "linmpc.control.nonlinear" in graph["linmpc.scenarios.factory"]  # in make_controller
    assert "linmpc.scenarios.planning" in graph["linmpc.sim.record"]  # for Plan's type only
    assert "linmpc.scenarios.planning" not in run_time["linmpc.sim.record"]


def test_planners_import_nothing_of_linmpc():
    graph = import_graph()
    assert {
        (a, b)
        for a in graph
        if a.startswith("planners")
        for b in graph[a]
        if b.startswith("linmpc")
    } == set()


def test_the_core_imports_planners_only_for_types():
    run_time = room_graph(import_graph(typing=False))
    assert {(a, b) for a in CORE for b in run_time.get(a, ()) if b == "planners"} == set()


def test_the_top_level_holds_the_rooms_and_a_few_modules():
    top = {p.stem for p in (ROOT / "linmpc").glob("*.py")}
    assert top == TOP_LEVEL


def length(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) -> int:
    """A function's or class's lines, its own docstring left out (the body within it counts,
    comments, blank lines and its methods' docstrings included)."""
    lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
    first = node.body[0]
    doc = isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
    if doc and isinstance(first.value.value, str):  # type: ignore[attr-defined]
        lines -= first.end_lineno - first.lineno + 1  # type: ignore[operator]
    return lines


def _long(path: Path, kinds: tuple[type, ...], limit: int) -> list[str]:
    tree = ast.parse(path.read_text())
    return [
        f"{node.name} ({length(node)} lines)"
        for node in ast.walk(tree)
        if isinstance(node, kinds) and length(node) > limit  # type: ignore[arg-type]
    ]


@pytest.mark.parametrize("path", sorted(modules().values()), ids=lambda p: p.name)
def test_modules_functions_and_classes_stay_readable(path):
    assert len(path.read_text().splitlines()) <= MAX_MODULE_LINES
    assert _long(path, (ast.ClassDef,), MAX_CLASS_LINES) == []
    assert _long(path, (ast.FunctionDef, ast.AsyncFunctionDef), MAX_FUNCTION_LINES) == []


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
