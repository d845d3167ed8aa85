"""Meta-test: every public function and class documents each of its parameters (numpy style).

Public means: listed in a module's ``__all__`` when it has one, otherwise a name without a
leading underscore that the module itself defines. For a class the parameters are those of its
constructor, documented in the class docstring; public methods are checked too.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

import linmpc
import planners

OURS = ("linmpc", "planners")
SKIP_MODULES = {"linmpc.cli"}  # argparse handlers; the command line is documented in docs/cli.md
SECTION = re.compile(r"^\s*(Parameters|Attributes|Other Parameters)\s*\n\s*-{3,}\s*$", re.M)


def modules() -> Iterator[str]:
    for package in (linmpc, planners):
        yield package.__name__
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if info.name not in SKIP_MODULES:
                yield info.name


def public_objects() -> Iterator[tuple[str, object]]:
    seen: set[int] = set()
    for name in modules():
        module = importlib.import_module(name)
        names = getattr(module, "__all__", None) or [n for n in vars(module) if n[0] != "_"]
        for attr in names:
            obj = getattr(module, attr, None)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if getattr(obj, "__module__", "") != name or id(obj) in seen:
                continue
            seen.add(id(obj))
            yield f"{name}.{attr}", obj
            if inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") or not inspect.isfunction(meth):
                        continue
                    yield f"{name}.{attr}.{meth_name}", meth


def documented(doc: str) -> set[str]:
    """Names given in the Parameters (and Attributes) sections of a numpy docstring."""
    names: set[str] = set()
    for match in SECTION.finditer(doc):
        body = doc[match.end() :].split("\n")
        indent = None
        for line in body[1:]:
            if re.match(r"^\s*[A-Z][A-Za-z ]+\n?$", line) and line.strip() in {
                "Returns",
                "Raises",
                "Yields",
                "Examples",
                "Notes",
                "See Also",
                "Attributes",
                "Parameters",
            }:
                break
            if not line.strip():
                continue
            ind = len(line) - len(line.lstrip())
            indent = ind if indent is None else indent
            if ind == indent:
                head = line.split(" : ")[0]
                names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def parameters(obj: object) -> list[str]:
    target = obj.__init__ if inspect.isclass(obj) else obj  # type: ignore[misc]
    try:
        sig = inspect.signature(target)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append(p.name)
    return out


CASES = sorted(public_objects(), key=lambda c: c[0])


def test_the_meta_test_sees_the_api():
    names = {name for name, _ in CASES}
    assert "linmpc.control.tracker.LTVTracker" in names and "planners.astar.astar" in names
    assert len(CASES) > 80


@pytest.mark.parametrize(("name", "obj"), CASES, ids=[c[0] for c in CASES])
def test_public_api_documents_its_parameters(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc.strip(), f"{name} has no docstring"
    init = getattr(obj, "__init__", None)
    if inspect.isclass(obj) and getattr(init, "__module__", "").split(".")[0] not in OURS:
        return  # the constructor is inherited (an exception's, a Protocol's): nothing to document
    params = parameters(obj)
    if not params:
        return
    names = documented(doc)
    if inspect.isclass(obj):  # a subclass that adds nothing is documented by its bases
        for base in obj.__mro__[1:]:
            if base.__module__.split(".")[0] in OURS:
                names |= documented(inspect.getdoc(base) or "")
    missing = [p for p in params if p not in names]
    assert not missing, f"{name} does not document {missing}"


def test_the_parser_catches_an_undocumented_parameter():
    def f(a, b):
        """Do it.

        Parameters
        ----------
        a : int
            First.

        Returns
        -------
        b : int
            Not a parameter section.
        """

    assert documented(inspect.getdoc(f) or "") == {"a"}


def test_every_module_is_in_the_api_reference():
    api = Path(__file__).resolve().parent.parent / "docs" / "api"
    text = "".join(p.read_text() for p in api.glob("*.rst"))
    documented_modules = set(re.findall(r"automodule:: (\S+)", text))
    packages_only = {"linmpc", "planners"}  # re-exports, documented where defined
    missing = sorted(set(modules()) - documented_modules - packages_only - SKIP_MODULES)
    assert not missing, f"modules missing from docs/api: {missing}"
