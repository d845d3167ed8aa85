"""The obstacles the controller sees, as one :class:`ObstacleSet`: each kind's group of packed
arrays (:data:`KINDS`), their columns in one public order, and the spatial window that lets a
controller skip every obstacle out of reach of its horizon (:meth:`ObstacleSet.near`)."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from linmpc import defaults
from linmpc.compiled import kernels
from linmpc.errors import ConfigError
from linmpc.obstacles import distance, window
from linmpc.obstacles.base import Array, Group, IntArray, Obstacle, as_shape
from linmpc.obstacles.box import Box, Boxes
from linmpc.obstacles.circle import Circle, Discs
from linmpc.obstacles.points import Clouds, Points, sensed
from linmpc.obstacles.polygon import Polygon

KINDS: tuple[type[Any], ...] = (Circle, Box, Polygon, Points)
"""The obstacle kinds, in the order of their columns in a set."""

_SUBSET_CACHE = 64  # distinct subsets that near() keeps per set
_WINDOW_CACHE = 256  # windows that near() remembers the subset of, per set with nothing moving
_EXACT_NEAR = 64  # near() tests a set of up to this many obstacles without rounding


class ObstacleSet:
    """Obstacles packed into arrays for vectorised distance and cut computations.

    The columns of every per-obstacle result (clearances, cuts) follow :attr:`obstacles`: the
    discs, then the boxes, then the polygons, then the points of the point clouds
    (:data:`KINDS`), each kind in the order given. A cloud (:class:`~linmpc.Points`, or a
    :class:`~linmpc.LaserScan`'s hits) is one obstacle with a column per point.

    Parameters
    ----------
    obstacles : iterable of Circle, Box, Polygon, Points or LaserScan, or an array
        What the controller sees; an item may be an (x, y, r) row, an array as
        :meth:`from_array` reads it, or a live :class:`planners.OccupancyGrid` (its occupied
        cells, :meth:`~linmpc.Points.from_grid`).
    t : float
        Seconds: the time of the positions of the moving discs given as array rows.
    """

    def __init__(self, obstacles: Iterable[Obstacle] | ArrayLike = (), t: float = 0.0) -> None:
        by_kind = _by_kind(obstacles, t)
        groups = [kind.group(members) for kind, members in by_kind.items() if members]
        self._build(groups, None, None)

    @classmethod
    def from_array(cls, rows: ArrayLike, t: float = 0.0) -> ObstacleSet:
        """The obstacles of an array, by its number of columns: (n, 3) static discs
        (x, y, r); (n, 5) discs (x, y, r, vx, vy) with their positions at time ``t``; (n, 4)
        boxes (xmin, ymin, xmax, ymax), as :meth:`planners.OccupancyGrid.boxes` gives them.
        Metres, seconds, m/s.

        Parameters
        ----------
        rows : array (n, 3), (n, 4) or (n, 5)
            The obstacles, one per row.
        t : float
            Seconds: the time of the moving discs' positions.

        Raises
        ------
        ConfigError
            Another shape, or a value that is not a finite number.
        """
        return cls.from_arrays([rows], t)

    @classmethod
    def from_arrays(cls, arrays: Sequence[ArrayLike], t: float = 0.0) -> ObstacleSet:
        """The obstacles of several arrays, each as :meth:`from_array` reads it: a sensor's
        discs and a costmap's boxes at once, say.

        Parameters
        ----------
        arrays : sequence of arrays (n, 3), (n, 4) or (n, 5)
            The obstacles, one per row.
        t : float
            Seconds: the time of the moving discs' positions.

        Raises
        ------
        ConfigError
            An array of another shape, or a value that is not a finite number.
        """
        return cls([_array_of(rows) for rows in arrays], t)

    @classmethod
    def _of(cls, groups: list[Group], source: IntArray, whole: ObstacleSet) -> ObstacleSet:
        sub = cls.__new__(cls)
        sub._build(groups, source, whole)
        return sub

    def _build(
        self, groups: list[Group], source: IntArray | None, whole: ObstacleSet | None
    ) -> None:
        self._groups = groups
        self._kinds = {type(g).kind: g for g in groups}
        sizes = [len(g) for g in groups]
        self._n = sum(sizes)
        self._starts = np.cumsum([0, *sizes]).tolist()
        self._source = np.arange(self._n) if source is None else source
        self._whole = whole  # the set near() took this one from
        # (4, n): x0, y0, x1, y1 of every column, each a contiguous row for the window test.
        if len(groups) == 1:
            self._bbox = groups[0].bbox()
        else:
            self._bbox = np.hstack([g.bbox() for g in groups] or [np.zeros((4, 0))]).copy()
        moving = [g.moving() + start for g, start in zip(groups, self._starts, strict=False)]
        self._moving = np.concatenate(moving) if moving else np.zeros(0, dtype=np.intp)
        self._swept = _swept_rows(groups, self._starts, self._n)
        self._subsets: dict[bytes, ObstacleSet] = {}
        self._windows: dict[tuple[window.Corner, window.Corner], ObstacleSet] = {}
        self._last_window: tuple[window.Corner, window.Corner, ObstacleSet] | None = None

    def __len__(self) -> int:
        return self._n

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.obstacles)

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
        if list(self._kinds) != list(other._kinds):
            return False
        return all(a.same(b) for a, b in zip(self._groups, other._groups, strict=True))

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """Every obstacle, in column order."""
        return tuple(ob for g in self._groups for ob in g.members)

    @property
    def groups(self) -> tuple[Group, ...]:
        """The kinds present, each as its group of packed arrays, in column order."""
        return tuple(self._groups)

    @property
    def whole(self) -> ObstacleSet:
        """The set this one was taken from by :meth:`near` (itself when it was not)."""
        return self._whole if self._whole is not None else self

    def parts(self) -> list[tuple[Group, IntArray]]:
        """Each kind's group with its columns in :attr:`whole` (its part of :attr:`source`), in
        column order."""
        return [
            (g, self._source[start : start + len(g)])
            for g, start in zip(self._groups, self._starts, strict=False)
        ]

    @property
    def source(self) -> IntArray:
        """Each column's obstacle as its column in the set this one was taken from by
        :meth:`near` (its own column when it was not)."""
        return self._source

    def of(self, kind: type[Any]) -> tuple[Any, ...]:
        """The obstacles of ``kind`` (a class of :data:`KINDS`), in order.

        Parameters
        ----------
        kind : type
            Circle, Box or Polygon.
        """
        group = self._kinds.get(kind)
        return () if group is None else group.members

    def columns(self, kind: type[Any]) -> slice:
        """The columns of the obstacles of ``kind``.

        Parameters
        ----------
        kind : type
            Circle, Box or Polygon.
        """
        start, rank = 0, KINDS.index(kind)
        for g in self._groups:
            if g.kind is kind:
                return slice(start, start + len(g))
            if KINDS.index(g.kind) > rank:
                break
            start += len(g)
        return slice(start, start)  # none: where they would be

    # Each shipped kind's obstacles and columns by name (see of() and columns()).
    circles = property(lambda self: self.of(Circle), doc="The discs.")
    boxes = property(lambda self: self.of(Box), doc="The boxes.")
    polygons = property(lambda self: self.of(Polygon), doc="The polygons.")
    circle_columns = property(lambda self: self.columns(Circle), doc="The discs' columns.")
    box_columns = property(lambda self: self.columns(Box), doc="The boxes' columns.")
    polygon_columns = property(lambda self: self.columns(Polygon), doc="The polygons' columns.")
    point_columns = property(lambda self: self.columns(Points), doc="The points' columns.")

    @property
    def since(self) -> Array:
        """Each column's time from which it counts (n,), seconds: a disc's ``t0`` (a surprise's
        appearance), 0 for the rest, which are there from the start."""
        out = np.zeros(self._n)
        discs = self._kinds.get(Circle)
        if isinstance(discs, Discs):
            out[self.circle_columns] = discs.c[:, 4]
        return out

    @property
    def clouds(self) -> Clouds | None:
        """The point clouds' points, packed (their ``xy`` and radii ``r``), or None."""
        clouds = self._kinds.get(Points)
        return clouds if isinstance(clouds, Clouds) else None

    @property
    def radii(self) -> Array:
        """The discs' radii (nc,), metres."""
        discs = self._kinds.get(Circle)
        return discs.r if isinstance(discs, Discs) else np.zeros(0)

    @property
    def box_bounds(self) -> Array:
        """The boxes as rows (x0, y0, x1, y1), (nb, 4), metres."""
        boxes = self._kinds.get(Box)
        return boxes.b if isinstance(boxes, Boxes) else np.zeros((0, 4))

    def centres(self, times: ArrayLike) -> Array:
        """The discs' centres at each time, (T, nc, 2), metres.

        Parameters
        ----------
        times : array (T,)
            Times in seconds.
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        discs = self._kinds.get(Circle)
        return discs.centres(t) if isinstance(discs, Discs) else np.zeros((len(t), 0, 2))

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
        n = self._n
        if not n:  # the empty arena: nothing to test, at every step
            return self
        # A small set is tested exactly: that costs less than the cuts of the extra obstacles
        # a rounded window lets in. A large static one (a map's boxes) is tested once per
        # rounded window, and the last window serves for as long as it holds the one asked for.
        lo, hi = window.window(points, distance)
        coarse = n > _EXACT_NEAR and not self._moving.size
        if coarse:
            last = self._last_window
            if last is not None and window.holds(last[0], last[1], lo, hi):
                return last[2]
        if n > _EXACT_NEAR:
            lo, hi = window.round_out(lo, hi)
        sub = self._windows.get((lo, hi)) if coarse else None
        if sub is not None:
            self._last_window = (lo, hi, sub)
            return sub
        cols = self.within(lo, hi, times)
        if cols.size == n:
            # Every obstacle is near: the set itself, which its own caches never hold (a set
            # that held itself would be a cycle, left for the garbage collector when a step's
            # array is dropped).
            return self
        key = cols.tobytes()
        sub = self._subsets.get(key)
        if sub is None:
            if len(self._subsets) >= _SUBSET_CACHE:
                self._subsets.clear()
            sub = self.subset(cols)
            self._subsets[key] = sub
        if coarse:
            # Many windows hold the same obstacles: they share one subset (and its caches).
            if len(self._windows) >= _WINDOW_CACHE:
                self._windows.clear()
            self._windows[(lo, hi)] = sub
            self._last_window = (lo, hi, sub)
        return sub

    def forget(self) -> None:
        """Drop the subsets :meth:`near` keeps. A subset holds the set it was taken from, so
        the two are a reference cycle while the set keeps it: whoever makes a set for one step
        (a sensor's array, say) calls this when the next one replaces it, and the two go by
        reference counting, never left for the garbage collector."""
        self._subsets.clear()
        self._windows.clear()
        self._last_window = None

    def within(self, lo: window.Corner, hi: window.Corner, times: ArrayLike) -> IntArray:
        """The columns, in order, whose bounding box (a moving disc's swept over ``times``)
        meets the window from ``lo`` to ``hi``.

        Parameters
        ----------
        lo, hi : (float, float)
            The window's lower and upper corners, metres.
        times : array
            The times the moving discs are swept over, seconds.
        """
        box = self._bbox
        if self._moving.size:
            kernel = kernels.get("swept_window")
            if kernel is not None and self._swept is not None:
                t = np.asarray(times, dtype=float)
                cols = np.empty(self._n, dtype=np.intp)
                span = (float(t.min()), float(t.max()))
                count = int(kernel(box, *self._swept, *span, *lo, *hi, cols))
                found: IntArray = cols[:count].copy()
                return found
            box = box.copy()
            for g, start in zip(self._groups, self._starts, strict=False):
                if g.moving().size:
                    box[:, g.moving() + start] = g.swept(np.asarray(times, dtype=float))
        return window.within(box, lo, hi)

    def subset(self, keep: IntArray) -> ObstacleSet:
        """The set of the columns ``keep``, numbered (its :attr:`source`) as in :attr:`whole`.

        Parameters
        ----------
        keep : ndarray of int
            Columns, increasing.
        """
        if keep.size == self._n:
            return self
        whole = self.whole
        if len(self._groups) == 1:  # a map's boxes, at every new window: no split by kind
            groups = [self._groups[0].take(keep)] if keep.size else []
            return ObstacleSet._of(groups, self._source[keep], whole)
        groups = []
        for g, start in zip(self._groups, self._starts, strict=False):
            local = keep[(keep >= start) & (keep < start + len(g))] - start
            if local.size:
                groups.append(g.take(local))
        return ObstacleSet._of(groups, self._source[keep], whole)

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
        p, t = as_shape(points, (-1, 2), "points"), as_shape(times, (-1,), "times")
        if not self._groups:
            return np.zeros((len(p), 0, 2)), np.zeros((len(p), 0, 2)), np.zeros((len(p), 0))
        if fallback_normal is not None:
            fb = as_shape(fallback_normal, (-1, 2), "fallback_normal")
        elif len(p) == 1:  # the robot's own position, at every step
            fb = _PLUS_X
        else:
            fb = np.zeros((len(p), 2))
            fb[:, 0] = 1.0
        return joined([g.nearest(p, t, fb) for g in self._groups])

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

        In bounded memory however many points and obstacles, in a time that grows with the
        obstacles near the points, not with the map (:func:`linmpc.obstacles.distance.least`).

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
        return distance.least(self, points, times, since)


def thinned(obs: ObstacleSet, at: Array, inflation: float, count: int) -> ObstacleSet:
    """``obs`` with its clouds cut down to the few points that bound the free space at ``at``
    (:meth:`~linmpc.obstacles.points.Clouds.thinned`): a step's nearest obstacles are a wall's
    one point, not its hundred.

    Parameters
    ----------
    obs : ObstacleSet
        A step's obstacles near the robot.
    at : array (2,)
        The robot's position, metres.
    inflation : float
        Metres the points are grown by.
    count : int
        The most points kept.
    """
    clouds = obs.clouds
    if clouds is None or len(clouds) <= 1:
        return obs
    kept, pick = clouds.thinned(at, inflation, count)
    groups = [*(g for g in obs._groups if g.kind is not Points), kept]
    start = obs.point_columns.start
    source = np.r_[obs._source[:start], obs._source[start + pick]]
    return ObstacleSet._of(groups, source, obs if obs._whole is None else obs._whole)


def _swept_rows(
    groups: list[Group], starts: list[int], n: int
) -> tuple[Array, Array, IntArray] | None:
    """The moving discs' rows and radii, and each column's moving disc (or -1), for the
    ``swept_window`` kernel; None when nothing moves or something other than a disc does."""
    movers = [(g, start) for g, start in zip(groups, starts, strict=False) if g.moving().size]
    if len(movers) != 1 or not isinstance(movers[0][0], Discs):
        return None
    discs, start = movers[0]
    assert isinstance(discs, Discs)
    moving = discs.moving()
    slot = np.full(n, -1, dtype=np.intp)
    slot[start + moving] = np.arange(moving.size)
    return np.ascontiguousarray(discs.c[moving]), np.ascontiguousarray(discs.r[moving]), slot


class Feed:
    """What a control loop hands over at each step, as an :class:`ObstacleSet`.

    A set as it is; None or nothing as the empty set; obstacle objects; an array
    (:meth:`ObstacleSet.from_array`, moving discs placed at the step's time), or a list of
    arrays of several kinds (:meth:`ObstacleSet.from_arrays`). The same array
    as at the last step gives the same set (static rows), so its window and caches carry over
    from step to step, as a set's do.
    """

    def __init__(self) -> None:
        self._empty = ObstacleSet()
        self._last: tuple[Array, float, ObstacleSet] | None = None
        self._made: ObstacleSet | None = None  # the last set built here, for one step

    def _new(self, obs: ObstacleSet) -> ObstacleSet:
        """``obs``, built for this step: the one built for the step before lets go of its
        subsets (:meth:`ObstacleSet.forget`), so that it goes when nothing else holds it."""
        if self._made is not None and self._made is not obs:
            self._made.forget()
        self._made = obs
        return obs

    def __call__(self, obstacles: object, t: float) -> ObstacleSet:
        """The set of ``obstacles`` at time ``t``.

        Parameters
        ----------
        obstacles : ObstacleSet, obstacles, Points, LaserScan, array, a list of these, or None
            What the loop hands over.
        t : float
            The step's time, seconds.
        """
        if isinstance(obstacles, ObstacleSet):
            return obstacles
        if obstacles is None:
            return self._empty
        if isinstance(obstacles, np.ndarray):
            _within_cap(len(obstacles) if obstacles.ndim else 0)
            last = self._last
            moving = obstacles.ndim == 2 and obstacles.shape[1] == 5
            if (
                last is not None
                and last[0].shape == obstacles.shape
                and (not moving or last[1] == t)
                and np.array_equal(last[0], obstacles)
            ):
                return last[2]
            obs = self._new(ObstacleSet.from_array(obstacles, t))
            self._last = (obstacles.copy(), t, obs)
            return obs
        if (
            isinstance(obstacles, list | tuple)
            and obstacles
            and all(isinstance(rows, np.ndarray) and rows.ndim == 2 for rows in obstacles)
        ):  # arrays of several kinds: discs and boxes, say
            _within_cap(sum(len(rows) for rows in obstacles))
            return self._new(ObstacleSet.from_arrays(obstacles, t))
        iterator = isinstance(obstacles, Iterator)
        if isinstance(obstacles, Iterator):  # read no further than the cap
            obstacles = list(itertools.islice(obstacles, defaults.MAX_STEP_OBSTACLES + 1))
        try:
            count = len(obstacles)  # type: ignore[arg-type]
        except TypeError:
            count = 1  # no collection: the set refuses it
        if count == 0:
            return self._empty
        _within_cap(count, read_to_the_cap=iterator)
        try:
            return self._new(ObstacleSet(obstacles, t))  # type: ignore[arg-type]
        except TypeError:
            raise ConfigError(
                "obstacles must be an ObstacleSet, obstacle objects (Points and LaserScan among "
                "them), an (n, 3), (n, 4) or (n, 5) array, or None; got "
                f"{type(obstacles).__name__}"
            ) from None


def _within_cap(count: int, read_to_the_cap: bool = False) -> None:
    """Refuse more obstacles in one step than :data:`linmpc.defaults.MAX_STEP_OBSTACLES`: each
    is ranked at every stage, and 10 000 moving discs already take about 70 ms a step. A map's
    many boxes are built into an :class:`ObstacleSet` once, which the cap leaves alone."""
    cap = defaults.MAX_STEP_OBSTACLES
    if count > cap:
        raise ConfigError(
            f"obstacles: more than {cap} given to one step (linmpc.defaults.MAX_STEP_OBSTACLES,"
            f" got {count}{' or more' if read_to_the_cap else ''}); build an ObstacleSet once "
            "for more"
        )


def _array_of(rows: ArrayLike) -> Array:
    """``rows`` as a float array, or a :class:`~linmpc.errors.ConfigError` naming them."""
    try:
        return np.asarray(rows, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"obstacles must be an array of numbers, got {rows!r}") from None


def _from_rows(rows: ArrayLike, t: float) -> dict[type[Any], list[Any]]:
    """The obstacles of an array's rows, by kind (see :meth:`ObstacleSet.from_array`)."""
    arr = _array_of(rows)
    if arr.size == 0:
        return {}
    if arr.ndim != 2 or arr.shape[1] not in (3, 4, 5):
        raise ConfigError(
            "obstacles as an array must be (n, 3) discs (x, y, r), (n, 5) moving discs "
            f"(x, y, r, vx, vy) or (n, 4) boxes (xmin, ymin, xmax, ymax), got shape {arr.shape}"
        )
    if not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ConfigError(f"obstacles[{bad[0]}, {bad[1]}] must be finite, got {arr[bad]!r}")
    if arr.shape[1] == 4:
        return {Box: [Box(*row) for row in arr.tolist()]}
    if arr.shape[1] == 3:
        return {Circle: [Circle(*row) for row in arr.tolist()]}
    return {Circle: [Circle(x, y, r, (vx, vy), t) for x, y, r, vx, vy in arr.tolist()]}


def _by_kind(obstacles: object, t: float) -> dict[type[Any], list[Any]]:
    """What :class:`ObstacleSet` is given, as obstacles by kind (:data:`KINDS`)."""
    items: Iterable[Any]
    cloud = sensed(obstacles)
    if cloud is not None:
        items = [cloud]
    elif isinstance(obstacles, np.ndarray):
        items = [obstacles]
    elif isinstance(obstacles, Iterable):
        items = obstacles
    else:
        raise ConfigError(
            "obstacles must be obstacles (Circle, Box, Polygon, Points, LaserScan), (x, y, r)"
            f" rows or an array, got {type(obstacles).__name__}: {obstacles!r}"
        )
    by_kind: dict[type[Any], list[Any]] = {kind: [] for kind in KINDS}
    for i, ob in enumerate(items):
        kind = type(ob) if type(ob) in by_kind else _kind_of(ob)
        cloud = sensed(ob) if kind is None or kind is Points else None  # (a scan, a grid)
        if cloud is not None:
            if len(cloud):  # a scan with no hit holds nothing
                by_kind[Points].append(cloud)
        elif kind is not None:
            by_kind[kind].append(ob)
        elif isinstance(ob, np.ndarray):
            for rows_kind, members in _from_rows(ob, t).items():
                by_kind[rows_kind] += members
        elif isinstance(ob, Sequence) and len(ob) == 3:
            by_kind[Circle].append(Circle(*ob))
        else:
            raise ConfigError(
                f"obstacles[{i}] must be a Circle, a Box, a Polygon, Points, a LaserScan, an"
                f" array of rows or (x, y, r): {ob!r}"
            )
    return by_kind


def _kind_of(ob: object) -> type[Any] | None:
    """The kind of :data:`KINDS` that ``ob`` is an instance of (a subclass's), if any."""
    return next((kind for kind in KINDS if isinstance(ob, kind)), None)


_PLUS_X = np.array([[1.0, 0.0]])
"""The fallback normal of one point (+x), shared: nothing writes to it."""


def joined(parts: list[tuple[Array, Array, Array]]) -> tuple[Array, Array, Array]:
    """Per-kind results (each with one column per member, at least one kind) as one, in column
    order.

    Parameters
    ----------
    parts : list of (ndarray (P, k, 2), ndarray (P, k), ndarray (P, k))
        Each kind's three arrays, in column order.
    """
    if len(parts) == 1:
        return parts[0]
    return (
        np.concatenate([a for a, _, _ in parts], axis=1),
        np.concatenate([b for _, b, _ in parts], axis=1),
        np.concatenate([c for _, _, c in parts], axis=1),
    )
