"""Obstacle points, as a sensor gives them: :class:`Points` (a point cloud in the world),
:class:`LaserScan` (a ROS ``sensor_msgs/LaserScan``'s fields and the sensor's pose), and the
cloud's :class:`Clouds` group, one column per point (see :doc:`/concepts/sensors`).

A cloud is never one cut per point. At each point the tracker asks about (a stage of its plan,
the robot itself), :func:`spread` picks the few points that bound the free space there, in the
manner of safe flight corridors (Liu et al., RA-L 2017): the nearest point gives the half-plane
tangent to it grown by the robot's radius, every point behind that line is covered by it and
dropped, and the nearest point left gives the next. A wall of a thousand hits is one line; a
corridor, two; a corner, three.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.compiled import kernels
from linmpc.errors import ConfigError
from linmpc.obstacles.base import Array, Group, IntArray, contiguous, finite
from linmpc.obstacles.circle import Circle, on_discs
from linmpc.obstacles.nlp import FAR

if TYPE_CHECKING:
    from planners import OccupancyGrid

FLAT = 0.02
"""Metres: a point this little in front of a line counts as on it (a scan's noise on a flat
wall), and the line is moved out to hold it, so that one wall stays one line."""
STRETCH = 0.5
"""Metres: the stretch of wall each side of a line's point whose two ends turn the line along
the wall (a nearest hit a few centimetres off the wall's foot tilts the line by as many
hundredths of a radian, and its far end by as many centimetres a metre)."""
FIT = 0.05
"""Metres: the points of that stretch at most this far in front of the line count as its
wall."""


def _xy(values: ArrayLike, name: str) -> Array:
    """``values`` as a read-only (n, 2) float64 array of finite coordinates within
    :data:`linmpc.defaults.MAX_COORDINATE`, or a :class:`~linmpc.errors.ConfigError` naming
    ``name`` and the value."""
    try:
        xy = np.array(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be (x, y) numbers, got {values!r}") from None
    if xy.size == 0:
        xy = xy.reshape(0, 2)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ConfigError(f"{name} must be an (n, 2) array of (x, y), got shape {xy.shape}")
    bad = ~np.isfinite(xy) | (np.abs(xy) > defaults.MAX_COORDINATE)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise ConfigError(
            f"{name}[{i}, {j}] must be a finite number within {defaults.MAX_COORDINATE:g} m of "
            f"0, got {xy[i, j]!r}"
        )
    xy.flags.writeable = False
    return xy


class Points:
    """Obstacle points in the world: a laser's hits, a depth camera's projected returns, the
    occupied cells of a live local grid (:meth:`from_grid`).

    Each point is an obstacle of ``radius`` (none by default: the robot keeps its own radius and
    margin from it); the points are one obstacle for the planner and the plots, one column each
    for the clearances.

    Parameters
    ----------
    xy : array (n, 2)
        The points, metres, in the world frame. No points is a cloud that holds nothing.
    radius : float
        Metres (>= 0), the same for every point.

    Raises
    ------
    ConfigError
        Another shape, or a coordinate that is not a finite number.
    """

    group: ClassVar[type[Group]]
    nlp_size: ClassVar[int] = 3
    parked: ClassVar[tuple[float, ...]] = (FAR, FAR, 0.0)

    def __init__(self, xy: ArrayLike, radius: float = 0.0) -> None:
        self.xy = _xy(xy, "points")
        self.radius = finite("points radius", radius)
        if self.radius < 0:
            raise ConfigError(f"points radius must be >= 0 m, got {self.radius}")

    @classmethod
    def _trusted(cls, xy: Array, radius: float) -> Points:
        """A cloud of ``xy`` as it is (a subset's: already checked)."""
        cloud = cls.__new__(cls)
        cloud.xy, cloud.radius = xy, radius
        return cloud

    @classmethod
    def from_grid(cls, grid: OccupancyGrid) -> Points:
        """The occupied cells of ``grid`` (a live local costmap, say) as points at their
        centres, each of the radius that covers its cell (half its diagonal).

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid, in the world frame (its origin and resolution).
        """
        rows, cols = np.nonzero(grid.occupied)
        res = grid.resolution
        ox, oy = grid.origin
        xy = np.column_stack([ox + (cols + 0.5) * res, oy + (rows + 0.5) * res])
        return cls(xy, radius=0.5 * np.sqrt(2.0) * res)

    def __len__(self) -> int:
        return len(self.xy)

    def __repr__(self) -> str:
        return f"Points({len(self.xy)} points)"

    def bounds(self, t: float = 0.0) -> tuple[float, float, float, float]:
        """Bounding box (xmin, ymin, xmax, ymax) of the points, metres.

        Parameters
        ----------
        t : float
            Seconds (points do not move).
        """
        if not len(self.xy):
            return np.inf, np.inf, -np.inf, -np.inf
        lo, hi = self.xy.min(axis=0) - self.radius, self.xy.max(axis=0) + self.radius
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def nearest(self, points: ArrayLike, times: ArrayLike) -> tuple[Array, Array, Array]:
        """The nearest surface point of the cloud to each of ``points``: (P, 2), the unit
        normals from it towards the points (P, 2), and the clearances (P,), metres (inf with no
        points).

        Parameters
        ----------
        points : array (P, 2)
            Metres.
        times : array (P,)
            Seconds (points do not move).
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not len(self.xy):
            return (
                np.full((len(p), 2), np.inf),
                np.tile([1.0, 0.0], (len(p), 1)),
                np.full(len(p), np.inf),
            )
        q, n, d = Clouds((self,)).nearest(p, np.zeros(len(p)), np.tile([1.0, 0.0], (len(p), 1)))
        at = np.argmin(d, axis=1)
        rows = np.arange(len(p))
        return q[rows, at], n[rows, at], d[rows, at]

    def cut(self, points: ArrayLike, times: ArrayLike, inflation: float) -> tuple[Array, Array]:
        """The half-plane ``n' p >= b`` tangent to the nearest point's disc grown by
        ``inflation``: unit normals (P, 2) and offsets (P,).

        Parameters
        ----------
        points : array (P, 2)
            Metres.
        times : array (P,)
            Seconds.
        inflation : float
            Robot radius plus margin, metres.
        """
        q, n, _ = self.nearest(points, times)
        return n, np.einsum("pd,pd->p", n, q) + inflation

    def cells(self, grid: OccupancyGrid) -> NDArray[np.bool_]:
        """The cells of ``grid`` that hold a point, and with a radius every cell within it (a
        disc of cells round each point's own, the radius rounded up to whole cells: at most a
        cell more than the disc).

        Parameters
        ----------
        grid : planners.OccupancyGrid
            The grid.
        """
        covered = np.zeros(grid.shape, dtype=bool)
        ox, oy = grid.origin
        col = np.floor((self.xy[:, 0] - ox) / grid.resolution)
        row = np.floor((self.xy[:, 1] - oy) / grid.resolution)
        inside = (row >= 0) & (row < grid.shape[0]) & (col >= 0) & (col < grid.shape[1])
        covered[row[inside].astype(np.intp), col[inside].astype(np.intp)] = True
        reach = int(np.ceil(self.radius / grid.resolution))
        if reach:
            from scipy import ndimage

            ij = np.arange(-reach, reach + 1)
            disc = ij[:, None] ** 2 + ij[None, :] ** 2 <= reach * reach
            covered = ndimage.binary_dilation(covered, structure=disc)
        return covered

    def outline(self, t: float = 0.0) -> Array:
        """The points themselves, (n, 2), metres.

        Parameters
        ----------
        t : float
            Seconds.
        """
        return np.array(self.xy)

    def nlp_params(self, t: float = 0.0) -> Array:
        """(x, y, radius) of the first point, as a disc (a cloud's every point has its own:
        :meth:`Clouds.nlp_params`).

        Parameters
        ----------
        t : float
            Seconds.
        """
        return np.array([*self.xy[0], self.radius]) if len(self.xy) else np.array(self.parked)

    @staticmethod
    def casadi_distance(ca: Any, x: Any, y: Any, params: Any, inflation: Any) -> Any:
        """The disc's distance (:meth:`~linmpc.obstacles.Circle.casadi_distance`): each point is
        a disc of the cloud's radius.

        Parameters
        ----------
        ca : module
            ``casadi``.
        x, y : casadi.SX
            Position.
        params : casadi.SX (3,)
            (qx, qy, radius).
        inflation : float or casadi.SX
            Robot radius plus margin.
        """
        return Circle.casadi_distance(ca, x, y, params, inflation)


class LaserScan:
    """A planar laser scan: the fields of a ROS ``sensor_msgs/LaserScan``, and where the sensor
    was.

    Beam ``i`` points at ``angle_min + i * angle_increment`` radians in the sensor's frame
    (counter-clockwise from its x axis). A range that is not finite, below ``range_min``, or at
    or beyond ``range_max`` is no hit (ROS drivers report a beam with no return as ``inf``,
    ``nan`` or ``range_max``) and is dropped.

    Parameters
    ----------
    ranges : array (n,)
        Metres.
    angle_min, angle_increment : float
        Radians.
    range_min, range_max : float
        Metres (``0`` and ``inf`` by default).
    pose : (x, y, theta)
        The sensor's pose in the world when the scan was taken, metres and radians: the robot's
        pose composed with the sensor's mounting (:meth:`mounted`).

    Raises
    ------
    ConfigError
        A value that is not a number of the right shape.
    """

    def __init__(
        self,
        ranges: ArrayLike,
        angle_min: float,
        angle_increment: float,
        *,
        range_min: float = 0.0,
        range_max: float = np.inf,
        pose: Sequence[float],
    ) -> None:
        try:
            r = np.array(ranges, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"scan ranges must be numbers, got {ranges!r}") from None
        self.angle_min = finite("scan angle_min", angle_min)
        self.angle_increment = finite("scan angle_increment", angle_increment)
        self.range_min = finite("scan range_min", range_min)
        try:
            self.range_max = float(range_max)
        except (TypeError, ValueError):
            raise ConfigError(f"scan range_max must be a number, got {range_max!r}") from None
        if not self.range_max > self.range_min >= 0.0:
            raise ConfigError(
                f"scan ranges need 0 <= range_min < range_max, got {self.range_min} and "
                f"{self.range_max}"
            )
        try:
            x, y, theta = (finite("scan pose", v) for v in pose)
        except (TypeError, ValueError):
            raise ConfigError(f"scan pose must be (x, y, theta), got {pose!r}") from None
        self.pose = (x, y, theta)
        r.flags.writeable = False
        self.ranges = r

    @staticmethod
    def mounted(robot: ArrayLike, sensor: Sequence[float]) -> tuple[float, float, float]:
        """The sensor's pose in the world, from the robot's pose and the sensor's pose on it.

        Parameters
        ----------
        robot : array (3,) or more
            The robot's (x, y, theta), metres and radians (a state's first three).
        sensor : (x, y, theta)
            The sensor on the robot, in the robot's frame.
        """
        rx, ry, rt = (float(v) for v in np.asarray(robot, dtype=float).reshape(-1)[:3])
        sx, sy, st = (float(v) for v in sensor)
        c, s = np.cos(rt), np.sin(rt)
        return rx + c * sx - s * sy, ry + s * sx + c * sy, rt + st

    def __len__(self) -> int:
        return len(self.ranges)  # (beams: what a step's cap on obstacles counts)

    def points(self) -> Points:
        """The hits as :class:`Points` in the world.

        Raises
        ------
        ConfigError
            A hit beyond :data:`linmpc.defaults.MAX_COORDINATE` of the origin, naming its beam.
        """
        r = self.ranges
        with np.errstate(invalid="ignore"):
            hit = np.isfinite(r) & (r >= self.range_min) & (r < self.range_max)
        x, y, theta = self.pose
        beams = np.flatnonzero(hit)
        a = theta + self.angle_min + self.angle_increment * beams
        rh = r[hit]
        xy = np.column_stack([x + rh * np.cos(a), y + rh * np.sin(a)])
        far = np.flatnonzero(~(np.abs(xy) <= defaults.MAX_COORDINATE).all(axis=1))
        if far.size:
            i = int(beams[far[0]])
            raise ConfigError(
                f"scan beam {i}: range {float(r[i])!r} m from {self.pose} reaches beyond "
                f"{defaults.MAX_COORDINATE:g} m of the origin"
            )
        return Points(xy)

    def __repr__(self) -> str:
        return f"LaserScan({len(self.ranges)} beams at {self.pose})"


class Clouds(Group):
    """Point clouds packed into arrays, one column per point: (k, 2) points and (k,) radii.

    Parameters
    ----------
    members : sequence of Points
        The clouds.
    packed : (ndarray (k, 2), ndarray (k,)), optional
        Their points and radii, when the caller has them (a subset's).
    """

    kind = Points

    def __init__(self, members: Any, packed: tuple[Array, Array] | None = None) -> None:
        super().__init__(members)
        if packed is None:
            xy = [m.xy for m in self.members]
            r = [np.full(len(m.xy), m.radius) for m in self.members]
            packed = (
                np.ascontiguousarray(np.vstack(xy)) if xy else np.zeros((0, 2)),
                np.concatenate(r) if r else np.zeros(0),
            )
        self.xy, self.r = packed

    def __len__(self) -> int:
        return len(self.xy)

    def take(self, keep: IntArray) -> Clouds:
        return Clouds.of(self.xy[keep], self.r[keep])

    @classmethod
    def of(cls, xy: Array, r: Array) -> Clouds:
        """The group of these points and radii, as one cloud (each point keeps its radius)."""
        xy = np.ascontiguousarray(xy)
        return cls((Points._trusted(xy, float(r.max(initial=0.0))),), (xy, r))

    def thinned(self, at: Array, inflation: float, count: int) -> tuple[Clouds, IntArray]:
        """The few points that bound the free space at ``at`` (:func:`spread`), each moved out
        along its line's normal to where its tangent is its line (which holds the points it
        covers), and their rows.

        Parameters
        ----------
        at : array (2,)
            Metres.
        inflation : float
            Metres the points are grown by.
        count : int
            The most points kept.
        """
        xy, r = self.xy, self.r
        picks, normals, offsets = spread(
            xy, r, np.asarray(at, float).reshape(1, 2), inflation, count
        )
        kept = picks[0] >= 0
        pick, n = picks[0, kept], normals[0, kept]
        moved = offsets[0, kept] - inflation - r[pick] - np.einsum("kd,kd->k", n, xy[pick])
        return Clouds.of(xy[pick] + n * moved[:, None], r[pick]), pick

    def same(self, other: Group) -> bool:
        assert isinstance(other, Clouds)
        pairs = ((self.xy, other.xy), (self.r, other.r))
        return all(a.shape == b.shape and np.array_equal(a, b) for a, b in pairs)

    def bbox(self) -> Array:
        box = np.empty((4, len(self.xy)))
        np.subtract(self.xy.T, self.r, out=box[:2])
        np.add(self.xy.T, self.r, out=box[2:])
        return box

    def nearest(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        return on_discs(p, self.xy[None], self.r, fb)  # each point a disc of its radius

    def nlp_params(self, times: Array, size: int) -> Array:
        params = np.zeros((1, len(self.xy), size))
        params[0, :, :2] = self.xy
        params[0, :, 2] = self.r
        return params


Points.group = Clouds


def sensed(ob: object) -> Points | None:
    """``ob`` as :class:`Points` where it is something a sensor gives: a cloud itself, a
    :class:`LaserScan`'s hits, a live :class:`~planners.OccupancyGrid`'s occupied cells; None
    for anything else.

    Parameters
    ----------
    ob : object
        What a control loop handed over.
    """
    if isinstance(ob, Points):
        return ob
    if isinstance(ob, LaserScan):
        return ob.points()
    grids = sys.modules.get("planners.grid")  # (a grid exists only once its module is loaded)
    if grids is not None and isinstance(ob, grids.OccupancyGrid):
        return Points.from_grid(ob)
    return None


def spread(
    xy: Array,
    radii: Array,
    p: Array,
    inflation: float,
    count: int,
    within: float = np.inf,
    flat: float = FLAT,
) -> tuple[IntArray, Array, Array]:
    """The points of ``xy`` that bound the free space at each of ``p``, and their lines.

    At each point of ``p``: the nearest point's disc (its radius grown by ``inflation``) gives
    the line tangent to it, its normal from the point towards ``p``, turned along the chord of
    the wall about it (:data:`STRETCH`) where that keeps ``p`` inside; every disc at most
    ``flat`` in front of that line is covered by it, the line moved out to hold them all; the
    nearest disc not covered gives the next line, up to ``count``. Every covered point's grown
    disc lies beyond its line, so the half-planes keep the robot clear of all of them; a point
    of ``p`` clear of every grown disc by more than ``flat`` is inside every half-plane.

    Parameters
    ----------
    xy : array (k, 2)
        The points, metres.
    radii : array (k,)
        Their radii, metres.
    p : array (P, 2)
        Where the free space is asked about, metres.
    inflation : float
        Robot radius plus margin, metres.
    count : int
        The most lines at each point.
    within : float
        Metres: only the discs this near to a point of ``p`` count for it.
    flat : float
        Metres (:data:`FLAT`).

    Returns
    -------
    picks : ndarray (P, count) of intp
        Each line's point, as its row in ``xy``; -1 where there is none.
    normals : ndarray (P, count, 2)
        Unit normals (0 where there is no line).
    offsets : ndarray (P, count)
        ``n' x >= b`` offsets, metres (-inf where there is no line).
    """
    P = len(p)
    picks = np.full((P, count), -1, dtype=np.intp)
    normals = np.zeros((P, count, 2))
    offsets = np.full((P, count), -np.inf)
    if not len(xy) or not count or not P:
        return picks, normals, offsets
    kernel = kernels.get("spread")
    if kernel is not None:
        args = (float(inflation), float(within), float(flat), STRETCH, FIT)
        kernel(*contiguous(xy, radii, p), *args, picks, normals, offsets)
        return picks, normals, offsets
    d = p[:, None, :] - xy[None]
    dist = np.hypot(d[..., 0], d[..., 1])
    clear = dist - radii[None]
    alive = clear <= within
    rows = np.arange(P)
    x, y = xy[None, :, 0], xy[None, :, 1]
    for j in range(count):
        masked = np.where(alive, clear, np.inf)
        i = np.argmin(masked, axis=1)
        live = np.isfinite(masked[rows, i])
        if not live.any():
            break
        r = dist[rows, i]
        q = xy[i]
        n = np.where((r > 1e-9)[:, None], d[rows, i] / np.maximum(r, 1e-12)[:, None], [1.0, 0.0])
        along = x * n[:, 0, None] + y * n[:, 1, None] + radii[None]
        base = along[rows, i]
        # The ends of the stretch of wall about the hit set the line's direction.
        about = (x - q[:, 0, None]) ** 2 + (y - q[:, 1, None]) ** 2 <= STRETCH * STRETCH
        ends = alive & about & (along <= base[:, None] + FIT)
        t = y * n[:, 0, None] - x * n[:, 1, None]
        lo = np.argmin(np.where(ends, t, np.inf), axis=1)
        hi = np.argmax(np.where(ends, t, -np.inf), axis=1)
        chord = xy[hi] - xy[lo]
        length = np.hypot(chord[:, 0], chord[:, 1])
        m = np.column_stack([chord[:, 1], -chord[:, 0]]) / np.maximum(length, 1e-12)[:, None]
        m = np.where((m[:, 0] * d[rows, i, 0] + m[:, 1] * d[rows, i, 1] < 0.0)[:, None], -m, m)
        along2 = x * m[:, 0, None] + y * m[:, 1, None] + radii[None]
        base2 = along2[rows, i]
        shifts = []
        for a, b in ((along, base), (along2, base2)):
            gap = a - b[:, None]
            shifts.append(np.where(alive & (a <= b[:, None] + flat), gap, 0.0).max(axis=1))
        slack = n[:, 0] * p[:, 0] + n[:, 1] * p[:, 1] - (base + shifts[0] + inflation)
        slack2 = m[:, 0] * p[:, 0] + m[:, 1] * p[:, 1] - (base2 + shifts[1] + inflation)
        turn = (length > 1e-9) & (slack >= 0.0) & (slack2 >= 0.0)
        n = np.where(turn[:, None], m, n)
        along = np.where(turn[:, None], along2, along)
        base, shift = np.where(turn, base2, base), np.where(turn, shifts[1], shifts[0])
        picks[live, j] = i[live]
        normals[live, j] = n[live]
        offsets[live, j] = (base + shift + inflation)[live]
        alive &= ~(along <= base[:, None] + flat)
    return picks, normals, offsets
