"""The grid searches compiled with numba (the ``fast`` extra of linmpc): A* and Lazy Theta*,
each one node at a time from a binary heap (:func:`heap_pop`, :func:`heap_push`).

The A* (:func:`heap_search`) searches the padded grid of :mod:`planners.astar` with the same
move bits, lengths and cell costs, so it minimises the same cost; with a consistent heuristic
(every one here at weight 1) a node is closed once, at its optimal cost, and the path is
optimal, as the frontier search's and csgraph's Dijkstra's are (``tests/test_astar.py``). Ties
between equally short paths may be broken differently. The Theta* (:func:`theta_search`) takes
the Python loop's steps in its order, so it gives its path exactly. How much faster both are:
:doc:`/benchmarks/planners`.

Without numba, or with the environment variable ``LINMPC_JIT=0`` (the switch linmpc's own
kernels read), both give None and :mod:`planners.astar` and :mod:`planners.anyangle` keep their
numpy, scipy and Python code. The kernels are compiled on first use, or read from numba's
cache (about half a second a process, which is why ``astar``'s "auto" takes the compiled
search only on large grids).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

HEURISTIC_CODES = {"octile": 0, "euclidean": 1, "manhattan": 2, "zero": 3}
"""The heuristics by the number the kernel takes."""

_loaded = False
_kernel: Callable[..., int] | None = None
_theta: Callable[..., int] | None = None
_sees_jit: Any = None
_pop: Any = None
_neighbours_jit: Any = None
_push: Any = None


def heap_search() -> Callable[..., int] | None:
    """The compiled search, or None (no numba, or ``LINMPC_JIT=0``).

    Called as ``kernel(bits, offsets, steps, masks, half_cost, start, goal, W, off_r, off_c,
    heuristic, weight, g_cost, parent)``: the padded grid's move ``bits`` (n,) uint8, the
    moves' flat ``offsets``, ``steps`` (lengths in cells) and bit ``masks``, ``half_cost``
    (n,) half of each cell's cost factor (empty: none), the flat ``start`` and ``goal``, the
    padded width ``W``, the goal's row and column offsets ``off_r`` and ``off_c`` by padded row
    and column, the heuristic's code (:data:`HEURISTIC_CODES`) and weight; it fills ``g_cost``
    (n,) (inf where not reached) and ``parent`` (n,) and returns the number of expansions, or
    -1 when the goal cannot be reached.
    """
    _load()
    return _kernel


def theta_search() -> Callable[..., int] | None:
    """The compiled Lazy Theta*, or None (no numba, or ``LINMPC_JIT=0``).

    Called as ``kernel(blocked, rows, cols, start, goal, cost, parent)``: ``blocked`` (rows *
    cols,) bool, the flat ``start`` and ``goal``; it fills ``cost`` (inf where not reached) and
    ``parent`` and returns the number of expansions, or -1 when the goal cannot be reached. It
    makes the same steps as :func:`planners.theta_star`'s Python loop, in the same order, so it
    gives the same path.
    """
    _load()
    return _theta


def _load() -> None:
    global _loaded, _kernel, _theta, _pop, _push, _sees_jit, _neighbours_jit
    if not _loaded:
        _loaded = True
        # The helpers the searches call, compiled first: numba reads them as globals.
        helpers = [_compile(f) for f in (heap_pop, heap_push, sees, neighbours)]
        _pop, _push, _sees_jit, _neighbours_jit = helpers
        if any(f is None for f in helpers):
            return
        _kernel, _theta = _compile(_search), _compile(_theta_search)


@contextlib.contextmanager
def disabled() -> Iterator[None]:
    """Within the block :func:`heap_search` gives None, as without numba: to compare the
    engines in one process (``benchmarks/planners.py``, the tests)."""
    global _kernel, _theta
    _load()
    saved = _kernel, _theta
    _kernel = _theta = None
    try:
        yield
    finally:
        _kernel, _theta = saved


def _compile(func: Callable[..., Any]) -> Callable[..., Any] | None:
    if os.environ.get("LINMPC_JIT", "1").strip() == "0":
        return None
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(cache=True, nogil=True)(func)
    except Exception:  # a numba that imports but cannot compile: the Python code serves
        return None


def heap_pop(
    heap_f: NDArray[np.float64], heap_k: NDArray[np.float64], heap_i: NDArray[np.int64], size: int
) -> int:
    """Remove the root of a binary heap of ``size`` entries ordered by (f, key); return the
    new size. The searches' heap: (f, -g) for A*, (f, cell) for Theta*.

    Parameters
    ----------
    heap_f, heap_k, heap_i : ndarray
        The entries' f, key and item.
    size : int
        Entries in use.
    """
    size -= 1
    if size:
        lf, lk, li = heap_f[size], heap_k[size], heap_i[size]
        k = 0
        while True:
            child = 2 * k + 1
            if child >= size:
                break
            other = child + 1
            if other < size and (
                heap_f[other] < heap_f[child]
                or (heap_f[other] == heap_f[child] and heap_k[other] < heap_k[child])
            ):
                child = other
            if heap_f[child] < lf or (heap_f[child] == lf and heap_k[child] < lk):
                heap_f[k], heap_k[k], heap_i[k] = heap_f[child], heap_k[child], heap_i[child]
                k = child
            else:
                break
        heap_f[k], heap_k[k], heap_i[k] = lf, lk, li
    return size


def heap_push(
    heap_f: NDArray[np.float64],
    heap_k: NDArray[np.float64],
    heap_i: NDArray[np.int64],
    size: int,
    f: float,
    key: float,
    item: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64], int]:
    """Add the entry (``f``, ``key``, ``item``) to the heap (see :func:`heap_pop`), its arrays
    doubled when full; return them and the new size.

    Parameters
    ----------
    heap_f, heap_k, heap_i, size
        The heap, as :func:`heap_pop` takes it.
    f, key : float
        The entry's order.
    item : int
        Its cell.
    """
    if size == heap_f.size:
        cap = 2 * heap_f.size
        grown_f, grown_k, grown_i = np.empty(cap), np.empty(cap), np.empty(cap, np.int64)
        grown_f[:size], grown_k[:size], grown_i[:size] = heap_f, heap_k, heap_i
        heap_f, heap_k, heap_i = grown_f, grown_k, grown_i
    k = size
    while k:
        up = (k - 1) // 2
        if heap_f[up] > f or (heap_f[up] == f and heap_k[up] > key):
            heap_f[k], heap_k[k], heap_i[k] = heap_f[up], heap_k[up], heap_i[up]
            k = up
        else:
            break
    heap_f[k], heap_k[k], heap_i[k] = f, key, item
    return heap_f, heap_k, heap_i, size + 1


def _search(
    bits: NDArray[np.uint8],
    offsets: NDArray[np.int64],
    steps: NDArray[np.float64],
    masks: NDArray[np.uint8],
    half_cost: NDArray[np.float64],
    start: int,
    goal: int,
    W: int,
    off_r: NDArray[np.int64],
    off_c: NDArray[np.int64],
    heuristic: int,
    weight: float,
    g_cost: NDArray[np.float64],
    parent: NDArray[np.int64],
) -> int:
    """A* from ``start`` to ``goal`` (see :func:`heap_search`); plain Python, numba compiles it."""
    n = bits.size
    closed = np.zeros(n, dtype=np.bool_)
    heap_f, heap_k = np.empty(1024), np.empty(1024)
    heap_i = np.empty(1024, dtype=np.int64)
    g_cost[:] = np.inf
    g_cost[start] = 0.0
    parent[start] = start
    costed = half_cost.size > 0
    root2 = np.sqrt(2.0)
    heap_f[0], heap_k[0], heap_i[0] = 0.0, 0.0, start
    size = 1
    expanded = 0
    while size:
        # The least f; of equal ones the larger g (the deeper node): the key is -g.
        g, node = -heap_k[0], heap_i[0]
        size = _pop(heap_f, heap_k, heap_i, size)
        if closed[node] or g > g_cost[node]:
            continue  # a stale entry: the node was reached more cheaply since
        closed[node] = True
        expanded += 1
        if node == goal:
            return expanded
        b = bits[node]
        for m in range(offsets.size):
            if not (b & masks[m]):
                continue
            nxt = node + offsets[m]
            if closed[nxt]:
                continue
            step = steps[m]
            if costed:
                step = step * (half_cost[node] + half_cost[nxt])
            cand = g + step
            if cand >= g_cost[nxt]:
                continue
            g_cost[nxt] = cand
            parent[nxt] = node
            dr = off_r[nxt // W]
            dc = off_c[nxt % W]
            if heuristic == 0:
                h = dr + dc + (root2 - 2.0) * min(dr, dc)
            elif heuristic == 1:
                h = np.sqrt(dr * dr + dc * dc)
            elif heuristic == 2:
                h = float(dr + dc)
            else:
                h = 0.0
            heap_f, heap_k, heap_i, size = _push(
                heap_f, heap_k, heap_i, size, cand + weight * h, -cand, nxt
            )
    return -1


def search(
    bits: NDArray[np.uint8],
    offsets: NDArray[np.int64],
    steps: NDArray[np.float64],
    masks: NDArray[np.uint8],
    half_cost: NDArray[np.float64] | None,
    start: int,
    goal: int,
    W: int,
    off_r: NDArray[np.int64],
    off_c: NDArray[np.int64],
    heuristic: str,
    weight: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64], int] | None:
    """Run the compiled search: ``g_cost``, ``parent`` and the expansions (-1: no path), or
    None without the kernel.

    Parameters
    ----------
    bits, offsets, steps, masks, half_cost, start, goal, W, off_r, off_c
        As :func:`heap_search` takes them (``half_cost`` None: no cell costs).
    heuristic : str
        A name of :data:`HEURISTIC_CODES`.
    weight : float
        The heuristic's weight, >= 1.
    """
    kernel = heap_search()
    if kernel is None:
        return None
    n = bits.size
    g_cost = np.empty(n)
    parent = np.empty(n, dtype=np.int64)
    costs = np.zeros(0) if half_cost is None else np.ascontiguousarray(half_cost, dtype=float)
    args: tuple[Any, ...] = (
        np.ascontiguousarray(bits),
        np.ascontiguousarray(offsets, dtype=np.int64),
        np.ascontiguousarray(steps, dtype=float),
        np.ascontiguousarray(masks, dtype=np.uint8),
        costs,
        int(start),
        int(goal),
        int(W),
        np.ascontiguousarray(off_r, dtype=np.int64),
        np.ascontiguousarray(off_c, dtype=np.int64),
        HEURISTIC_CODES[heuristic],
        float(weight),
        g_cost,
        parent,
    )
    expanded = int(kernel(*args))
    return g_cost, parent, expanded


def sees(blocked: NDArray[np.bool_], cols: int, a: int, b: int) -> bool:
    """Whether the segment between the centres of the flat cells ``a`` and ``b`` of a grid
    ``cols`` wide crosses only free cells (every cell it passes through; through a corner,
    both cells beside it): :func:`planners.line_of_sight`'s test, in Python or compiled.

    Parameters
    ----------
    blocked : ndarray of bool (rows * cols,)
        The grid's blocked cells, flat.
    cols : int
        The grid's width.
    a, b : int
        The end cells, flat.
    """
    r0, c0 = a // cols, a % cols
    r1, c1 = b // cols, b % cols
    dr, dc = r1 - r0, c1 - c0
    step_r = (dr > 0) - (dr < 0)
    step_c = (dc > 0) - (dc < 0)
    t_dr = 1.0 / abs(dr) if dr else np.inf
    t_dc = 1.0 / abs(dc) if dc else np.inf
    t_r = 0.5 * t_dr
    t_c = 0.5 * t_dc
    r, c = r0, c0
    while True:
        if blocked[r * cols + c]:
            return False
        if r == r1 and c == c1:
            return True
        if abs(t_r - t_c) < 1e-12:
            if blocked[(r + step_r) * cols + c] or blocked[r * cols + c + step_c]:
                return False
            r += step_r
            c += step_c
            t_r += t_dr
            t_c += t_dc
        elif t_r < t_c:
            r += step_r
            t_r += t_dr
        else:
            c += step_c
            t_c += t_dc


def neighbours(blocked: Any, rows: int, cols: int, cell: int, out: Any, lengths: Any) -> int:
    """The allowed 8-connected moves from the flat ``cell`` of a ``rows`` x ``cols`` grid (no
    corner cutting), in a fixed order: their cells written to ``out`` and their lengths (1 or
    sqrt 2 cells) to ``lengths``; returns how many. Lazy Theta*'s moves, in Python (lists) or
    compiled (arrays).

    Parameters
    ----------
    blocked : sequence of bool (rows * cols,)
        The grid's blocked cells, flat.
    rows, cols : int
        The grid's shape.
    cell : int
        The flat cell moved from.
    out, lengths : mutable sequences of at least 8
        Filled with the moves' cells and lengths.
    """
    r, c = cell // cols, cell % cols
    count = 0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            rr, cc = r + dr, c + dc
            if (dr == 0 and dc == 0) or not (0 <= rr < rows and 0 <= cc < cols):
                continue
            if blocked[rr * cols + cc]:
                continue
            if dr and dc:
                if blocked[(r + dr) * cols + c] or blocked[r * cols + c + dc]:
                    continue
                lengths[count] = SQRT2
            else:
                lengths[count] = 1.0
            out[count] = rr * cols + cc
            count += 1
    return count


SQRT2 = float(np.sqrt(2.0))


def _theta_search(
    blocked: NDArray[np.bool_],
    rows: int,
    cols: int,
    start: int,
    goal: int,
    cost: NDArray[np.float64],
    parent: NDArray[np.int64],
) -> int:
    """Lazy Theta* (see :func:`theta_search`); plain Python, numba compiles it. The heap orders
    entries by (f, cell), as Python's heapq orders the tuples of the Python loop."""
    closed = np.zeros(rows * cols, dtype=np.bool_)
    cost[:] = np.inf
    cost[start] = 0.0
    parent[start] = start
    heap_f, heap_k = np.empty(1024), np.empty(1024)
    heap_i = np.empty(1024, dtype=np.int64)
    gr, gc = goal // cols, goal % cols
    heap_f[0] = np.sqrt(float((start // cols - gr) ** 2 + (start % cols - gc) ** 2))
    heap_k[0], heap_i[0] = float(start), start
    size = 1
    expanded = 0
    nb = np.empty(8, dtype=np.int64)
    nb_step = np.empty(8)
    while size:
        cur = heap_i[0]
        size = _pop(heap_f, heap_k, heap_i, size)
        if closed[cur]:
            continue
        count = _neighbours_jit(blocked, rows, cols, cur, nb, nb_step)
        if not _sees_jit(blocked, cols, parent[cur], cur):
            best, best_n = np.inf, -1
            for j in range(count):
                n = nb[j]
                if closed[n]:
                    value = cost[n] + nb_step[j]
                    if value < best or (value == best and n < best_n):
                        best, best_n = value, n
            cost[cur], parent[cur] = best, best_n
        closed[cur] = True
        expanded += 1
        if cur == goal:
            return expanded
        top = parent[cur]
        tr, tc = top // cols, top % cols
        for j in range(count):
            n = nb[j]
            if closed[n]:
                continue
            nr, nc = n // cols, n % cols
            new = cost[top] + np.sqrt(float((tr - nr) ** 2 + (tc - nc) ** 2))
            if new < cost[n]:
                cost[n], parent[n] = new, top
                fn = new + np.sqrt(float((nr - gr) ** 2 + (nc - gc) ** 2))
                heap_f, heap_k, heap_i, size = _push(heap_f, heap_k, heap_i, size, fn, float(n), n)
    return -1
