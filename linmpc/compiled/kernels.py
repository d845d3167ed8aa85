"""Compiled kernels for the work of every step, with numba (the ``fast`` extra).

A tracker step is some hundred small array operations: the model's linearisation, the lines of
each stage's convex region, the cut slots, the gather of the constraint values into the solver's
order and the shift of the QP into deviations. In numpy each costs its call, about a microsecond,
not its arithmetic; compiled, each of these parts is one loop (see :doc:`/benchmarks/realtime`).
The loops are plain Python on arrays, beside the numpy code they stand in for, and give the
same numbers to the last bit (``tests/test_kernels.py``):

* :func:`box_cuts`, the nearest boxes' cuts (:meth:`linmpc.obstacles.box.Boxes.nearest_tangents`);
* :func:`in_window`, the window test of :meth:`~linmpc.obstacles.ObstacleSet.near`, and
  ``swept_window``, the same with the moving discs swept over the horizon's times;
* ``stages`` and ``region_rows``, each stage's piece of the path and its region's lines
  (:mod:`linmpc.constraints.regions`, :mod:`linmpc.constraints.rows`);
* ``assemble``, the cut slots, the Jacobians and the gather into the QP's values, and the
  deviation shift (:mod:`linmpc.qp.assemble`);
* ``progress_window`` and ``progress_rows``, the progress reference's window of the path and
  its rows in the QP (:meth:`linmpc.reference.progress.Progress.window`,
  :meth:`~linmpc.qp.layout.SparseLayout.fill_progress`);
* ``first_stage``, stage 1's hard cuts from the obstacles nearest to the robot
  (:func:`linmpc.constraints.rows.first_stage_rows`);
* ``disc_nearest``, ``box_nearest``, ``polygon_nearest``: each obstacle's nearest point, normal
  and clearance from given points (the groups' ``nearest``, :mod:`linmpc.obstacles`);
* ``disc_cuts``, the discs' cuts, turned to the passing side
  (:func:`linmpc.constraints.cuts.disc_cuts`), the moving discs' at every step;
* each model's linearisation (:func:`model_kernel`): a model provides its loop as
  :attr:`linmpc.models.Model.linearise_loop`.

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
import warnings
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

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
        A kernel's name, as in the list above (``box_cuts``, ``disc_cuts``, ``assemble``, ...).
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
            _models[cls] = _compile(_numba, loop, LINEARISE_SIGNATURE)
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
        compiled = {name: _compile(numba, func, signature) for name, (func, signature) in _loops()}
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


def _loops() -> list[tuple[str, tuple[Kernel, str]]]:
    """Each kernel's name, its loop, and its numba signature."""
    from linmpc.compiled import assembly, cuts, nearest, progress, regions, window

    found: list[tuple[str, Kernel]] = [
        ("disc_nearest", nearest.disc_nearest_loop),
        ("box_nearest", nearest.box_nearest_loop),
        ("polygon_nearest", nearest.polygon_nearest_loop),
    ]
    return [(name, (func, nearest.NEAREST_SIGNATURES[name])) for name, func in found] + [
        ("box_cuts", (cuts.box_cuts_loop, cuts.BOX_CUTS_SIGNATURE)),
        ("in_window", (window.in_window_loop, window.IN_WINDOW_SIGNATURE)),
        ("stages", (regions.stages_loop, regions.STAGES_SIGNATURE)),
        ("region_rows", (regions.region_rows_loop, regions.REGION_ROWS_SIGNATURE)),
        ("assemble", (assembly.assemble_loop, assembly.ASSEMBLE_SIGNATURE)),
        ("first_stage", (cuts.first_stage_loop, cuts.FIRST_STAGE_SIGNATURE)),
        ("disc_cuts", (cuts.disc_cuts_loop, cuts.DISC_CUTS_SIGNATURE)),
        ("swept_window", (window.swept_window_loop, window.SWEPT_WINDOW_SIGNATURE)),
        ("progress_rows", (progress.progress_rows_loop, progress.PROGRESS_ROWS_SIGNATURE)),
        ("progress_window", (progress.progress_window_loop, progress.PROGRESS_WINDOW_SIGNATURE)),
    ]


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


def _compile(numba: Any, func: Callable[..., Any], signature: str) -> Any:
    """``func`` compiled for ``signature``; cached on disk where numba can write."""
    try:
        return numba.njit(signature, cache=True, nogil=True)(func)
    except RuntimeError:  # no cache directory numba may write to: compile in memory
        return numba.njit(signature, nogil=True)(func)
