"""A* with a binary heap, compiled with numba (the ``fast`` extra of linmpc).

One node at a time from a heap, as the textbook has it: in compiled code the per-node cost is a
few nanoseconds, so this beats the frontier search of :mod:`planners.astar` (numpy, a Python
loop per round) on every map, broad or thin. It searches the same padded grid with the same
move bits, lengths and cell costs, so it minimises the same cost; with a consistent heuristic
(every one here at weight 1) a node is closed once, at its optimal cost, and the path is
optimal, as the frontier search's and csgraph's Dijkstra's are (``tests/test_astar.py``). Ties
between equally short paths may be broken differently.

Without numba, or with the environment variable ``LINMPC_JIT=0`` (the switch linmpc's own
kernels read), :func:`heap_search` gives None and :func:`planners.astar` keeps its numpy and
scipy engines. The kernel is compiled on first use, or read from numba's cache.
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
    global _loaded, _kernel
    if not _loaded:
        _loaded = True
        _kernel = _compile()
    return _kernel


@contextlib.contextmanager
def disabled() -> Iterator[None]:
    """Within the block :func:`heap_search` gives None, as without numba: to compare the
    engines in one process (``benchmarks/planners.py``, the tests)."""
    global _kernel
    saved = heap_search()
    _kernel = None
    try:
        yield
    finally:
        _kernel = saved


def _compile() -> Callable[..., int] | None:
    if os.environ.get("LINMPC_JIT", "1").strip() == "0":
        return None
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(cache=True, nogil=True)(_search)
    except Exception:  # a numba that imports but cannot compile: the numpy engines serve
        return None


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
    cap = 1024
    heap_f = np.empty(cap)
    heap_g = np.empty(cap)
    heap_i = np.empty(cap, dtype=np.int64)
    g_cost[:] = np.inf
    g_cost[start] = 0.0
    parent[start] = start
    costed = half_cost.size > 0
    root2 = np.sqrt(2.0)
    moves = offsets.size
    # The start's entry; every push below is the same sift-up.
    heap_f[0], heap_g[0], heap_i[0] = 0.0, 0.0, start
    size = 1
    expanded = 0
    while size:
        # Pop the least f (ties: the larger g, the deeper node, first).
        g, node = heap_g[0], heap_i[0]
        size -= 1
        if size:
            lf, lg, li = heap_f[size], heap_g[size], heap_i[size]
            k = 0
            while True:
                child = 2 * k + 1
                if child >= size:
                    break
                other = child + 1
                if other < size and (
                    heap_f[other] < heap_f[child]
                    or (heap_f[other] == heap_f[child] and heap_g[other] > heap_g[child])
                ):
                    child = other
                if heap_f[child] < lf or (heap_f[child] == lf and heap_g[child] > lg):
                    heap_f[k], heap_g[k], heap_i[k] = heap_f[child], heap_g[child], heap_i[child]
                    k = child
                else:
                    break
            heap_f[k], heap_g[k], heap_i[k] = lf, lg, li
        if closed[node] or g > g_cost[node]:
            continue  # a stale entry: the node was reached more cheaply since
        closed[node] = True
        expanded += 1
        if node == goal:
            return expanded
        b = bits[node]
        for m in range(moves):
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
            fn = cand + weight * h
            if size == cap:
                cap *= 2
                grown_f, grown_g, grown_i = np.empty(cap), np.empty(cap), np.empty(cap, np.int64)
                grown_f[:size], grown_g[:size], grown_i[:size] = heap_f, heap_g, heap_i
                heap_f, heap_g, heap_i = grown_f, grown_g, grown_i
            k = size
            size += 1
            while k:
                up = (k - 1) // 2
                if heap_f[up] > fn or (heap_f[up] == fn and heap_g[up] < cand):
                    heap_f[k], heap_g[k], heap_i[k] = heap_f[up], heap_g[up], heap_i[up]
                    k = up
                else:
                    break
            heap_f[k], heap_g[k], heap_i[k] = fn, cand, nxt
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
