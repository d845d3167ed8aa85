"""What every obstacle kind gives: the :class:`Obstacle` protocol, one obstacle's own answers
(:class:`Shape`), and the obstacles of one kind packed into arrays for vectorised work
(:class:`Group`), which is what an :class:`~linmpc.obstacles.ObstacleSet` holds.

A new kind is one module with its shape (a frozen dataclass, :class:`Shape`) and its group (a
:class:`Group` subclass), and one line in :data:`linmpc.obstacles.set.KINDS`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.errors import ConfigError

if TYPE_CHECKING:
    from planners import OccupancyGrid

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def finite(name: str, value: object) -> float:
    """``value`` as a float, or a :class:`~linmpc.errors.ConfigError` naming ``name``: a
    finite number within :data:`linmpc.defaults.MAX_COORDINATE` of zero.

    Parameters
    ----------
    name : str
        The field, for the message.
    value : object
        A finite number.
    """
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    if abs(v) > defaults.MAX_COORDINATE:
        raise ConfigError(f"{name} must be within {defaults.MAX_COORDINATE:g} of 0, got {value!r}")
    return v


class Obstacle(Protocol):
    """What every obstacle kind gives (:class:`~linmpc.obstacles.Circle`,
    :class:`~linmpc.obstacles.Box`, :class:`~linmpc.obstacles.Polygon`).

    The per-obstacle methods are for inspection and for your own code; the tracker works on an
    :class:`~linmpc.obstacles.ObstacleSet`, which computes the same quantities for all
    obstacles of a kind at once (each kind's :class:`Group`).

    Attributes
    ----------
    nlp_size : int
        Length of :meth:`nlp_params` (for a polygon, per vertex count).
    parked : tuple of float
        :meth:`nlp_params` of an empty NMPC slot: an obstacle far from everything.
    """

    parked: ClassVar[tuple[float, ...]]

    def bounds(self, t: float = 0.0) -> tuple[float, float, float, float]:
        """Bounding box (xmin, ymin, xmax, ymax) in metres at time ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        ...

    def nearest(self, points: ArrayLike, times: ArrayLike) -> tuple[Array, Array, Array]:
        """Nearest surface point (P, 2), unit normal towards each point (P, 2) and clearance
        (P,) in metres, negative inside.

        Parameters
        ----------
        points : array (P, 2)
            Query points in metres.
        times : array (P,)
            Their times in seconds.
        """
        ...

    def cut(self, points: ArrayLike, times: ArrayLike, inflation: float) -> tuple[Array, Array]:
        """The tangent cut ``n' p >= b`` at the nearest point that keeps a disc of radius
        ``inflation`` off the obstacle: normals (P, 2) and offsets b (P,).

        Parameters
        ----------
        points : array (P, 2)
            Points in metres.
        times : array (P,)
            Their times in seconds.
        inflation : float
            Robot radius plus margin, metres.
        """
        ...

    def cells(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` whose squares it overlaps (at its position at t = 0).

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid.
        """
        ...

    def outline(self, t: float = 0.0) -> Array:
        """Its boundary at time ``t`` as a closed polygon's vertices (k, 2), for drawing.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        ...

    @property
    def nlp_size(self) -> int:
        """Length of :meth:`nlp_params`."""
        ...

    def nlp_params(self, t: float = 0.0) -> Array:
        """Its parameters for :meth:`casadi_distance` at time ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        ...

    @staticmethod
    def casadi_distance(ca: Any, x: Any, y: Any, params: Any, inflation: Any) -> Any:
        """A smooth CasADi expression that is >= 0 only when a disc of radius ``inflation``
        at (x, y) keeps clear of the obstacle with these parameters (the NMPC's constraint).

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, y : casadi.SX
            Position.
        params : casadi.SX
            The obstacle's :meth:`nlp_params`.
        inflation : float or casadi.SX
            Robot radius plus margin, metres.
        """
        ...


class Group(ABC):
    """The obstacles of one kind, packed into arrays.

    Every per-obstacle result has one column per member, in the members' order.

    Parameters
    ----------
    members : sequence
        Obstacles of the group's kind.
    """

    kind: ClassVar[type]
    """The shape class of the members."""

    def __init__(self, members: Sequence[Any]) -> None:
        self.members: tuple[Any, ...] = tuple(members)

    def __len__(self) -> int:
        return len(self.members)

    @abstractmethod
    def take(self, keep: IntArray) -> Group:
        """The group of the members ``keep`` (increasing positions).

        Parameters
        ----------
        keep : ndarray of int
            Positions of the members kept.
        """

    @abstractmethod
    def same(self, other: Group) -> bool:
        """Whether ``other`` holds the same obstacles in the same order.

        Parameters
        ----------
        other : Group
            A group of the same kind.
        """

    @abstractmethod
    def bbox(self) -> Array:
        """Bounding boxes (4, k), C-ordered: rows x0, y0, x1, y1, metres (a moving disc's at
        its t0)."""

    def moving(self) -> IntArray:
        """Positions of the members that move (none for a static kind)."""
        return np.zeros(0, dtype=np.intp)

    def swept(self, times: Array) -> Array:
        """Bounding boxes (4, k_moving) of the moving members over the span of ``times``.

        Parameters
        ----------
        times : ndarray
            Times in seconds.
        """
        return np.zeros((4, 0))

    @abstractmethod
    def nearest(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        """Nearest surface points (P, k, 2), unit normals towards the points (P, k, 2) and
        clearances (P, k), metres, negative inside.

        Parameters
        ----------
        p : ndarray (P, 2)
            Points, metres.
        t : ndarray (P,)
            Their times, seconds.
        fb : ndarray (P, 2)
            The normal to use where a point has no direction from the obstacle (a disc's
            centre).
        """

    def tangents(self, p: Array, t: Array, inflation: float) -> tuple[Array, Array, Array]:
        """The half-planes ``n' p >= b`` tangent to each member grown by ``inflation``, at its
        point nearest to each point: unit normals (P, k, 2), offsets (P, k) and the points'
        clearances (P, k).

        Parameters
        ----------
        p : ndarray (P, 2)
            Points, metres.
        t : ndarray (P,)
            Their times, seconds.
        inflation : float
            Robot radius plus margin, metres.
        """
        surface, normal, clearance = self.nearest(p, t, _plus_x(len(p)))
        offset = np.einsum("pnd,pnd->pn", normal, surface) + inflation
        return normal, offset, clearance

    def nearest_tangents(
        self, p: Array, inflation: float, slots: int
    ) -> tuple[Array, Array, Array, IntArray] | None:
        """The :meth:`tangents` of the ``slots`` members nearest to each point, when the kind has
        a faster way to them than taking every member's (a map's boxes); None otherwise.

        Parameters
        ----------
        p : ndarray (P, 2)
            Points, metres.
        inflation : float
            Robot radius plus margin, metres.
        slots : int
            Cuts per point (fewer than the members).
        """
        return None

    def nlp_params(self, times: Array, size: int) -> Array:
        """The members' NMPC parameters, each resized to ``size``: (1, k, size), or
        (T, k, size) for a kind that moves.

        Parameters
        ----------
        times : ndarray (T,)
            Times of the stages, seconds.
        size : int
            Parameters per slot.
        """
        return np.array([np.resize(ob.nlp_params(), size) for ob in self.members])[None]


def _plus_x(n: int) -> Array:
    return np.tile([1.0, 0.0], (n, 1))


class Shape:
    """One obstacle's answers (:meth:`nearest`, :meth:`cut`) through its kind's :class:`Group`
    of just itself, so each kind's geometry is written once, vectorised.

    Attributes
    ----------
    group : type
        The kind's :class:`Group` class.
    """

    group: ClassVar[type[Group]]

    def nearest(self, points: ArrayLike, times: ArrayLike) -> tuple[Array, Array, Array]:
        p, t = as_shape(points, (-1, 2), "points"), as_shape(times, (-1,), "times")
        q, n, d = self.group((self,)).nearest(p, t, _plus_x(len(p)))
        return q[:, 0], n[:, 0], d[:, 0]

    def cut(self, points: ArrayLike, times: ArrayLike, inflation: float) -> tuple[Array, Array]:
        q, n, _ = self.nearest(points, times)
        return n, np.einsum("pd,pd->p", n, q) + inflation

    nearest.__doc__ = Obstacle.nearest.__doc__
    cut.__doc__ = Obstacle.cut.__doc__


def nearest_outputs(points: int, obstacles: int) -> tuple[Array, Array, Array]:
    """Empty arrays for a group's ``nearest`` from a compiled loop: surface (P, k, 2), normal
    (P, k, 2), clearance (P, k).

    Parameters
    ----------
    points, obstacles : int
        P and k.
    """
    return (
        np.empty((points, obstacles, 2)),
        np.empty((points, obstacles, 2)),
        np.empty((points, obstacles)),
    )


def as_shape(values: ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    """``values`` reshaped to ``shape`` (-1 for any length) as float64, or a
    :class:`~linmpc.errors.ConfigError` naming ``name`` and the value.

    Parameters
    ----------
    values : array
        Numbers.
    shape : tuple of int
        The shape, as for ``numpy.reshape``: ``(-1, 2)`` for points, ``(2,)`` for one.
    name : str
        The argument, for the message.
    """
    try:
        return np.asarray(values, dtype=np.float64).reshape(shape)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be numbers of shape {shape}, got {values!r}") from None


def per_point(values: ArrayLike, shape: tuple[int, ...], name: str) -> Array:
    """``values`` as an array of ``shape`` (C-ordered float64): as it is, or one value (or one
    row) for every point; a :class:`~linmpc.errors.ConfigError` naming ``name`` otherwise. The
    compiled loops read one per point, and must not read past the end.

    Parameters
    ----------
    values : array
        Per point, or one for all.
    shape : tuple of int
        (P,) or (P, d).
    name : str
        The argument, for the message.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.shape == shape:
        return np.ascontiguousarray(v)
    if v.size == int(np.prod(shape[1:])):  # one for every point
        return np.ascontiguousarray(np.broadcast_to(v.reshape(shape[1:]), shape))
    raise ConfigError(
        f"{name} must have shape {shape} (one per point) or one for all, got {v.shape}"
    )


def contiguous(*arrays: Array) -> tuple[Array, ...]:
    """``arrays`` as writable C-ordered float64 (copies only where they are not), for a
    compiled loop.

    Parameters
    ----------
    *arrays : ndarray
        Arrays of numbers.
    """
    out = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
    # A compiled loop's signature takes writable arrays; a read-only one (a Points' own) is
    # copied.
    return tuple(a if a.flags.writeable else a.copy() for a in out)
