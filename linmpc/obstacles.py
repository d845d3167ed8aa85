"""Obstacles seen by the controller, and the half-plane cuts tangent to them.

Three kinds: a disc (:class:`Circle`), which may move at constant velocity; an axis-aligned box
(:class:`Box`); a convex polygon (:class:`Polygon`). For a point p, each obstacle gives its
nearest surface point q, the unit normal n from q towards p and the clearance ``|p - q|``
(negative inside). The MPC keeps the robot on the far side of the tangent line through q:
``n' p >= n' q + r_robot + margin``.

Every kind follows the :class:`Obstacle` protocol (its bounding box, nearest point and clearance,
tangent cut, the cells it blocks, and the parameters and CasADi expression of its distance for
the NMPC). An :class:`ObstacleSet` packs each kind into arrays for vectorised work and exposes
its obstacles in column order (:attr:`ObstacleSet.obstacles`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import kernels
from linmpc.errors import ConfigError

if TYPE_CHECKING:
    from planners import OccupancyGrid

Array = NDArray[np.float64]

_BLOCK_PAIRS = 250_000  # point-obstacle pairs per block of least_clearance (~40 MB)
_LOCAL_POINTS = 256  # consecutive points that least_clearance takes against their neighbours
_LOCAL_REACH = 1.0  # m: how near an obstacle's bounding box must come to be a neighbour
_WINDOW_CELL = 1.0  # m: near() rounds its window out to these cells (a superset: still exact)
_SUBSET_CACHE = 64  # distinct subsets that near() keeps per set
_WINDOW_CACHE = 256  # windows that near() remembers the subset of, per set with nothing moving
_EXACT_NEAR = 64  # near() tests a set of up to this many obstacles without rounding
_SELECT_BY_MIN = 32  # columns beyond which _smallest takes k argmins rather than argpartition
SHARPNESS = 50.0
"""1/m: sharpness of the smooth maxima in the NMPC's box and polygon distances."""


def _num(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return v


class Obstacle(Protocol):
    """What every obstacle kind gives (:class:`Circle`, :class:`Box`, :class:`Polygon`).

    The per-obstacle methods are for inspection and for your own code; the tracker works on an
    :class:`ObstacleSet`, which computes the same quantities for all obstacles of a kind at once.

    Attributes
    ----------
    nlp_size : int
        Length of :meth:`nlp_params` (for a polygon, per vertex count).
    """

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


class _Single:
    """The protocol's per-obstacle methods, through a one-obstacle :class:`ObstacleSet` (so
    each kind's geometry is written once, vectorised)."""

    def nearest(self, points: ArrayLike, times: ArrayLike) -> tuple[Array, Array, Array]:
        q, n, d = ObstacleSet([cast("Obstacle", self)]).nearest(points, times)
        return q[:, 0], n[:, 0], d[:, 0]

    def cut(self, points: ArrayLike, times: ArrayLike, inflation: float) -> tuple[Array, Array]:
        q, n, _ = self.nearest(points, times)
        return n, np.einsum("pd,pd->p", n, q) + inflation

    nearest.__doc__ = Obstacle.nearest.__doc__
    cut.__doc__ = Obstacle.cut.__doc__


@dataclass(frozen=True)
class Circle(_Single):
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

    def __post_init__(self) -> None:
        for name in ("x", "y", "radius", "t0"):
            object.__setattr__(self, name, _num(f"circle {name}", getattr(self, name)))
        if self.radius < 0:
            raise ConfigError(f"circle radius must be >= 0 m, got {self.radius}")
        vel = tuple(self.velocity)
        if len(vel) != 2:
            raise ConfigError(f"circle velocity must be (vx, vy), got {self.velocity!r}")
        object.__setattr__(self, "velocity", (_num("vx", vel[0]), _num("vy", vel[1])))

    def center_at(self, t: float) -> tuple[float, float]:
        """Centre (x, y) in metres at time ``t`` in seconds.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        dt = t - self.t0
        return self.x + self.velocity[0] * dt, self.y + self.velocity[1] * dt

    nlp_size: ClassVar[int] = 3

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


@dataclass(frozen=True)
class Box(_Single):
    """An axis-aligned box [x0, x1] x [y0, y1] in metres.

    Attributes
    ----------
    x0, y0 : float
        Lower-left corner in metres.
    x1, y1 : float
        Upper-right corner in metres.
    """

    x0: float
    y0: float
    x1: float
    y1: float

    def __post_init__(self) -> None:
        vals = [_num(f"box {n}", getattr(self, n)) for n in ("x0", "y0", "x1", "y1")]
        x0, x1 = sorted((vals[0], vals[2]))
        y0, y1 = sorted((vals[1], vals[3]))
        for name, v in zip(("x0", "y0", "x1", "y1"), (x0, y0, x1, y1), strict=True):
            object.__setattr__(self, name, v)

    nlp_size: ClassVar[int] = 4

    def bounds(self, t: float = 0.0) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1).

        Parameters
        ----------
        t : float
            Unused: a box does not move.
        """
        return self.x0, self.y0, self.x1, self.y1

    def outline(self, t: float = 0.0) -> Array:
        """The four corners, counter-clockwise.

        Parameters
        ----------
        t : float
            Unused.
        """
        x0, y0, x1, y1 = self.x0, self.y0, self.x1, self.y1
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])

    def cells(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` the box overlaps.

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid.
        """
        return grid.box_cells(self.x0, self.y0, self.x1, self.y1)

    def nlp_params(self, t: float = 0.0) -> Array:
        """Centre and half sizes (cx, cy, hx, hy).

        Parameters
        ----------
        t : float
            Unused.
        """
        return np.array(
            [
                0.5 * (self.x0 + self.x1),
                0.5 * (self.y0 + self.y1),
                0.5 * (self.x1 - self.x0),
                0.5 * (self.y1 - self.y0),
            ]
        )

    @staticmethod
    def casadi_distance(ca: Any, x: Any, y: Any, params: Any, inflation: Any) -> Any:
        """``|| softplus(|p - c| - h) || - inflation``: the distance to the box with a smooth
        maximum, which overstates it by at most 1.4 cm.

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, y : casadi.SX
            Position.
        params : casadi.SX (4,)
            (cx, cy, hx, hy).
        inflation : float or casadi.SX
            Robot radius plus margin.
        """
        ax = ca.sqrt((x - params[0]) ** 2 + 1e-9) - params[2]
        ay = ca.sqrt((y - params[1]) ** 2 + 1e-9) - params[3]
        return ca.sqrt(_softplus(ca, ax) ** 2 + _softplus(ca, ay) ** 2 + 1e-12) - inflation


def _softplus(ca: Any, v: Any) -> Any:
    """``log(1 + e^(kv)) / k`` with k = :data:`SHARPNESS`, written so it cannot overflow."""
    return ca.fmax(v, 0) + ca.log1p(ca.exp(-SHARPNESS * ca.fabs(v))) / SHARPNESS


@dataclass(frozen=True)
class Polygon(_Single):
    """A convex polygon.

    Parameters
    ----------
    points : sequence of (x, y)
        Vertices in metres, counter-clockwise or clockwise (stored counter-clockwise). A vertex
        on the straight line between its neighbours is dropped.

    Raises
    ------
    ConfigError
        Fewer than three vertices, a zero area, a repeated vertex, or a polygon that is not
        convex (a reflex vertex or one that winds round more than once).
    """

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(
                f"polygon points must be (x, y) numbers, got {self.points!r}"
            ) from None
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
            raise ConfigError(f"a polygon needs 3 or more (x, y) points, got {self.points!r}")
        if not np.isfinite(pts).all():
            raise ConfigError(f"polygon points must be finite, got {self.points!r}")
        scale = max(1.0, float(np.abs(pts).max()))
        if (np.hypot(*(np.roll(pts, -1, axis=0) - pts).T) <= 1e-9 * scale).any():
            raise ConfigError(f"polygon has a repeated vertex: {self.points!r}")
        area = 0.5 * float(
            np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
        )
        if abs(area) <= 1e-9 * scale**2:
            raise ConfigError(f"polygon is degenerate (zero area): {self.points!r}")
        if area < 0:
            pts = pts[::-1]
        edge = np.roll(pts, -1, axis=0) - pts
        turn = edge[:, 0] * np.roll(edge[:, 1], -1) - edge[:, 1] * np.roll(edge[:, 0], -1)
        tol = 1e-12 * scale**2
        if (turn < -tol).any():
            raise ConfigError(f"polygon is not convex: {self.points!r}")
        pts = pts[np.roll(turn > tol, 1)]  # drop vertices on a straight line
        heading = np.arctan2(*(np.roll(pts, -1, axis=0) - pts)[:, ::-1].T)
        winding = float(np.sum(_wrap(np.roll(heading, -1) - heading)))
        if abs(winding - 2.0 * np.pi) > 1e-6:
            raise ConfigError(
                f"polygon is not convex (it winds round more than once): {self.points!r}"
            )
        object.__setattr__(self, "points", tuple((float(x), float(y)) for x, y in pts))

    @property
    def vertices(self) -> Array:
        """Vertices (k, 2) in metres, counter-clockwise."""
        return np.array(self.points)

    def halfplanes(self) -> Array:
        """Edges as half-planes (k, 3): unit outward normal (nx, ny) and offset d, the polygon
        being ``n' p <= d`` for every edge."""
        v = self.vertices
        e = np.roll(v, -1, axis=0) - v
        n = np.column_stack([e[:, 1], -e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]
        return np.column_stack([n, np.einsum("kd,kd->k", n, v)])

    @property
    def nlp_size(self) -> int:
        """7 per edge: its half-plane and its two ends."""
        return 7 * len(self.points)

    def bounds(self, t: float = 0.0) -> tuple[float, float, float, float]:
        """Bounding box (xmin, ymin, xmax, ymax) in metres.

        Parameters
        ----------
        t : float
            Unused: a polygon does not move.
        """
        v = self.vertices
        x0, y0 = v.min(axis=0)
        x1, y1 = v.max(axis=0)
        return float(x0), float(y0), float(x1), float(y1)

    def outline(self, t: float = 0.0) -> Array:
        """The vertices, counter-clockwise.

        Parameters
        ----------
        t : float
            Unused.
        """
        return self.vertices

    def cells(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` the polygon overlaps.

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid.
        """
        return grid.polygon_cells(self.vertices)

    def nlp_params(self, t: float = 0.0) -> Array:
        """Per edge, its half-plane (nx, ny, d) and its ends (ax, ay, bx, by), flattened (7k,).
        Each edge's block stands alone, so repeating blocks (to fill a slot sized for a polygon
        with more edges) changes nothing.

        Parameters
        ----------
        t : float
            Unused.
        """
        v = self.vertices
        return np.hstack([self.halfplanes(), v, np.roll(v, -1, axis=0)]).ravel()

    @staticmethod
    def casadi_distance(ca: Any, x: Any, y: Any, params: Any, inflation: Any) -> Any:
        """Outside, a smooth minimum (soft-min) of the distances to the edges, which never
        exceeds the true distance; inside, the largest signed distance to the edges' lines
        (negative); minus ``inflation``. The two meet at 0 on the boundary, so the expression is
        continuous, and the constraint is conservative by at most ``log(k) / SHARPNESS`` (about
        1.4 cm at a corner).

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, y : casadi.SX
            Position.
        params : casadi.SX (7k,)
            Per edge: (nx, ny, d, ax, ay, bx, by).
        inflation : float or casadi.SX
            Robot radius plus margin.
        """
        k = params.shape[0] // 7
        signed, dist = [], []
        for i in range(k):
            nx, ny, d, ax, ay, bx, by = (params[7 * i + j] for j in range(7))
            signed.append(nx * x + ny * y - d)
            ex, ey = bx - ax, by - ay
            f = ((x - ax) * ex + (y - ay) * ey) / (ex**2 + ey**2 + 1e-12)
            f = ca.fmin(ca.fmax(f, 0), 1)
            dist.append(ca.sqrt((x - ax - f * ex) ** 2 + (y - ay - f * ey) ** 2 + 1e-12))
        nearest = ca.mmin(ca.vertcat(*dist))
        soft = nearest - ca.log(sum(ca.exp(-SHARPNESS * (e - nearest)) for e in dist)) / SHARPNESS
        depth = ca.mmax(ca.vertcat(*signed))
        return ca.if_else(depth > 0, soft, depth) - inflation


class ObstacleSet:
    """Obstacles packed into arrays for vectorised distance and cut computations.

    The columns of every per-obstacle result (clearances, cuts) follow :attr:`obstacles`: the
    discs, then the boxes, then the polygons, each kind in the order given.

    Parameters
    ----------
    obstacles : iterable of Circle, Box or Polygon, or array (n, 3) of discs (x, y, radius)
        What the controller sees.
    """

    def __init__(self, obstacles: Iterable[Obstacle] | ArrayLike = ()) -> None:
        circles: list[Circle] = []
        boxes: list[Box] = []
        polygons: list[Polygon] = []
        if isinstance(obstacles, np.ndarray):
            arr = np.asarray(obstacles, dtype=float).reshape(-1, 3)
            circles = [Circle(*row) for row in arr]
        else:
            for i, ob in enumerate(obstacles):  # type: ignore[arg-type]
                if isinstance(ob, Circle):
                    circles.append(ob)
                elif isinstance(ob, Box):
                    boxes.append(ob)
                elif isinstance(ob, Polygon):
                    polygons.append(ob)
                elif isinstance(ob, Sequence) and len(ob) == 3:
                    circles.append(Circle(*ob))
                else:
                    raise ConfigError(
                        f"obstacles[{i}] must be a Circle, a Box, a Polygon or (x, y, r): {ob!r}"
                    )
        self.circles = tuple(circles)
        self.boxes = tuple(boxes)
        self.polygons = tuple(polygons)
        self._c = np.array([[c.x, c.y, c.velocity[0], c.velocity[1], c.t0] for c in circles])
        self._c = self._c.reshape(-1, 5)
        self._r = np.array([c.radius for c in circles], dtype=float)
        self._b = np.array([[b.x0, b.y0, b.x1, b.y1] for b in boxes], dtype=float).reshape(-1, 4)
        self._gv, self._gh = _pack_polygons(polygons)
        self._source = np.arange(len(self))
        self._whole: ObstacleSet | None = None  # the set :meth:`near` took this one from
        self._index()

    def _index(self) -> None:
        """Bounding boxes of the static obstacles, for the cheap test in :meth:`near`."""
        c, r = self._c, self._r
        self._moving = np.flatnonzero((c[:, 2] != 0.0) | (c[:, 3] != 0.0))
        # (4, n): x0, y0, x1, y1 of every column, each a contiguous row for the tests of _within.
        # Only the kinds present: a map's subsets, made as the robot moves, are boxes alone.
        if len(c) or len(self._gv):
            parts = [self._b]
            if len(c):
                parts.insert(
                    0, np.column_stack([c[:, 0] - r, c[:, 1] - r, c[:, 0] + r, c[:, 1] + r])
                )
            if len(self._gv):
                parts.append(np.hstack([self._gv.min(axis=1), self._gv.max(axis=1)]))
            self._bbox = np.vstack(parts).T.copy()
            self._b_lo = np.ascontiguousarray(self._b[:, :2].T)  # (2, nb): x0 of each box, y0
            self._b_hi = np.ascontiguousarray(self._b[:, 2:].T)
        else:
            self._bbox = self._b.T.copy()
            self._b_lo, self._b_hi = self._bbox[:2], self._bbox[2:]
        self._static_centres = c[None, :, 0:2] if self._moving.size == 0 else None
        self._subsets: dict[bytes, ObstacleSet] = {}
        self._windows: dict[tuple[tuple[float, float], tuple[float, float]], ObstacleSet] = {}
        self._last_window: tuple[tuple[float, float], tuple[float, float], ObstacleSet] | None
        self._last_window = None
        self._cluster_cache: dict[float, list[NDArray[np.intp]]] = {}

    def __len__(self) -> int:
        return len(self.circles) + len(self.boxes) + len(self.polygons)

    def numbered_like(self, other: ObstacleSet) -> bool:
        """Whether ``other`` holds the same obstacles in the same columns (a set rebuilt from
        the same list, say).

        Parameters
        ----------
        other : ObstacleSet
            The set to compare with.
        """
        if other is self:
            return True
        pairs = (
            (self._c, other._c),
            (self._r, other._r),
            (self._b, other._b),
            (self._gv, other._gv),
        )
        return all(a.shape == b.shape and np.array_equal(a, b) for a, b in pairs)

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """Every obstacle, in column order."""
        return (*self.circles, *self.boxes, *self.polygons)

    @property
    def circle_columns(self) -> slice:
        """The columns of the discs."""
        return slice(0, len(self.circles))

    @property
    def box_columns(self) -> slice:
        """The columns of the boxes."""
        nc = len(self.circles)
        return slice(nc, nc + len(self.boxes))

    @property
    def polygon_columns(self) -> slice:
        """The columns of the polygons."""
        start = len(self.circles) + len(self.boxes)
        return slice(start, start + len(self.polygons))

    @property
    def radii(self) -> Array:
        """The discs' radii (nc,), metres."""
        return self._r

    @property
    def box_bounds(self) -> Array:
        """The boxes as rows (x0, y0, x1, y1), (nb, 4), metres."""
        return self._b

    def centres(self, times: ArrayLike) -> Array:
        """The discs' centres at each time, (T, nc, 2), metres.

        Parameters
        ----------
        times : array (T,)
            Times in seconds.
        """
        return self._centres(np.asarray(times, dtype=float).reshape(-1))

    @property
    def moving(self) -> bool:
        """Whether any disc of the set moves."""
        return bool(self._moving.size)

    def near(self, points: ArrayLike, times: ArrayLike, distance: float) -> ObstacleSet:
        """The obstacles that may come within ``distance`` metres of ``points``.

        A cheap, conservative test on bounding boxes (a moving disc is swept over the span of
        ``times``) against the points' box grown by ``distance``; it lets the controller skip
        every obstacle out of reach of its horizon. The static boxes are computed once, when the
        set is built, and each distinct subset is kept, so a controller that passes the same set
        at every step rebuilds nothing. A large set takes the window rounded out to whole
        metres (a superset); with nothing moving (a map's boxes) it remembers the subset of each
        rounded window, and gives back the last one for as long as it holds the points' grown
        box, so most steps test no box.

        Parameters
        ----------
        points : array (P, 2)
            Positions in metres.
        times : array (P,)
            Their times in seconds.
        distance : float
            Metres.
        """
        n = len(self)
        if not n:  # the empty arena: nothing to test, at every step
            return self
        # A small set is tested exactly: that costs less than the cuts of the extra obstacles
        # a rounded window lets in. A large static one (a map's boxes) is tested once per
        # rounded window, and the last window serves for as long as it holds the one asked for.
        lo, hi = _window(points, distance)
        coarse = n > _EXACT_NEAR and not self._moving.size
        if coarse:
            last = self._last_window
            if last is not None and _holds(last[0], last[1], lo, hi):
                return last[2]
        if n > _EXACT_NEAR:
            lo, hi = _round_out(lo, hi, _WINDOW_CELL)
        sub = self._windows.get((lo, hi)) if coarse else None
        if sub is not None:
            self._last_window = (lo, hi, sub)
            return sub
        cols = self._within(lo, hi, times)
        key = cols.tobytes()
        sub = self._subsets.get(key)
        if sub is None:
            if len(self._subsets) >= _SUBSET_CACHE:
                self._subsets.clear()
            sub = self._subset(cols)
            self._subsets[key] = sub
        if coarse:
            # Many windows hold the same obstacles: they share one subset (and its caches).
            if len(self._windows) >= _WINDOW_CACHE:
                self._windows.clear()
            self._windows[(lo, hi)] = sub
            self._last_window = (lo, hi, sub)
        return sub

    def _within(
        self, lo: tuple[float, float], hi: tuple[float, float], times: ArrayLike
    ) -> NDArray[np.intp]:
        """The columns, in order, whose bounding box (a moving disc's swept over ``times``)
        meets the window from ``lo`` to ``hi``."""
        box = self._bbox
        if self._moving.size:
            t = np.asarray(times, dtype=float).reshape(-1)
            ends = self._centres(np.array([t.min(), t.max()]))[:, self._moving]
            r = self._r[self._moving, None]
            box = box.copy()
            box[:2, self._moving] = (ends.min(axis=0) - r).T
            box[2:, self._moving] = (ends.max(axis=0) + r).T
        kernel = kernels.in_window()
        if kernel is None:
            return np.flatnonzero(
                (box[2] >= lo[0]) & (box[0] <= hi[0]) & (box[3] >= lo[1]) & (box[1] <= hi[1])
            )
        cols = np.empty(box.shape[1], dtype=np.intp)
        return cols[: kernel(box, lo[0], lo[1], hi[0], hi[1], cols)]

    def _subset(self, keep: NDArray[np.intp]) -> ObstacleSet:
        if keep.size == len(self):
            return self
        sub = ObstacleSet.__new__(ObstacleSet)
        sub._source = self._source[keep]
        sub._whole = self._whole if self._whole is not None else self
        if not (self.circles or self.polygons):  # a map's boxes, at every new window: no split
            sub.circles, sub.polygons = (), ()
            sub.boxes = tuple(map(self.boxes.__getitem__, keep.tolist()))
            sub._c, sub._r, sub._b = self._c, self._r, self._b[keep]
            sub._gv, sub._gh = self._gv, self._gh
            sub._index()
            return sub
        nc, nb = len(self.circles), len(self.boxes)
        keep_c = keep[keep < nc]
        keep_b = keep[(keep >= nc) & (keep < nc + nb)] - nc
        keep_g = keep[keep >= nc + nb] - nc - nb
        sub.circles = tuple(map(self.circles.__getitem__, keep_c.tolist()))
        sub.boxes = tuple(map(self.boxes.__getitem__, keep_b.tolist()))
        sub.polygons = tuple(map(self.polygons.__getitem__, keep_g.tolist()))
        sub._c, sub._r, sub._b = self._c[keep_c], self._r[keep_c], self._b[keep_b]
        sub._gv, sub._gh = self._gv[keep_g], self._gh[keep_g]
        sub._index()
        return sub

    def nearest(
        self, points: ArrayLike, times: ArrayLike, fallback_normal: ArrayLike | None = None
    ) -> tuple[Array, Array, Array]:
        """Nearest surface point, outward normal and clearance of every obstacle from each point.

        Parameters
        ----------
        points : array (P, 2)
            Query points in metres.
        times : array (P,)
            Time in seconds of each point (moving discs are placed at that time).
        fallback_normal : array (P, 2), optional
            Unit normal to use where a point sits exactly at a disc's centre; defaults to +x.

        Returns
        -------
        surface : ndarray (P, n, 2)
            Nearest point on each obstacle's boundary.
        normal : ndarray (P, n, 2)
            Unit normal pointing from the obstacle towards the point.
        clearance : ndarray (P, n)
            Distance from the point to the obstacle, negative inside, in metres.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        t = np.asarray(times, dtype=float).reshape(-1)
        fb = (
            np.tile([1.0, 0.0], (len(p), 1))
            if fallback_normal is None
            else np.asarray(fallback_normal, dtype=float).reshape(-1, 2)
        )
        parts = []
        if self.circles:
            parts.append(self._circle_part(p, t, fb))
        if self.boxes or not len(self):
            parts.append(self._box_part(p))
        if self.polygons:
            parts.append(self._polygon_part(p))
        if len(parts) == 1:
            return parts[0]
        surface = np.concatenate([q for q, _, _ in parts], axis=1)
        normal = np.concatenate([n for _, n, _ in parts], axis=1)
        clearance = np.concatenate([d for _, _, d in parts], axis=1)
        return surface, normal, clearance

    def cuts(
        self,
        points: ArrayLike,
        headings: ArrayLike,
        times: ArrayLike,
        position: ArrayLike,
        inflation: float,
        arena: tuple[float, float, float, float] | None = None,
        *,
        turn: bool = True,
    ) -> tuple[Array, Array, Array]:
        """Half-planes ``n' p >= b`` that keep a disc of radius ``inflation`` off each obstacle.

        Each cut is tangent to the obstacle grown by ``inflation``. For a box or a polygon it is
        taken at the point nearest to the nominal point. For a disc it is taken at the nominal
        point's radial direction, unless the nominal point is inside the grown disc or that
        direction has not yet turned round the disc, on the passing side, past the tangent
        through the robot's own position; then that tangent is used. So a cut
        never excludes both the robot (outside the grown disc) and its nominal point, and a robot
        facing a disc slides past it along the tangent instead of stalling in front of it. A
        moving disc keeps the radial cut, taken at its position at each stage's time (the
        tangent only where the nominal point is inside the disc itself), so the robot may let
        it go by as well as go round it; the nominal, the last plan shifted, carries the way it
        chose from one step to the next.

        Parameters
        ----------
        points : array (P, 2)
            Nominal positions of the stages, metres.
        headings : array (P,)
            Nominal headings of the stages, rad (travel direction).
        times : array (P,)
            Times of the stages, seconds.
        position : array (2,)
            The robot's measured position, metres.
        inflation : float
            Robot radius plus safety margin, metres.
        arena : (xmin, ymin, xmax, ymax), optional
            Used to choose the side with more room when the nominal runs through a disc's centre.
        turn : bool
            Turn static disc cuts towards the passing side as described; False keeps the radial
            cuts.

        Returns
        -------
        normal : ndarray (P, n, 2)
            Unit normals pointing away from the obstacles.
        offset : ndarray (P, n)
            Right-hand sides b, metres.
        clearance : ndarray (P, n)
            Clearance of each nominal point from each obstacle, metres (negative inside).
        """
        p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        h = np.asarray(headings, dtype=float).reshape(-1)
        P, nc, nb, n = len(p), len(self.circles), len(self.boxes), len(self)
        normal = np.empty((P, n, 2))
        offset = np.empty((P, n))
        clearance = np.empty((P, n))
        if nc:
            psi, clearance[:, :nc], centre = self._disc_normal_angles(
                p,
                h,
                np.asarray(times, dtype=float).reshape(-1),
                np.asarray(position, dtype=float).reshape(2),
                float(inflation),
                arena,
                turn,
            )
            nx, ny = np.cos(psi), np.sin(psi)
            normal[:, :nc, 0], normal[:, :nc, 1] = nx, ny
            offset[:, :nc] = nx * centre[..., 0] + ny * centre[..., 1] + self._r + inflation
        if self.polygons:
            cols = self.polygon_columns
            surface, normal[:, cols], clearance[:, cols] = self._polygon_part(p)
            offset[:, cols] = np.einsum("pnd,pnd->pn", normal[:, cols], surface) + inflation
        if nb:
            self._box_cuts(p, float(inflation), normal, offset, clearance)
        return normal, offset, clearance

    def nearest_cuts(
        self,
        points: ArrayLike,
        headings: ArrayLike,
        times: ArrayLike,
        position: ArrayLike,
        inflation: float,
        slots: int,
        arena: tuple[float, float, float, float] | None = None,
        *,
        turn: bool = True,
    ) -> tuple[Array, Array, Array, NDArray[np.intp]]:
        """The cuts of :meth:`cuts` of the ``slots`` obstacles nearest to each point.

        Parameters
        ----------
        points, headings, times, position, inflation, arena, turn
            As for :meth:`cuts`.
        slots : int
            How many cuts to keep per point (>= 1); all of them when there are no more.

        Returns
        -------
        normal : ndarray (P, k, 2)
            Unit normals, ``k = min(slots, n)`` per point, in no particular order.
        offset, clearance : ndarray (P, k)
            Right-hand sides and clearances, metres.
        source : ndarray (P, k) of int
            The obstacle behind each cut, as its column in the set this one was taken from by
            :meth:`near` (its own column when it was not): the same obstacle has the same
            number at every step.
        """
        if slots < 1:
            raise ConfigError(f"slots must be >= 1, got {slots}")
        if len(self.boxes) > slots and not (self.circles or self.polygons):
            chosen = self._nearest_box_cuts(points, float(inflation), slots)
            if chosen is not None:
                return chosen
        normal, offset, clearance = self.cuts(
            points, headings, times, position, inflation, arena, turn=turn
        )
        P, n = clearance.shape
        if n <= slots:
            return normal, offset, clearance, np.broadcast_to(self._source, (P, n))
        pick = np.argpartition(clearance, slots - 1, axis=1)[:, :slots]
        flat = (pick + n * np.arange(P)[:, None]).ravel()  # one gather per array, not per axis
        return (
            np.take(normal.reshape(-1, 2), flat, axis=0).reshape(P, slots, 2),
            np.take(offset, flat).reshape(P, slots),
            np.take(clearance, flat).reshape(P, slots),
            np.take(self._source, pick),
        )

    def _nearest_box_cuts(
        self, points: ArrayLike, inflation: float, slots: int
    ) -> tuple[Array, Array, Array, NDArray[np.intp]] | None:
        """:meth:`nearest_cuts` for a set of boxes only (a map's): the boxes are ranked on
        their squared distances, and only the chosen ones get a tangent. None when a point is
        inside a box (the general path then takes it out through the nearest face)."""
        p = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
        kernel = kernels.box_cuts()
        if kernel is not None:
            P = len(p)
            normal, offset = np.empty((P, slots, 2)), np.empty((P, slots))
            dist, pick = np.empty((P, slots)), np.empty((P, slots), dtype=np.intp)
            if not kernel(p, self._b, inflation, normal, offset, dist, pick):
                return None
            return normal, offset, dist, self._source[pick]
        p = p[:, :, None]
        # This runs at every step with tens of boxes in reach: a few array operations over
        # every stage and box, then the tangents of the k chosen per stage.
        gap = p - np.minimum(np.maximum(p, self._b_lo), self._b_hi)
        gap *= gap
        pick = _smallest(gap[:, 0] + gap[:, 1], slots)
        box = self._b[pick].transpose(0, 2, 1)  # (P, 4, k)
        cuts = _box_tangents(p, box[:, :2], box[:, 2:], inflation)
        if cuts is None:
            return None
        normal, offset, dist = cuts
        return normal.transpose(0, 2, 1), offset, dist, self._source[pick]

    def _box_cuts(
        self, p: Array, inflation: float, normal: Array, offset: Array, clearance: Array
    ) -> None:
        """Fill the boxes' columns of the outputs of :meth:`cuts`."""
        cols = self.box_columns
        cuts = _box_tangents(p[:, :, None], self._b_lo, self._b_hi, inflation)
        if cuts is None:  # a point inside a box: leave through its nearest face
            surface, normal[:, cols], clearance[:, cols] = self._box_part(p)
            offset[:, cols] = np.einsum("pnd,pnd->pn", normal[:, cols], surface) + inflation
            return
        normal[:, cols] = cuts[0].transpose(0, 2, 1)
        offset[:, cols], clearance[:, cols] = cuts[1], cuts[2]

    def _centres(self, t: Array) -> Array:
        c = self._c
        return np.asarray(c[None, :, 0:2] + c[None, :, 2:4] * (t[:, None, None] - c[None, :, 4:5]))

    def _disc_normal_angles(
        self,
        p: Array,
        h: Array,
        t: Array,
        position: Array,
        inflation: float,
        arena: tuple[float, float, float, float] | None,
        turn: bool,
    ) -> tuple[Array, Array, Array]:
        """Angles (P, nc) of the disc cuts' normals, the clearances (P, nc) of the nominal
        points, and the centres (P or 1, nc, 2) the cuts were taken at (see :meth:`cuts`)."""
        centre = self._static_centres if self._static_centres is not None else self._centres(t)
        rx = p[:, 0:1] - centre[..., 0]
        ry = p[:, 1:2] - centre[..., 1]
        dist = np.hypot(rx, ry)
        clear = dist - self._r
        phi = np.arctan2(ry, rx)
        at_centre = dist < 1e-9
        if at_centre.any():  # no radial direction: the normal to the nominal heading, leftwards
            phi = np.where(at_centre, h[:, None] + 0.5 * np.pi, phi)
        if not turn:
            return phi, clear, centre
        grown = self._r + inflation
        side, k = self._passing_side(p, h, t, centre, clear, grown, arena)
        ex = position[0] - centre[..., 0]
        ey = position[1] - centre[..., 1]
        phi0 = np.arctan2(ey, ex)
        if len(side) > 1:
            for members in self._clusters(centre, k, grown):
                side[members] = side[members[np.argmin(clear[k[members], members])]]
        reach = np.arccos(np.minimum(grown / np.maximum(np.hypot(ex, ey), 1e-12), 1.0))
        rel = side * _wrap(phi - phi0)
        # A nominal point inside the grown disc says little about where to pass: use the tangent.
        turned = (rel < reach) | (clear < inflation)
        # A moving disc keeps the radial cut at its position at each stage's time: the robot may
        # then let it go by (slow down, pass behind it) as well as go round it, whichever the
        # cost prefers, and the nominal (the last plan) carries the choice from step to step.
        # Only a nominal point inside the disc itself, whose radial direction is arbitrary, gets
        # the tangent. (Turned as a static disc's are, the cuts made the robot swerve round a
        # crossing disc: RMSE 0.79 m against the NMPC's 0.15 on crossing, reversing on
        # crossing_pair and along_path.)
        turned[:, self._moving] = clear[:, self._moving] < 0.0
        return np.where(turned, phi0 + side * reach, phi), clear, centre

    def _passing_side(
        self,
        p: Array,
        h: Array,
        t: Array,
        centre: Array,
        clearance: Array,
        grown: Array,
        arena: tuple[float, float, float, float] | None,
    ) -> tuple[Array, NDArray[np.intp]]:
        """+1 to pass a disc turning counter-clockwise round it (on its right), -1 clockwise,
        and the stage at which the nominal comes closest to each disc.

        Read off the nominal trajectory where it comes closest; where it runs through the centre,
        take the side with more room from the other obstacles and the arena walls. The room is
        measured at a point beside the disc on either side, against the obstacles of the whole
        set this one was taken from (:meth:`near`) that come as near to it as it is to the
        disc's centre: an obstacle out of the horizon's reach may still crowd one side.
        """
        whole = self._whole if self._whole is not None else self
        nc = clearance.shape[1]
        k = np.argmin(clearance, axis=0)
        cols = np.arange(nc)
        c = centre[0] if centre.shape[0] == 1 else centre[k, cols]
        dx, dy = np.cos(h[k]), np.sin(h[k])
        rx, ry = p[k, 0] - c[:, 0], p[k, 1] - c[:, 1]
        cross = dx * ry - dy * rx
        side = -np.sign(cross)
        tied = np.abs(cross) < 1e-3 * np.maximum(np.hypot(rx, ry), 1e-9)
        for j in np.flatnonzero(tied):
            lft = np.array([-dy[j], dx[j]])
            cand = c[j] + np.outer([1.0, -1.0], lft) * (grown[j] + 0.5)
            then = np.full(2, t[k[j]])  # where the others are then
            crowd = whole.near(cand, then, grown[j] + 0.5)
            room = crowd.clearance(cand, then)
            room[:, crowd._source == self._source[j]] = np.inf
            free = room.min(axis=1, initial=np.inf)
            if arena is not None:
                walls = np.column_stack(
                    [
                        cand[:, 0] - arena[0],
                        arena[2] - cand[:, 0],
                        cand[:, 1] - arena[1],
                        arena[3] - cand[:, 1],
                    ]
                )
                free = np.minimum(free, walls.min(axis=1))
            side[j] = -1.0 if free[0] >= free[1] else 1.0
        return np.asarray(side, dtype=np.float64), k

    def _clusters(self, centre: Array, k: NDArray[np.intp], grown: Array) -> list[NDArray[np.intp]]:
        """Groups of two or more discs the robot cannot pass between, which share one passing
        side: their radii grown by ``grown - radius`` overlap (chains of them count as one group).

        Passing one on the left and the other on the right would mean cuts no position meets,
        and a robot that pushes into both. A set of static discs works them out once per
        inflation; moving discs, from their centres at the stages ``k``.
        """
        key = float(grown[0] - self._r[0])
        static = self._static_centres is not None
        if static and key in self._cluster_cache:
            return self._cluster_cache[key]
        c = centre[0] if centre.shape[0] == 1 else centre[k, np.arange(len(k))]
        gap = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
        touching = gap < grown[:, None] + grown[None, :]
        groups: list[NDArray[np.intp]] = []
        if np.count_nonzero(touching) > len(k):  # more than the diagonal
            from scipy.sparse.csgraph import connected_components

            _, label = connected_components(touching, directed=False)
            groups = [
                g for g in (np.flatnonzero(label == i) for i in np.unique(label)) if g.size > 1
            ]
        if static:
            self._cluster_cache[key] = groups
        return groups

    def clearance(self, points: ArrayLike, times: ArrayLike) -> Array:
        """Clearance (P, n) in metres of each obstacle from each point; negative inside.

        Parameters
        ----------
        points : array (P, 2)
            Positions in metres.
        times : array (P,)
            Their times in seconds (for moving discs).
        """
        return self.nearest(points, times)[2]

    def least_clearance(
        self, points: ArrayLike, times: ArrayLike, since: ArrayLike | None = None
    ) -> Array:
        """Clearance (P,) in metres from each point to the nearest obstacle; inf with none.

        Consecutive points that lie close together (a run's samples, a path's) are taken in
        blocks, each against only the obstacles whose bounding boxes come near it; a point with
        none near looks again farther out. The pairs go through at most ``_BLOCK_PAIRS`` at a
        time, so memory stays bounded however many points and however many obstacles (a map's
        boxes), and the time grows with the obstacles near the points, not with the map.

        Parameters
        ----------
        points : array (P, 2)
            Positions in metres.
        times : array (P,)
            Their times in seconds.
        since : array (n,), optional
            Per obstacle (in the order of :attr:`obstacles`), the time in seconds from which it
            counts; before it the obstacle is ignored (a surprise that has not appeared).
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        t = np.asarray(times, dtype=float).reshape(-1)
        since_all = None if since is None else np.asarray(since, dtype=float).reshape(-1)
        out = np.full(len(p), np.inf)
        if len(self) == 0:
            return out
        for a in range(0, len(p), _LOCAL_POINTS):
            todo = np.arange(a, min(a + _LOCAL_POINTS, len(p)))
            reach = _LOCAL_REACH
            while todo.size:
                cols = self._within(*_round_out(*_window(p[todo], reach), _WINDOW_CELL), t[todo])
                if cols.size == len(self):
                    out[todo] = self._least(p[todo], t[todo], since_all)
                    break
                got = np.full(todo.size, np.inf)
                if cols.size:
                    part = None if since_all is None else since_all[cols]
                    got = self._subset(cols)._least(p[todo], t[todo], part)
                # Every obstacle left out is farther than ``reach`` from all these points.
                found = got <= reach
                out[todo[found]] = got[found]
                todo = todo[~found]
                reach *= 4.0
        return out

    def _least(self, p: Array, t: Array, since: Array | None) -> Array:
        """:meth:`least_clearance` over every obstacle of the set, in bounded blocks."""
        out = np.empty(len(p))
        block = max(1, _BLOCK_PAIRS // len(self))
        for a in range(0, len(p), block):
            b = min(a + block, len(p))
            clear = self.clearance(p[a:b], t[a:b])
            if since is not None:
                clear = np.where(t[a:b, None] + 1e-9 >= since[None, :], clear, np.inf)
            out[a:b] = clear.min(axis=1)
        return out

    def _circle_part(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        centre = self._centres(t)
        n, dist = self._radial(p, centre, fb)
        surface = centre + n * self._r[None, :, None]
        return surface, n, dist - self._r[None, :]

    @staticmethod
    def _radial(p: Array, centre: Array, fb: Array) -> tuple[Array, Array]:
        """Unit normals from each centre to each point (``fb`` at a centre), and distances."""
        d = p[:, None, :] - centre
        dist = np.hypot(d[..., 0], d[..., 1])
        at_centre = dist < 1e-9
        if at_centre.any():
            safe = np.where(at_centre, 1.0, dist)
            return np.where(at_centre[..., None], fb[:, None, :], d / safe[..., None]), dist
        return d / dist[..., None], dist

    def _box_part(self, p: Array) -> tuple[Array, Array, Array]:
        b = self._b
        lo, hi = b[None, :, 0:2], b[None, :, 2:4]
        q = np.clip(p[:, None, :], lo, hi)
        d = p[:, None, :] - q
        dist = np.hypot(d[..., 0], d[..., 1])
        inside = dist < 1e-12
        # Inside: leave through the nearest face.
        pen = np.stack(
            [
                p[:, None, 0] - lo[..., 0],
                hi[..., 0] - p[:, None, 0],
                p[:, None, 1] - lo[..., 1],
                hi[..., 1] - p[:, None, 1],
            ],
            axis=-1,
        )
        face = np.argmin(pen, axis=-1)
        face_n = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])[face]
        depth = np.take_along_axis(pen, face[..., None], axis=-1)[..., 0]
        safe = np.where(inside, 1.0, dist)
        n = np.where(inside[..., None], face_n, d / safe[..., None])
        q_in = p[:, None, :] + face_n * depth[..., None]
        surface = np.where(inside[..., None], q_in, q)
        return surface, n, np.where(inside, -depth, dist)

    def _polygon_part(self, p: Array) -> tuple[Array, Array, Array]:
        """Nearest points, normals and clearances (P, G) of the polygons: outside, the nearest
        point of the nearest edge; inside, leave through the edge with the least depth."""
        v, hp = self._gv, self._gh  # (G, K, 2), (G, K, 3)
        e = np.roll(v, -1, axis=1) - v
        length2 = np.maximum(np.einsum("gkd,gkd->gk", e, e), 1e-300)  # padded edges are points
        rel = p[:, None, None, :] - v[None]  # (P, G, K, 2)
        f = np.clip(np.einsum("pgkd,gkd->pgk", rel, e) / length2, 0.0, 1.0)
        q = v[None] + f[..., None] * e[None]
        d = p[:, None, None, :] - q
        dist2 = np.einsum("pgkd,pgkd->pgk", d, d)
        k = np.argmin(dist2, axis=2)
        q_out = np.take_along_axis(q, k[..., None, None], axis=2)[:, :, 0]
        dist = np.sqrt(np.take_along_axis(dist2, k[..., None], axis=2)[..., 0])
        signed = np.einsum("pd,gkd->pgk", p, hp[..., :2]) - hp[None, ..., 2]
        depth = signed.max(axis=2)  # < 0 inside: minus the depth below the nearest edge
        inside = depth < 0
        face = np.argmax(signed, axis=2)
        face_n = np.take_along_axis(
            np.broadcast_to(hp[None, ..., :2], (*signed.shape, 2)), face[..., None, None], axis=2
        )[:, :, 0]
        safe = np.where(dist < 1e-12, 1.0, dist)
        out_n = np.where(
            (dist < 1e-12)[..., None], face_n, (p[:, None, :] - q_out) / safe[..., None]
        )
        normal = np.where(inside[..., None], face_n, out_n)
        surface = np.where(inside[..., None], p[:, None, :] - depth[..., None] * face_n, q_out)
        return surface, normal, np.where(inside, depth, dist)


def _box_tangents(
    p: Array, lo: Array, hi: Array, inflation: float
) -> tuple[Array, Array, Array] | None:
    """Cuts tangent to boxes at their points nearest to ``p``: ``n' p >= n' q + inflation``.

    Every array has x and y as its middle axis, so that broadcasting runs along the boxes
    (the last axis), few operations over every stage and box at once: ``p`` (P, 2, 1), the
    boxes' lower and upper corners ``lo``, ``hi`` (2, n) or (P, 2, n). Returns the unit normals
    (P, 2, n), the offsets and the clearances (P, n); None when a point is inside a box, where
    the nearest point gives no normal.
    """
    q = np.minimum(np.maximum(p, lo), hi)
    d = p - q
    d2 = d * d
    dist = np.sqrt(d2[:, 0] + d2[:, 1])
    if not dist.min() >= 1e-12:
        return None
    d /= dist[:, None, :]
    q *= d
    return d, q[:, 0] + q[:, 1] + inflation, dist


def _smallest(values: Array, k: int) -> NDArray[np.intp]:
    """Columns of the ``k`` smallest values in each row of ``values`` (P, n), n > k.

    ``argpartition`` runs a selection per row, which on a map's window (a hundred boxes for each
    of twenty stages) cost more than the distances themselves; ``k`` vectorised ``argmin`` over
    the rows cost the same whatever n (12 us against 26 for n = 117, k = 4, and 11 against 13
    for n = 50), so those take the rows beyond ``_SELECT_BY_MIN`` columns.
    """
    if values.shape[1] <= _SELECT_BY_MIN:
        return np.argpartition(values, k - 1, axis=1)[:, :k]
    left = values.copy()
    rows = np.arange(len(values))
    pick = np.empty((len(values), k), dtype=np.intp)
    for j in range(k):
        pick[:, j] = col = left.argmin(axis=1)
        left[rows, col] = np.inf
    return pick


def _window(points: ArrayLike, distance: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The box of ``points`` grown by ``distance``: its lower and upper corners (x, y), metres."""
    # Four numbers: plain floats cost less than array reductions, once per controller step.
    xs, ys = np.asarray(points, dtype=float).reshape(-1, 2).T.tolist()
    return (min(xs) - distance, min(ys) - distance), (max(xs) + distance, max(ys) + distance)


def _round_out(
    lo: tuple[float, float], hi: tuple[float, float], cell: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The window from ``lo`` to ``hi`` rounded out to whole cells of ``cell`` metres, so that
    nearby queries share one."""
    return (
        (math.floor(lo[0] / cell) * cell, math.floor(lo[1] / cell) * cell),
        (math.ceil(hi[0] / cell) * cell, math.ceil(hi[1] / cell) * cell),
    )


def _holds(
    lo: tuple[float, float],
    hi: tuple[float, float],
    inner_lo: tuple[float, float],
    inner_hi: tuple[float, float],
) -> bool:
    """Whether the window from ``lo`` to ``hi`` contains the one from ``inner_lo`` to
    ``inner_hi``."""
    return (
        lo[0] <= inner_lo[0]
        and lo[1] <= inner_lo[1]
        and hi[0] >= inner_hi[0]
        and hi[1] >= inner_hi[1]
    )


def _pack_polygons(polygons: Sequence[Polygon]) -> tuple[Array, Array]:
    """Vertices (G, K, 2) and half-planes (G, K, 3) of polygons with up to K edges; a shorter
    polygon repeats its last vertex (zero-length edges) and its first half-plane."""
    if not polygons:
        return np.zeros((0, 3, 2)), np.zeros((0, 3, 3))
    K = max(len(g.points) for g in polygons)
    verts = np.empty((len(polygons), K, 2))
    planes = np.empty((len(polygons), K, 3))
    for i, g in enumerate(polygons):
        k = len(g.points)
        verts[i, :k], verts[i, k:] = g.vertices, g.points[-1]
        planes[i, :k], planes[i, k:] = g.halfplanes(), g.halfplanes()[0]
    return verts, planes


def _wrap(a: Array) -> Array:
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)
