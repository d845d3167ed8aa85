"""Occupancy grids: the map the planner searches.

A grid is a boolean array (``True`` = blocked) with a resolution in metres per cell and the world
position of the outer corner of cell (0, 0). Row index grows with y, column index with x, so the
centre of cell ``(r, c)`` is ``origin + ((c + 0.5) * resolution, (r + 0.5) * resolution)``.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from planners.maps import MAX_CELLS, read_movingai, read_ros_yaml

Circle = tuple[float, float, float]
"""A disc as ``(x, y, radius)`` in metres."""
Rectangle = tuple[float, float, float, float]
"""An axis-aligned box as ``(x0, y0, x1, y1)`` in metres."""


def _finite(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return out


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2-D occupancy grid.

    Parameters
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        ``True`` where a cell is blocked. Row index grows with y.
    resolution : float
        Cell size in metres per cell.
    origin : tuple of float
        World (x, y) in metres of the outer corner of cell (0, 0).
    unknown : ndarray of bool, shape (rows, cols), or None
        ``True`` where a map does not know the cell (map_saver's unknown grey); None when every
        cell is known. Whether such a cell is blocked is ``occupied``'s business: this mask is
        kept for messages and figures.
    """

    occupied: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float] = field(default=(0.0, 0.0))
    unknown: NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupied)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise ValueError(f"occupied must be a non-empty 2-D array, got shape {occ.shape}")
        if occ.size > MAX_CELLS:
            raise ValueError(f"grid of {occ.shape} cells exceeds the cap of {MAX_CELLS} cells")
        res = _finite("resolution", self.resolution)
        if res <= 0:
            raise ValueError(f"resolution must be > 0 m, got {self.resolution!r}")
        ox = _finite("origin x", self.origin[0])
        oy = _finite("origin y", self.origin[1])
        occ = np.ascontiguousarray(occ, dtype=bool)
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        if self.unknown is not None:
            unknown = np.ascontiguousarray(self.unknown, dtype=bool)
            if unknown.shape != occ.shape:
                raise ValueError(f"unknown has shape {unknown.shape}, occupied {occ.shape}")
            unknown.setflags(write=False)
            object.__setattr__(self, "unknown", unknown)
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "origin", (ox, oy))

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the grid."""
        rows, cols = self.occupied.shape
        return int(rows), int(cols)

    @classmethod
    def from_shapes(
        cls,
        width: float,
        height: float,
        resolution: float,
        circles: Iterable[Sequence[float]] = (),
        rectangles: Iterable[Sequence[float]] = (),
        *,
        polygons: Iterable[ArrayLike] = (),
        origin: Sequence[float] = (0.0, 0.0),
    ) -> OccupancyGrid:
        """Rasterise discs, boxes and convex polygons onto a ``width`` x ``height`` metre arena.

        A cell is blocked when its square overlaps a shape (a conservative rasterisation: a free
        cell is free everywhere inside it).

        Parameters
        ----------
        width, height : float
            Size of the arena in metres.
        resolution : float
            Cell size in metres.
        circles : iterable of (x, y, radius)
            Discs in metres.
        rectangles : iterable of (x0, y0, x1, y1)
            Axis-aligned boxes in metres (corners in any order).
        polygons : iterable of arrays (k, 2)
            Convex polygons' vertices in metres, in either order.
        origin : (x, y)
            World position in metres of the arena's lower-left corner; the grid covers
            ``[x, x + width] x [y, y + height]``.

        Returns
        -------
        OccupancyGrid
        """
        w = _finite("width", width)
        h = _finite("height", height)
        res = _finite("resolution", resolution)
        ox, oy = _finite("origin x", origin[0]), _finite("origin y", origin[1])
        if w <= 0 or h <= 0:
            raise ValueError(f"width and height must be > 0 m, got {width!r} x {height!r}")
        if res <= 0:
            raise ValueError(f"resolution must be > 0 m, got {resolution!r}")
        cols = max(1, math.ceil(w / res - 1e-9))
        rows = max(1, math.ceil(h / res - 1e-9))
        if rows * cols > MAX_CELLS:
            raise ValueError(
                f"a {w} x {h} m arena at resolution {res} m needs {rows * cols} cells, "
                f"above the cap of {MAX_CELLS}"
            )
        grid = cls(np.zeros((rows, cols), dtype=bool), res, (ox, oy))
        occ = np.zeros((rows, cols), dtype=bool)
        for i, circle in enumerate(circles):
            cx, cy, r = (_finite(f"circles[{i}][{j}]", v) for j, v in enumerate(circle))
            if r < 0:
                raise ValueError(f"circles[{i}] radius must be >= 0 m, got {r}")
            occ |= grid.disc_cells(cx, cy, r)
        for i, rect in enumerate(rectangles):
            x0, y0, x1, y1 = (_finite(f"rectangles[{i}][{j}]", v) for j, v in enumerate(rect))
            occ |= grid.box_cells(x0, y0, x1, y1)
        for i, poly in enumerate(polygons):
            pts = np.asarray(poly, dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.isfinite(pts).all():
                raise ValueError(f"polygons[{i}] must be 3 or more finite (x, y) points")
            occ |= grid.polygon_cells(pts)
        return cls(occ, res, (ox, oy))

    def _cell_edges(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The lower x of each column and the lower y of each row, metres."""
        rows, cols = self.shape
        ox, oy = self.origin
        x_lo = np.asarray(ox + np.arange(cols) * self.resolution, dtype=np.float64)
        return x_lo, np.asarray(oy + np.arange(rows) * self.resolution, dtype=np.float64)

    def disc_cells(self, cx: float, cy: float, r: float) -> NDArray[np.bool_]:
        """The cells (rows, cols) whose squares overlap the disc of radius ``r`` at (cx, cy).

        Parameters
        ----------
        cx, cy : float
            Centre in metres.
        r : float
            Radius in metres.
        """
        x_lo, y_lo = self._cell_edges()
        res = self.resolution
        # Distance from the centre to the nearest point of each cell square.
        dx = np.maximum(np.maximum(x_lo - cx, cx - (x_lo + res)), 0.0)
        dy = np.maximum(np.maximum(y_lo - cy, cy - (y_lo + res)), 0.0)
        hit: NDArray[np.bool_] = (dy[:, None] ** 2 + dx[None, :] ** 2) < r * r
        return hit

    def box_cells(self, x0: float, y0: float, x1: float, y1: float) -> NDArray[np.bool_]:
        """The cells whose squares overlap the box with corners (x0, y0), (x1, y1).

        Parameters
        ----------
        x0, y0, x1, y1 : float
            Opposite corners in metres, in any order.
        """
        x_lo, y_lo = self._cell_edges()
        res = self.resolution
        x0, x1 = min(x0, x1), max(x0, x1)
        y0, y1 = min(y0, y1), max(y0, y1)
        cx_hit = (x_lo < x1) & (x_lo + res > x0)
        cy_hit = (y_lo < y1) & (y_lo + res > y0)
        hit: NDArray[np.bool_] = cy_hit[:, None] & cx_hit[None, :]
        return hit

    def polygon_cells(self, points: ArrayLike) -> NDArray[np.bool_]:
        """The cells whose squares overlap the convex polygon with these vertices.

        Separating axes: a square and a convex polygon are apart exactly when the x axis, the
        y axis or one of the polygon's edge normals separates their projections.

        Parameters
        ----------
        points : array (k, 2)
            Vertices in metres, in either order; the polygon must be convex.
        """
        pts = np.asarray(points, dtype=float)
        x_lo, y_lo = self._cell_edges()
        res = self.resolution
        cx_hit = (x_lo < pts[:, 0].max()) & (x_lo + res > pts[:, 0].min())
        cy_hit = (y_lo < pts[:, 1].max()) & (y_lo + res > pts[:, 1].min())
        hit: NDArray[np.bool_] = cy_hit[:, None] & cx_hit[None, :]
        rows, cols = np.nonzero(hit)
        if rows.size == 0:
            return hit
        centre = np.column_stack([x_lo[cols] + 0.5 * res, y_lo[rows] + 0.5 * res])
        edges = np.roll(pts, -1, axis=0) - pts
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])
        proj = pts @ normals.T  # (k vertices, k normals)
        lo, hi = proj.min(axis=0), proj.max(axis=0)
        half = 0.5 * res * (np.abs(normals[:, 0]) + np.abs(normals[:, 1]))
        c = centre @ normals.T
        keep = ((c - half < hi) & (c + half > lo)).all(axis=1)
        hit[rows[~keep], cols[~keep]] = False
        return hit

    @classmethod
    def from_movingai(cls, path: str | Path) -> OccupancyGrid:
        """A MovingAI ``.map`` grid: resolution 1, origin (0, 0), row r the r-th map line.

        '.', 'G' and 'S' are passable, every other character blocked; a ``.scen`` (x, y) is
        cell (row=y, col=x). Raises :class:`planners.maps.MapError` for a malformed file.
        """
        return cls(read_movingai(path), 1.0, (0.0, 0.0))

    @classmethod
    def from_ros_yaml(
        cls, path: str | Path, *, unknown_blocked: bool = True, unknown: str = "threshold"
    ) -> OccupancyGrid:
        """A ROS map_server map (YAML and image; needs PyYAML and Pillow).

        The image path is relative to the YAML; origin is the lower-left pixel; ``negate``,
        ``occupied_thresh``, ``free_thresh`` and the trinary, scale and raw modes follow
        map_server. Cells between the thresholds are blocked unless ``unknown_blocked=False``;
        ``unknown`` decides map_saver's unknown cells (see :func:`planners.maps.read_ros_yaml`).
        A non-zero origin yaw turns the image into the world frame (see
        :func:`planners.maps.read_ros_yaml`). The grid's ``unknown`` holds the cells the map
        does not know. Raises :class:`planners.maps.MapError` for a malformed file.
        """
        m = read_ros_yaml(path, unknown_blocked=unknown_blocked, unknown=unknown)
        return cls(m.occupied, m.resolution, m.origin, m.unknown)

    def inflate(self, radius: float, *, border: bool = False) -> OccupancyGrid:
        """Block every cell whose centre lies within ``radius`` metres of a blocked cell's centre.

        Uses the exact Euclidean distance transform of :mod:`scipy.ndimage`.

        Parameters
        ----------
        radius : float
            Inflation radius in metres (typically the robot radius plus a margin).
        border : bool
            Also keep ``radius`` away from the grid's outer edge, as if it were a wall.

        Returns
        -------
        OccupancyGrid
            A new grid; this one is unchanged.
        """
        r = _finite("radius", radius)
        if r < 0:
            raise ValueError(f"inflation radius must be >= 0 m, got {radius!r}")
        if r == 0 or not (border or self.occupied.any()):
            return OccupancyGrid(self.occupied.copy(), self.resolution, self.origin, self.unknown)
        free = np.pad(~self.occupied, 1, constant_values=False) if border else ~self.occupied
        dist = ndimage.distance_transform_edt(free, sampling=self.resolution)
        if border:
            # The pad cell's centre is half a cell beyond the edge; measure from the edge itself.
            dist = dist[1:-1, 1:-1]
            rows, cols = self.shape
            edge = (
                np.minimum.outer(
                    np.minimum(np.arange(rows), np.arange(rows)[::-1]),
                    np.minimum(np.arange(cols), np.arange(cols)[::-1]),
                )
                + 0.5
            )
            dist = np.minimum(dist, edge * self.resolution)
        return OccupancyGrid(
            np.asarray(dist <= r + 1e-12), self.resolution, self.origin, self.unknown
        )

    def inflate_added(
        self, inflated: OccupancyGrid, added: NDArray[np.bool_], radius: float
    ) -> OccupancyGrid:
        """This grid inflated by ``radius``, from ``inflated``, the inflation of this grid
        without the cells ``added``: the same grid as :meth:`inflate` gives, computed near the
        added cells only.

        A cell's distance to the blocked cells of the grown grid is the lesser of its distance
        to this grid's and to the added ones, and an added cell changes nothing beyond
        ``radius``: so only a window round the added cells, ``radius`` wider, gets a distance
        transform. On a 4000 x 4000 map a replan's inflation took 0.5 to 2 s; a few discs'
        window takes milliseconds. The distances are the same floats as the whole grid's, so
        the result is the same to the cell (``tests/test_grid.py``).

        Parameters
        ----------
        inflated : OccupancyGrid
            This grid without the ``added`` cells, inflated by ``radius`` (with or without
            ``border``: the added cells do not change the border's part).
        added : ndarray of bool (rows, cols)
            The cells this grid blocks and that one did not.
        radius : float
            The inflation radius of ``inflated``, metres.

        Returns
        -------
        OccupancyGrid
            A new grid, the blocked cells those of ``inflated`` and of the added cells' inflation.
        """
        r = _finite("radius", radius)
        out = inflated.occupied.copy()
        rows = np.flatnonzero(added.any(axis=1))  # the added cells' extent, not their list
        cols = np.flatnonzero(added.any(axis=0))
        if rows.size:
            pad = int(np.ceil(r / self.resolution)) + 1
            r0, r1 = max(int(rows.min()) - pad, 0), min(int(rows.max()) + pad + 1, self.shape[0])
            c0, c1 = max(int(cols.min()) - pad, 0), min(int(cols.max()) + pad + 1, self.shape[1])
            window = ~added[r0:r1, c0:c1]
            dist = ndimage.distance_transform_edt(window, sampling=self.resolution)
            out[r0:r1, c0:c1] |= dist <= r + 1e-12
        else:
            r0 = r1 = c0 = c1 = 0
        grown = OccupancyGrid(out, self.resolution, self.origin, self.unknown)
        _DERIVED[grown] = (inflated, (r0, r1, c0, c1))
        return grown

    def boxes(self) -> NDArray[np.float64]:
        """The blocked cells merged into axis-aligned boxes, as rows of (x0, y0, x1, y1) in metres.

        Runs of blocked cells along each row are joined, then identical runs on consecutive rows,
        so a wall of any length becomes one box and the box count stays near the wall count.
        """
        occ = self.occupied
        edges = np.diff(np.pad(occ, ((0, 0), (1, 1))).astype(np.int8), axis=1)
        open_runs: dict[tuple[int, int], int] = {}
        out: list[tuple[int, int, int, int]] = []
        for row in range(occ.shape[0] + 1):
            if row < occ.shape[0]:
                starts = np.flatnonzero(edges[row] == 1)
                ends = np.flatnonzero(edges[row] == -1)
                runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
            else:
                runs = set()
            for run in list(open_runs):
                if run not in runs:
                    out.append((run[0], open_runs.pop(run), run[1], row))
            for run in runs:
                open_runs.setdefault(run, row)
        res, (ox, oy) = self.resolution, self.origin
        cells = np.array(sorted(out), dtype=float).reshape(-1, 4)
        return np.column_stack(
            [
                ox + cells[:, 0] * res,
                oy + cells[:, 1] * res,
                ox + cells[:, 2] * res,
                oy + cells[:, 3] * res,
            ]
        )

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """The (row, col) of the cell that contains world point (x, y), in metres.

        The result may lie outside the grid; check it with :meth:`contains`.

        Parameters
        ----------
        x, y : float
            World position in metres.
        """
        col = math.floor((x - self.origin[0]) / self.resolution)
        row = math.floor((y - self.origin[1]) / self.resolution)
        return row, col

    def contains(self, cell: Sequence[int]) -> bool:
        """Whether ``cell`` = (row, col) lies inside the grid.

        Parameters
        ----------
        cell : (row, col)
            A cell index.
        """
        rows, cols = self.shape
        return 0 <= cell[0] < rows and 0 <= cell[1] < cols

    def centers(self, cells: ArrayLike) -> NDArray[np.float64]:
        """World (x, y) in metres of the centres of ``cells``, a (k, 2) array of (row, col).

        Parameters
        ----------
        cells : array of int (k, 2)
            (row, col) of each cell.
        """
        rc = np.asarray(cells, dtype=float).reshape(-1, 2)
        x = self.origin[0] + (rc[:, 1] + 0.5) * self.resolution
        y = self.origin[1] + (rc[:, 0] + 0.5) * self.resolution
        return np.column_stack([x, y])

    def nearest_free(self, cell: Sequence[int], max_distance: float) -> tuple[int, int] | None:
        """The free cell nearest to ``cell`` within ``max_distance`` metres, or None.

        Parameters
        ----------
        cell : (row, col)
            A cell inside the grid.
        max_distance : float
            Search radius in metres.
        """
        row, col = int(cell[0]), int(cell[1])
        if not self.occupied[row, col]:
            return row, col
        reach = max(1, math.ceil(max_distance / self.resolution))
        rows, cols = self.shape
        r0, r1 = max(0, row - reach), min(rows, row + reach + 1)
        c0, c1 = max(0, col - reach), min(cols, col + reach + 1)
        window = self.occupied[r0:r1, c0:c1]
        free_r, free_c = np.nonzero(~window)
        if free_r.size == 0:
            return None
        d2 = (free_r + r0 - row) ** 2 + (free_c + c0 - col) ** 2
        best = int(np.argmin(d2))
        if math.sqrt(float(d2[best])) * self.resolution > max_distance:
            return None
        return int(free_r[best] + r0), int(free_c[best] + c0)


_DERIVED: weakref.WeakKeyDictionary[OccupancyGrid, tuple[OccupancyGrid, tuple[int, int, int, int]]]
_DERIVED = weakref.WeakKeyDictionary()


def derived_from(grid: OccupancyGrid) -> tuple[OccupancyGrid, tuple[int, int, int, int]] | None:
    """The grid ``grid`` was made from by :meth:`OccupancyGrid.inflate_added`, and the window
    (rows r0:r1, columns c0:c1) outside which the two are the same; None for any other grid.
    Lets a search reuse what it built for the first (:func:`planners.astar.astar`'s move bits).

    Parameters
    ----------
    grid : OccupancyGrid
        A grid.
    """
    return _DERIVED.get(grid)
