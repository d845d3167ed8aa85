"""Discs, optionally moving at constant velocity: :class:`Circle` and its :class:`Discs`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled import kernels
from linmpc.errors import ConfigError
from linmpc.obstacles.base import (
    Array,
    Group,
    IntArray,
    Shape,
    contiguous,
    finite,
    nearest_outputs,
    per_point,
)
from linmpc.obstacles.nlp import FAR

if TYPE_CHECKING:
    from planners import OccupancyGrid


@dataclass(frozen=True)
class Circle(Shape):
    """A disc, optionally moving at constant velocity.

    Parameters
    ----------
    x, y : float
        Centre in metres at time ``t0``.
    radius : float
        Radius in metres (>= 0).
    velocity : tuple of float
        (vx, vy) in m/s.
    t0 : float
        Time in seconds at which the centre is at (x, y).
    """

    x: float
    y: float
    radius: float
    velocity: tuple[float, float] = (0.0, 0.0)
    t0: float = 0.0

    group: ClassVar[type[Group]]
    nlp_size: ClassVar[int] = 3
    parked: ClassVar[tuple[float, ...]] = (FAR, FAR, 0.0)

    def __post_init__(self) -> None:
        for name in ("x", "y", "radius", "t0"):
            object.__setattr__(self, name, finite(f"circle {name}", getattr(self, name)))
        if self.radius < 0:
            raise ConfigError(f"circle radius must be >= 0 m, got {self.radius}")
        vel = tuple(self.velocity)
        if len(vel) != 2:
            raise ConfigError(f"circle velocity must be (vx, vy), got {self.velocity!r}")
        object.__setattr__(self, "velocity", (finite("vx", vel[0]), finite("vy", vel[1])))

    def center_at(self, t: float) -> tuple[float, float]:
        """Centre (x, y) in metres at time ``t`` in seconds.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        dt = t - self.t0
        return self.x + self.velocity[0] * dt, self.y + self.velocity[1] * dt

    def bounds(self, t: float = 0.0) -> tuple[float, float, float, float]:
        """Bounding box (xmin, ymin, xmax, ymax) in metres at time ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        cx, cy = self.center_at(t)
        return cx - self.radius, cy - self.radius, cx + self.radius, cy + self.radius

    def outline(self, t: float = 0.0) -> Array:
        """64 points on the circle at time ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        a = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
        cx, cy = self.center_at(t)
        return np.column_stack([cx + self.radius * np.cos(a), cy + self.radius * np.sin(a)])

    def cells(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` the disc overlaps (at its position at t = 0).

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid.
        """
        return grid.disc_cells(*self.center_at(0.0), self.radius)

    def nlp_params(self, t: float = 0.0) -> Array:
        """Centre and radius (cx, cy, r) at time ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        return np.array([*self.center_at(t), self.radius])

    @staticmethod
    def casadi_distance(ca: Any, x: Any, y: Any, params: Any, inflation: Any) -> Any:
        """The paper's constraint, ``|p - c| - (r + inflation)``.

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, y : casadi.SX
            Position.
        params : casadi.SX (3,)
            (cx, cy, r).
        inflation : float or casadi.SX
            Robot radius plus margin.
        """
        return ca.sqrt((x - params[0]) ** 2 + (y - params[1]) ** 2) - (params[2] + inflation)


class Discs(Group):
    """Circles packed into arrays: per disc (x, y, vx, vy, t0) and its radius.

    Parameters
    ----------
    members : sequence of Circle
        The discs.
    packed : (ndarray (k, 5), ndarray (k,)), optional
        Their rows and radii, when the caller has them (a subset's).
    """

    kind = Circle

    def __init__(self, members: Any, packed: tuple[Array, Array] | None = None) -> None:
        super().__init__(members)
        if packed is None:
            c = np.array([[d.x, d.y, d.velocity[0], d.velocity[1], d.t0] for d in self.members])
            packed = c.reshape(-1, 5), np.array([d.radius for d in self.members], dtype=float)
        self.c, self.r = packed
        self.moves = np.ascontiguousarray((self.c[:, 2] != 0.0) | (self.c[:, 3] != 0.0))
        self._moving = np.flatnonzero(self.moves)
        # Static discs: their centres at every time, once.
        self.static_centres = self.c[None, :, 0:2] if self._moving.size == 0 else None
        self.cluster_cache: dict[float, list[IntArray]] = {}

    def take(self, keep: IntArray) -> Discs:
        members = tuple(map(self.members.__getitem__, keep.tolist()))
        return Discs(members, (self.c[keep], self.r[keep]))

    def same(self, other: Group) -> bool:
        assert isinstance(other, Discs)
        pairs = ((self.c, other.c), (self.r, other.r))
        return all(a.shape == b.shape and np.array_equal(a, b) for a, b in pairs)

    def bbox(self) -> Array:
        c, r = self.c, self.r
        box = np.column_stack([c[:, 0] - r, c[:, 1] - r, c[:, 0] + r, c[:, 1] + r])
        return np.ascontiguousarray(box.T)

    def moving(self) -> IntArray:
        return self._moving

    def swept(self, times: Array) -> Array:
        t = np.asarray(times, dtype=float).reshape(-1)
        ends = self.centres(np.array([t.min(), t.max()]))[:, self._moving]
        r = self.r[self._moving, None]
        return np.vstack([(ends.min(axis=0) - r).T, (ends.max(axis=0) + r).T])

    def centres(self, t: Array) -> Array:
        """The centres at each time, (T, k, 2), metres.

        Parameters
        ----------
        t : ndarray (T,)
            Times in seconds.
        """
        c = self.c
        return np.asarray(c[None, :, 0:2] + c[None, :, 2:4] * (t[:, None, None] - c[None, :, 4:5]))

    def nearest(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        t, fb = per_point(t, (len(p),), "times"), per_point(fb, (len(p), 2), "fallback normal")
        kernel = kernels.get("disc_nearest")
        if kernel is not None:
            out = nearest_outputs(len(p), len(self.r))
            kernel(*contiguous(p, t, fb, self.c, self.r), *out)
            return out
        return on_discs(p, self.centres(t), self.r, fb)

    def nlp_params(self, times: Array, size: int) -> Array:
        centres = self.centres(times)
        radii = np.broadcast_to(self.r[None, :, None], (*centres.shape[:2], 1))
        return np.concatenate([centres, radii], axis=2)


Circle.group = Discs


def on_discs(p: Array, centre: Array, r: Array, fb: Array) -> tuple[Array, Array, Array]:
    """The discs' nearest surface points to each of ``p`` (P, k, 2), the unit normals towards
    the points (P, k, 2) and the clearances (P, k), metres: the geometry of
    :meth:`Discs.nearest`, for any discs (a point cloud's too).

    Parameters
    ----------
    p : ndarray (P, 2)
        Points, metres.
    centre : ndarray (P, k, 2) or (1, k, 2)
        The discs' centres at each point's time, metres.
    r : ndarray (k,)
        Their radii, metres.
    fb : ndarray (P, 2)
        The normal where a point is at a centre.
    """
    d = p[:, None, :] - centre
    dist = np.hypot(d[..., 0], d[..., 1])
    at_centre = dist < 1e-9
    if at_centre.any():
        safe = np.where(at_centre, 1.0, dist)
        n = np.where(at_centre[..., None], fb[:, None, :], d / safe[..., None])
    else:
        n = d / dist[..., None]
    return centre + n * r[None, :, None], n, dist - r[None, :]
