"""Convex polygons: :class:`Polygon` and its :class:`Polygons`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from linmpc import defaults
from linmpc.compiled import kernels
from linmpc.errors import ConfigError
from linmpc.models import wrap_angle
from linmpc.obstacles.base import Array, Group, IntArray, Shape, contiguous, nearest_outputs
from linmpc.obstacles.nlp import FAR, SHARPNESS

if TYPE_CHECKING:
    from planners import OccupancyGrid


@dataclass(frozen=True)
class Polygon(Shape):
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

    group: ClassVar[type[Group]]
    parked: ClassVar[tuple[float, ...]] = (1.0, 0.0, -FAR, FAR, FAR, FAR, FAR)
    """Per edge: x >= -FAR, far off."""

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
        if np.abs(pts).max() > defaults.MAX_COORDINATE:
            raise ConfigError(
                f"polygon points must be within {defaults.MAX_COORDINATE:g} m of 0, "
                f"got {self.points!r}"
            )
        if len(pts) > defaults.MAX_POLYGON_VERTICES:
            raise ConfigError(
                f"a polygon has at most {defaults.MAX_POLYGON_VERTICES} vertices, got {len(pts)}"
            )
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
        winding = float(np.sum(wrap_angle(np.roll(heading, -1) - heading)))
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


class Polygons(Group):
    """Polygons packed into arrays: vertices (G, K, 2) and half-planes (G, K, 3) of polygons
    with up to K edges; a shorter polygon repeats its last vertex (zero-length edges) and its
    first half-plane.

    Parameters
    ----------
    members : sequence of Polygon
        The polygons.
    packed : (ndarray, ndarray), optional
        Their vertices and half-planes, when the caller has them (a subset's).
    """

    kind = Polygon

    def __init__(self, members: Any, packed: tuple[Array, Array] | None = None) -> None:
        super().__init__(members)
        self.vertices, self.planes = _pack(self.members) if packed is None else packed

    def take(self, keep: IntArray) -> Polygons:
        members = tuple(map(self.members.__getitem__, keep.tolist()))
        return Polygons(members, (self.vertices[keep], self.planes[keep]))

    def same(self, other: Group) -> bool:
        assert isinstance(other, Polygons)
        a, b = self.vertices, other.vertices
        return a.shape == b.shape and np.array_equal(a, b)

    def bbox(self) -> Array:
        v = self.vertices
        return np.ascontiguousarray(np.hstack([v.min(axis=1), v.max(axis=1)]).T)

    def nearest(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        kernel = kernels.get("polygon_nearest")
        if kernel is not None:
            out = nearest_outputs(len(p), len(self.vertices))
            kernel(*contiguous(p, self.vertices, self.planes), *out)
            return out
        # Outside, the nearest point of the nearest edge; inside, leave through the edge with
        # the least depth.
        v, hp = self.vertices, self.planes  # (G, K, 2), (G, K, 3)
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


def _pack(polygons: Sequence[Polygon]) -> tuple[Array, Array]:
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


Polygon.group = Polygons
