"""The package structure: no import cycles inside ``planners`` or ``linmpc.models``, counting the
imports written inside functions too (a deferred import still ties the modules together)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOT = Path(__file__).resolve().parent.parent


def import_graph(package: str) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports, anywhere in its body."""
    folder = ROOT.joinpath(*package.split("."))
    modules = {
        f"{package}.{p.stem}" if p.stem != "__init__" else package: p for p in folder.glob("*.py")
    }
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
        graph[name] = {d for d in deps if d in modules and d != name and d != package}
    return graph


@pytest.mark.parametrize("package", ["planners", "linmpc.models", "linmpc.qp"])
def test_no_import_cycles(package):
    graph = import_graph(package)
    names = sorted(graph)
    index = {n: i for i, n in enumerate(names)}
    rows = [index[a] for a in names for _ in graph[a]]
    cols = [index[b] for a in names for b in graph[a]]
    adj = csr_matrix(([1] * len(rows), (rows, cols)), shape=(len(names), len(names)))
    count, labels = connected_components(adj, directed=True, connection="strong")
    cycles = [[n for n in names if labels[index[n]] == c] for c in range(count)]
    assert not [c for c in cycles if len(c) > 1], cycles


def test_the_graph_sees_deferred_imports():
    # The check must be able to fail: grid imports maps at the top, and a deferred import back
    # from maps to grid would close a cycle.
    graph = import_graph("planners")
    assert "planners.maps" in graph["planners.grid"]
    assert "planners.astar" in graph["planners.generate"]


def test_library_code_logs_and_never_prints():
    """Only the command line prints; the library reports through the ``linmpc`` logger."""
    root = Path(__file__).resolve().parent.parent
    offenders = []
    for package in ("linmpc", "planners"):
        for path in sorted((root / package).rglob("*.py")):
            if path.name == "cli.py":
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print":
                    offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert not offenders


def test_the_cli_shows_the_librarys_log_on_stderr(capsys):
    import logging

    from linmpc.cli import main

    assert main(["solvers"]) == 0
    capsys.readouterr()
    logging.getLogger("linmpc").info("dask dashboard: http://127.0.0.1:8787/status")
    assert capsys.readouterr().err == "linmpc: dask dashboard: http://127.0.0.1:8787/status\n"
