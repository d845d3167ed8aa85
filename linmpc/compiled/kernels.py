"""The registry of the compiled twins, with numba (the ``fast`` extra): it gathers every
:class:`~linmpc.compiled.twin.Twin` the loops' modules declare (:func:`twins`), compiles them
once per process (:func:`load`) and hands them out by name (:func:`get`).

A tracker step is some hundred small array operations: the model's linearisation, the lines of
each stage's convex region, the cut slots, the gather of the constraint values into the solver's
order and the shift of the QP into deviations. In numpy each costs its call, not its
arithmetic; compiled, each of these parts is one loop (see :doc:`/benchmarks/realtime`). Each
loop is declared beside itself with its signature and the numpy code it stands in for, and gives
the same numbers to the last bit (``tests/test_twins.py`` checks every one, on generated inputs):

* :mod:`~linmpc.compiled.nearest`: each obstacle kind's nearest points (``disc_nearest``,
  ``box_nearest``, ``polygon_nearest``);
* :mod:`~linmpc.compiled.window`: the window tests of
  :meth:`~linmpc.obstacles.ObstacleSet.near` (``in_window``, ``swept_window``);
* :mod:`~linmpc.compiled.cuts`: the nearest boxes' tangents (``box_cuts``), stage 1's hard cuts
  (``first_stage``) and the discs' cuts (``disc_cuts``);
* :mod:`~linmpc.compiled.regions`: each stage's piece of the path and its region's lines
  (``stages``, ``region_rows``);
* :mod:`~linmpc.compiled.points`: the lines among a point cloud (``spread``);
* :mod:`~linmpc.compiled.assembly`: the gather into the QP's values and the deviation shift
  (``assemble``);
* :mod:`~linmpc.compiled.progress`: the progress reference's window and rows
  (``progress_window``, ``progress_rows``);
* each model's linearisation (:func:`model_kernel`): a model provides its loop as
  :attr:`linmpc.models.Model.linearise_loop`, beside its numpy ``linearise``.

Without numba, or with the environment variable ``LINMPC_JIT=0``, every accessor gives None
and the callers keep their numpy code.

The kernels are compiled, or read from numba's cache when an earlier process compiled them,
once per process, by :func:`load`: importing numba and reading the cache take about half a
second, which a short run would pay for nothing. They are never loaded inside a step. An
:class:`~linmpc.LTVTracker` loads them when it is built (unless told ``compiled=False``);
:func:`linmpc.make_tracker` builds it so for a scenario where they repay their load (boxes, many
obstacles, or a long run: :func:`linmpc.scenarios.factory.pays_to_compile`). Code that calls the
obstacles' methods outside a tracker runs numpy until something has loaded them.
"""

from __future__ import annotations

import contextlib
import os
import types
import warnings
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from linmpc.compiled.twin import Twin
from linmpc.errors import ConfigError

if TYPE_CHECKING:
    from linmpc.models import Model

Kernel = Callable[..., Any]

_ENV = "LINMPC_JIT"
_loaded = False
_numba: Any = None  # the module, once load() found one that compiles
_kernels: dict[str, Kernel] = {}
_models: dict[type, Kernel | None] = {}  # each model class's compiled linearisation
_off = False  # within disabled()


def enabled() -> bool:
    """Whether the compiled kernels are in use: numba is installed, ``LINMPC_JIT`` is not
    ``0``, and they are loaded (:func:`load`)."""
    return get("box_cuts") is not None


def loaded() -> bool:
    """Whether :func:`load` has run in this process (whatever it found)."""
    return _loaded


def get(name: str) -> Kernel | None:
    """The compiled kernel ``name``, or None (not loaded, no numba, or ``LINMPC_JIT=0``).

    Parameters
    ----------
    name : str
        A twin's name (:attr:`Twin.name <linmpc.compiled.twin.Twin.name>`: ``box_cuts``,
        ``disc_cuts``, ``assemble``, ...; see :func:`twins`).
    """
    return None if _off else _kernels.get(name)


def model_kernel(model: Model) -> Kernel | None:
    """The compiled :attr:`~linmpc.models.Model.linearise_loop` of ``model``'s class, or None
    (no loop, not loaded, no numba, or ``LINMPC_JIT=0``). Compiled on the first call for a
    class (a tracker's construction), with the signature of :meth:`Model.linearise` on
    C-ordered float64 arrays.

    Parameters
    ----------
    model : Model
        The robot model.
    """
    loop = type(model).linearise_loop
    if _off or _numba is None or loop is None:
        return None
    cls = type(model)
    if cls not in _models:
        try:
            _models[cls] = _jit(_numba, loop, LINEARISE_SIGNATURE)
        except Exception as exc:  # a loop numba cannot compile: the model's numpy code serves
            warnings.warn(
                f"numba could not compile {cls.__name__}.linearise_loop "
                f"({type(exc).__name__}: {exc}); its numpy linearise runs instead",
                RuntimeWarning,
                stacklevel=2,
            )
            _models[cls] = None
    return _models[cls]


MANY = 64
"""From this many obstacles on, the window test is worth loading the kernels for."""


def load() -> None:
    """Import numba and compile the kernels (or read them from its cache), once per process.

    Without numba, or with one that cannot compile them (a warning says why), the kernels stay
    None and the numpy code runs.

    Raises
    ------
    ConfigError
        ``LINMPC_JIT`` is set to something other than ``0`` or ``1``.
    """
    global _loaded, _numba
    if _loaded:
        return
    flag = os.environ.get(_ENV, "1").strip()
    if flag not in ("0", "1"):
        raise ConfigError(f"environment variable {_ENV} must be 0 or 1, got {flag!r}")
    _loaded = True
    if flag == "0":
        return
    try:
        import numba
    except ImportError:
        return
    try:
        compiled = {twin.name: _compile(numba, twin) for twin in twins()}
    except Exception as exc:  # a numba that imports but cannot compile: numpy serves
        warnings.warn(
            f"numba {getattr(numba, '__version__', '?')} could not compile linmpc's kernels "
            f"({type(exc).__name__}: {exc}); the numpy code runs instead",
            RuntimeWarning,
            stacklevel=2,
        )
        return
    _kernels.update(compiled)
    _numba = numba


def twins() -> tuple[Twin, ...]:
    """Every twin the loops' modules declare, module by module in their order."""
    from linmpc.compiled import assembly, cuts, nearest, points, progress, regions, window

    modules = (nearest, window, cuts, regions, points, assembly, progress)
    return tuple(v for m in modules for v in vars(m).values() if isinstance(v, Twin))


LINEARISE_SIGNATURE = (
    "void(f8[:, ::1], f8[:, ::1], f8, f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1])"
)
"""The numba signature of a model's :attr:`~linmpc.models.Model.linearise_loop`: the arguments
of :meth:`~linmpc.models.Model.linearise`, C-ordered float64."""


@contextlib.contextmanager
def disabled() -> Iterator[None]:
    """Within the block the callers run their numpy code, as without numba, and trackers built
    there keep it: to compare both in one process (``benchmarks/maps.py``, the tests)."""
    global _off
    load()
    saved = _off
    _off = True
    try:
        yield
    finally:
        _off = saved


def _compile(numba: Any, twin: Twin) -> Any:
    """``twin``'s loop compiled for its signature, its helpers compiled with it: bound, for the
    compiled loop alone, to the names its module's plain Python calls them by."""
    loop = twin.loop
    if twin.helpers:
        space = dict(loop.__globals__)
        space.update({h.__name__: _jit(numba, h) for h in twin.helpers})
        copy = types.FunctionType(loop.__code__, space, loop.__name__, loop.__defaults__)
        copy.__qualname__, copy.__module__ = loop.__qualname__, loop.__module__
        loop = copy
    return _jit(numba, loop, twin.signature)


def _jit(numba: Any, func: Callable[..., Any], signature: str | None = None) -> Any:
    """``func`` compiled for ``signature`` (or for the types it is first called with); cached on
    disk where numba can write."""
    args = () if signature is None else (signature,)
    try:
        return numba.njit(*args, cache=True, nogil=True)(func)
    except RuntimeError:  # no cache directory numba may write to: compile in memory
        return numba.njit(*args, nogil=True)(func)
