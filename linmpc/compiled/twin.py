"""A compiled twin (:class:`Twin`): a loop in numba's subset of Python, the numba signature it is
compiled for, and the numpy code it stands in for, to the last bit.

Each loop's module declares its twin beside it; :mod:`linmpc.compiled.kernels` gathers them
(:func:`~linmpc.compiled.kernels.twins`), compiles them and hands them out by name, and the tests
check every twin against its numpy code on generated inputs (``tests/test_twins.py``). This
module imports nothing of linmpc."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Twin:
    """A loop and the numpy code it gives the same numbers as.

    Parameters
    ----------
    name : str
        The kernel's name (:func:`linmpc.compiled.kernels.get`).
    loop : callable
        The loop: plain Python on arrays, in numba's subset.
    signature : str
        The numba signature it is compiled for (C-ordered arrays).
    numpy : str
        The numpy code it stands in for, as ``"module:qualname"``: the function (or method)
        that runs the loop where it is loaded, and its own numpy code where it is not.
    helpers : tuple of callable
        Functions of the loop's module that the loop calls: compiled with it, for its numba
        code only (the module keeps its plain Python).
    """

    name: str
    loop: Callable[..., Any]
    signature: str
    numpy: str
    helpers: tuple[Callable[..., Any], ...] = ()
