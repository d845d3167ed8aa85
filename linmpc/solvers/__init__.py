"""QP solvers by name: the registry.

A backend is registered as its class (a :class:`~linmpc.solvers.base.QPBackend` subclass, which
is a factory ``(P, A, **options) -> QPBackend``); a native one is looked up in its module when
its name is first asked for, so a solver that is not installed simply does not appear.

Names resolve in this order: a registered backend (native ones and ``register()``-ed plugins),
a plugin from the entry-point group ``linmpc.solvers``, then any solver qpsolvers knows.
``qpsolvers:NAME`` always takes the generic qpsolvers path.
"""

from __future__ import annotations

import difflib
import importlib
import os
import warnings
from collections.abc import Callable
from importlib import metadata
from typing import Any

import numpy as np
from scipy import sparse

from linmpc.errors import ConfigError, SolverNotFound
from linmpc.solvers.base import (
    STATUSES,
    BackendFactory,
    Problem,
    QPBackend,
    QPResult,
    describe,
)
from linmpc.solvers.function import from_function

ENTRY_POINT_GROUP = "linmpc.solvers"
GENERIC_PREFIX = "qpsolvers:"

NATIVE_MODULES = {
    "osqp": "linmpc.solvers.osqp_:OSQPBackend",
    "piqp": "linmpc.solvers.piqp_:PIQPBackend",
    "proxsuite": "linmpc.solvers.proxsuite_:ProxsuiteBackend",
}
"""Solvers with a native, persistent-workspace backend, and ``module:class`` of each."""

EXTRAS = {
    "osqp": ("osqp", "solvers"),
    "piqp": ("piqp", "piqp"),
    "proxqp": ("proxsuite", "proxsuite"),
    "proxsuite": ("proxsuite", "proxsuite"),
    "clarabel": ("clarabel", "clarabel"),
    "daqp": ("daqp", "daqp"),
    "quadprog": ("quadprog", "quadprog"),
    "highs": ("highspy", "highs"),
}
"""For each solver name, its PyPI package and linmpc's extra that installs it."""

QPSOLVERS_ALIASES = {"proxsuite": "proxqp"}
"""Our names that qpsolvers spells differently."""

_registry: dict[str, BackendFactory] = {}
_entry_points_loaded = False


def register(name: str, factory: BackendFactory, *, overwrite: bool = False) -> None:
    """Make a backend available under ``name``.

    Parameters
    ----------
    name : str
        The solver name users pass as ``solver=``; must not contain ``:``.
    factory : callable
        ``factory(P, A, **options) -> QPBackend``, see :class:`linmpc.solvers.base.QPBackend`.
    overwrite : bool
        Replace an existing registration of the same name.
    """
    if not isinstance(name, str) or not name or ":" in name:
        raise ConfigError(f"solver name must be a non-empty string without ':', got {name!r}")
    if not callable(factory):
        raise ConfigError(f"factory for solver {name!r} must be callable, got {factory!r}")
    if name in _registry and not overwrite:
        raise ConfigError(f"solver {name!r} is already registered (pass overwrite=True)")
    _registry[name] = factory


def _load_natives() -> None:
    for name, where in NATIVE_MODULES.items():
        if name in _registry:
            continue
        module, _, cls = where.partition(":")
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue  # not installed: the name is simply unavailable
        _registry[name] = getattr(mod, cls)


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    # LINMPC_DISABLE_PLUGINS names plugins not to load (comma-separated): a broken one, or the
    # tests' own plugin when the docs are built in the test environment.
    disabled = {n.strip() for n in os.environ.get("LINMPC_DISABLE_PLUGINS", "").split(",")}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in _registry or ep.name in disabled:
            continue
        try:
            _registry[ep.name] = ep.load()
        except Exception as exc:  # a broken plugin must not break the library
            warnings.warn(f"solver plugin {ep.name!r} failed to load: {exc}", stacklevel=2)


def _generic_names() -> list[str]:
    """qpsolvers' solvers under our names (``proxqp`` is listed as ``proxsuite``)."""
    from linmpc.solvers.generic import qpsolvers_names

    back = {v: k for k, v in QPSOLVERS_ALIASES.items()}
    return [back.get(n, n) for n in qpsolvers_names()]


def available_solvers() -> list[str]:
    """Names usable now as ``solver=``: native backends first, then plugins and qpsolvers names.

    Every name may also be given as ``qpsolvers:NAME`` when qpsolvers has it.
    """
    _load_natives()
    _load_entry_points()
    names = [n for n in NATIVE_MODULES if n in _registry]
    names += sorted(n for n in _registry if n not in names)
    names += [n for n in _generic_names() if n not in names]
    return names


def is_native(name: str) -> bool:
    """Whether ``name`` resolves to a native persistent-workspace backend.

    Parameters
    ----------
    name : str
        A solver name.
    """
    return name in NATIVE_MODULES


def install_hint(name: str) -> str:
    """The ``pip install`` line that provides solver ``name``.

    Parameters
    ----------
    name : str
        A solver name, or ``qpsolvers:NAME``.
    """
    from linmpc.errors import install_line

    base = name.removeprefix(GENERIC_PREFIX)
    if base in EXTRAS:
        return install_line(*EXTRAS[base])
    return f"install a package that provides {base!r}"


def resolve(name: str) -> tuple[BackendFactory, dict[str, Any]]:
    """The factory for ``name`` and the keyword arguments it needs.

    Parameters
    ----------
    name : str
        A solver name, or ``qpsolvers:NAME``.

    Raises
    ------
    SolverNotFound
        The name is unknown or its solver is not installed.
    """
    if not isinstance(name, str) or not name:
        raise SolverNotFound(f"solver name must be a non-empty string, got {name!r}")
    from linmpc.solvers import generic

    if name.startswith(GENERIC_PREFIX):
        base = name[len(GENERIC_PREFIX) :]
        qp_name = QPSOLVERS_ALIASES.get(base, base)
        if qp_name in generic.qpsolvers_names():
            return generic.QpsolversBackend, {"solver": qp_name}
        raise _not_found(name)
    _load_natives()
    if name not in _registry:
        _load_entry_points()
    if name in _registry:
        return _registry[name], {}
    qp_name = QPSOLVERS_ALIASES.get(name, name)
    if qp_name in generic.qpsolvers_names():
        return generic.QpsolversBackend, {"solver": qp_name}
    if name != name.lower():  # solver names match whatever their case
        try:
            return resolve(name.lower())
        except SolverNotFound:
            pass
    raise _not_found(name)


def _not_found(name: str) -> SolverNotFound:
    import difflib

    available = ", ".join(available_solvers()) or "none"
    if name.removeprefix(GENERIC_PREFIX).lower() in EXTRAS:  # a solver we know, not installed
        return SolverNotFound(
            f"solver {name!r} is not installed; available: {available}; "
            f"to get it: {install_hint(name.lower())}"
        )
    close = difflib.get_close_matches(name.lower(), [*available_solvers(), *EXTRAS], n=1)
    if close:  # a typo, most likely: no package to install
        return SolverNotFound(
            f"unknown solver {name!r}; did you mean {close[0]!r}? available: {available}"
        )
    return SolverNotFound(
        f"unknown or uninstalled solver {name!r}; available: {available}; a plugin or a "
        "qpsolvers backend of that name would provide it"
    )


def make_backend(
    name: str, P: sparse.csc_matrix, A: sparse.csc_matrix, **options: Any
) -> QPBackend:
    """Build the backend called ``name`` for the pattern of P and A.

    Parameters
    ----------
    name : str
        A name from :func:`available_solvers`, or ``qpsolvers:NAME``.
    P, A : scipy.sparse.csc_matrix
        Cost Hessian (both triangles) and constraint pattern.
    **options
        Solver settings passed to the backend.

    Raises
    ------
    SolverNotFound
        The name is unknown or its solver is not installed.
    ConfigError
        The solver rejects one of ``options`` (an unknown setting or a bad value), or was
        given a ``time_limit`` it cannot keep.
    """
    factory, extra = resolve(name)
    backend = factory(P, A, **extra, **options)
    if options:

        def probe(settings: dict[str, Any]) -> QPBackend:
            return factory(_ONE, _ONE.copy(), **extra, **settings)

        _check_options(name, probe, options)
    return backend


_ONE = sparse.csc_matrix(np.ones((1, 1)))
_SHORT = 160
"""Characters of a solver's own message kept in an error (a binding's signature dump is not)."""


def _check_options(
    name: str, probe: Callable[[dict[str, Any]], QPBackend], options: dict[str, Any]
) -> None:
    """Solve a one-variable QP with ``probe(options)``: a setting the solver rejects (an unknown
    name, a bad value) then fails when the tracker is built, not at every step of the run. The
    error names the first setting that fails alone, with its value."""

    def fails(settings: dict[str, Any]) -> BaseException | None:
        try:
            probe(settings)._solve(Problem(np.zeros(1), np.ones(1), -np.ones(1), np.ones(1)))
        except Exception as exc:
            return exc
        return None

    exc = fails(options)
    if exc is None:
        return
    culprit = next((key for key in options if fails({key: options[key]}) is not None), None)
    what = (
        f"solver_options {options!r}"
        if culprit is None
        else f"solver_options.{culprit} = {options[culprit]!r}"
    )
    text = describe(exc)
    if len(text) > _SHORT:
        text = text[: _SHORT - 3].rstrip() + "..."
    raise ConfigError(f"solver {name!r} rejects {what}: {text}{_nearest(culprit, probe)}") from None


def _nearest(culprit: str | None, probe: Callable[[dict[str, Any]], QPBackend]) -> str:
    """ "; did you mean 'max_iter'?" when ``culprit`` is no setting of the solver's and one is
    spelt like it; empty otherwise."""
    if culprit is None:
        return ""
    names = probe({}).option_names()
    if culprit in names:
        return ""
    close = difflib.get_close_matches(culprit, names, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


__all__ = [
    "ENTRY_POINT_GROUP",
    "STATUSES",
    "BackendFactory",
    "Problem",
    "QPBackend",
    "QPResult",
    "available_solvers",
    "from_function",
    "install_hint",
    "is_native",
    "make_backend",
    "register",
    "resolve",
]
