"""Compiled kernels for the obstacle work of every step, with numba (the ``fast`` extra).

On a map the tracker picks, at every step, the few boxes nearest to each stage of its horizon
out of the hundred or so in reach, and cuts them. In numpy that is some thirty array operations
on arrays of a few thousand numbers, and their cost per call, not the arithmetic, is what they
take: about 50 to 65 us a step on generated building maps, a fifth of OSQP's whole step. One
compiled loop does the same in a few microseconds (see :doc:`/benchmarks/maps`). Without numba,
or with the environment variable ``LINMPC_JIT=0``, :func:`box_cuts` and :func:`in_window` give
None and the callers keep their numpy code, which computes the same (see :doc:`/concepts/qp`).

The window test of :meth:`~linmpc.obstacles.ObstacleSet.near` (:func:`in_window`) is compiled
too: on a map it runs whenever the horizon leaves the window it was last given.

The kernels are compiled, or read from numba's cache when an earlier process compiled them,
once per process: importing numba and reading the cache take about half a second, which a
short run without boxes would pay for nothing. So they are loaded only where a step needs
them: :func:`linmpc.make_tracker` loads them for a scenario with boxes (rectangles, a map) or
many obstacles (:data:`MANY`), before its first step; otherwise the first box cut loads them
(:func:`box_cuts`). Code that builds an :class:`~linmpc.LTVTracker` for boxes itself calls
:func:`load` before its loop, so that no control step pays for it. The window test
(:func:`in_window`) never loads them: it runs compiled once they are loaded, in numpy before.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from linmpc.errors import ConfigError

BoxCuts = Callable[..., bool]
InWindow = Callable[..., int]

_ENV = "LINMPC_JIT"
_loaded = False
_box_cuts: BoxCuts | None = None
_in_window: InWindow | None = None


def enabled() -> bool:
    """Whether the compiled kernels are in use: numba is installed and ``LINMPC_JIT`` is not
    ``0``."""
    return box_cuts() is not None


def box_cuts() -> BoxCuts | None:
    """The compiled nearest-box cuts, or None (no numba, or ``LINMPC_JIT=0``).

    The kernel is called as ``kernel(points, boxes, inflation, normal, offset, clearance,
    pick)``: ``points`` (P, 2) and ``boxes`` (n, 4) of rows (x0, y0, x1, y1), both C-ordered
    float64 in metres, ``n`` greater than ``k``; it fills ``normal`` (P, k, 2), ``offset`` and
    ``clearance`` (P, k) and ``pick`` (P, k), the chosen boxes' rows, nearest first (ties to the
    lower row), with the cuts ``normal' p >= offset`` tangent to each chosen box at its point
    nearest to the stage, ``offset`` including ``inflation``. It returns False, with the outputs
    part-filled, when a point lies inside a chosen box (its nearest point gives no normal).
    """
    if not _loaded:
        load()
    return _box_cuts


def in_window() -> InWindow | None:
    """The compiled window test, or None (no numba, or ``LINMPC_JIT=0``).

    Compiled only once :func:`load` has run (it does not load them: for a few discs numpy's
    test costs some 7 us a call, less than loading numba for a short run).
    Called as ``kernel(bbox, x0, y0, x1, y1, out)``: ``bbox`` (4, n) C-ordered float64, the
    rows x0, y0, x1, y1 of n bounding boxes, and the window from (x0, y0) to (x1, y1), metres;
    it writes the columns of the boxes that meet the window, in order, to the start of ``out``
    (n,) and returns how many. On a map's 6000 boxes, a few microseconds against some 25 for
    numpy's seven passes over them.
    """
    return _in_window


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
    global _loaded, _box_cuts, _in_window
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
    f8, f8_2d = numba.float64, numba.float64[:, ::1]
    try:
        box_cuts = _compile(
            numba,
            _nearest_box_cuts,
            numba.boolean(
                f8_2d, f8_2d, f8, numba.float64[:, :, ::1], f8_2d, f8_2d, numba.intp[:, ::1]
            ),
        )
        in_window = _compile(
            numba, _boxes_in_window, numba.intp(f8_2d, f8, f8, f8, f8, numba.intp[::1])
        )
    except Exception as exc:  # a numba that imports but cannot compile: numpy serves
        warnings.warn(
            f"numba {getattr(numba, '__version__', '?')} could not compile linmpc's kernels "
            f"({type(exc).__name__}: {exc}); the numpy code runs instead",
            RuntimeWarning,
            stacklevel=2,
        )
        return
    _box_cuts, _in_window = box_cuts, in_window


@contextlib.contextmanager
def disabled() -> Iterator[None]:
    """Within the block the callers run their numpy code, as without numba: to compare both in
    one process (``benchmarks/maps.py``, the tests)."""
    global _box_cuts, _in_window
    load()
    saved = _box_cuts, _in_window
    _box_cuts = _in_window = None
    try:
        yield
    finally:
        _box_cuts, _in_window = saved


def _compile(numba: Any, func: Callable[..., Any], signature: Any) -> Any:
    """``func`` compiled for ``signature``; cached on disk where numba can write."""
    try:
        return numba.njit(signature, cache=True, nogil=True)(func)
    except RuntimeError:  # no cache directory numba may write to: compile in memory
        return numba.njit(signature, nogil=True)(func)


def _nearest_box_cuts(
    points: np.ndarray,
    boxes: np.ndarray,
    inflation: float,
    normal: np.ndarray,
    offset: np.ndarray,
    clearance: np.ndarray,
    pick: np.ndarray,
) -> bool:
    """The loop :func:`box_cuts` compiles (plain Python on arrays: numba's subset)."""
    k = pick.shape[1]
    best = np.empty(k)
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        best[:] = np.inf
        for j in range(boxes.shape[0]):
            dx = max(boxes[j, 0] - x, x - boxes[j, 2], 0.0)
            dy = max(boxes[j, 1] - y, y - boxes[j, 3], 0.0)
            d2 = dx * dx + dy * dy
            if d2 < best[k - 1]:  # insert it, keeping the k least in order
                s = k - 1
                while s > 0 and best[s - 1] > d2:
                    best[s] = best[s - 1]
                    pick[i, s] = pick[i, s - 1]
                    s -= 1
                best[s] = d2
                pick[i, s] = j
        for s in range(k):
            j = pick[i, s]
            qx = min(max(x, boxes[j, 0]), boxes[j, 2])
            qy = min(max(y, boxes[j, 1]), boxes[j, 3])
            dx, dy = x - qx, y - qy
            d = np.sqrt(dx * dx + dy * dy)
            if not d >= 1e-12:
                return False
            nx, ny = dx / d, dy / d
            normal[i, s, 0] = nx
            normal[i, s, 1] = ny
            # The numpy path's order of operations, so that both give the same offsets.
            offset[i, s] = qx * nx + qy * ny + inflation
            clearance[i, s] = d
    return True


def _boxes_in_window(
    bbox: np.ndarray, x0: float, y0: float, x1: float, y1: float, out: np.ndarray
) -> int:
    """The loop :func:`in_window` compiles."""
    count = 0
    for j in range(bbox.shape[1]):
        if bbox[2, j] >= x0 and bbox[0, j] <= x1 and bbox[3, j] >= y0 and bbox[1, j] <= y1:
            out[count] = j
            count += 1
    return count
