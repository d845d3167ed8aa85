"""Convex free regions along the path in use: the tracker's constraints for static obstacles
(see :doc:`/concepts/regions`).

The path is simplified and cut into short pieces. Each piece gets a convex region: half-planes
``n' p >= b``, each tangent to one static obstacle grown by the robot's radius and margin, chosen
together in the manner of safe flight corridors (Liu et al., RA-L 2017): the obstacle nearest to
the piece gives a line tangent to it at its point nearest to the piece, every obstacle wholly
behind that line is dropped, and so on until none is left. The nearest pair of points of two
convex sets separates them, so each line holds the whole piece where the piece clears the grown
obstacle, and no such line can close a wedge over the way the path takes. The side the path
passes an obstacle on decides its line; that is the passing side, read off the path once, not
chosen again at every step. A local box round the piece bounds the region's open sides.

A path that runs into an obstacle (a surprise on the path, with no replanning) is first moved
aside of it, on the side with room (:mod:`linmpc.constraints.detour`), and the regions are built
along the detour; where neither side has room, the piece that runs into it gets a wall across the
path, in front of the obstacle, where the robot parks.

Regions are built when a stage first needs them and kept: a :class:`Corridor` belongs to one path
and one set of static obstacles.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from linmpc.constraints.detour import detour, resample
from linmpc.obstacles.base import Array, IntArray
from linmpc.obstacles.box import Box
from linmpc.obstacles.circle import Circle
from linmpc.obstacles.polygon import Polygon
from linmpc.obstacles.set import ObstacleSet
from linmpc.reference.polyline import simplify

log = logging.getLogger("linmpc")

PIECE = 1.0
"""Metres: the longest piece of path one region holds."""
SIMPLIFY = 0.05
"""Metres: the Douglas-Peucker tolerance the path is simplified with first."""
LOCAL = 2.5
"""Metres: how far the local box reaches beyond a piece on every side."""
SAMPLE = 0.05
"""Metres: the spacing of the points a piece is sampled at, to find each obstacle's nearest."""
TIE = 0.05
"""Metres: pieces this much farther from a stage than its nearest count as tied (see assign)."""
MAX_PLANES = 12
"""The most lines a region keeps (a stage takes the ones its point is nearest to)."""


def pieces(points: Array, longest: float = PIECE) -> tuple[Array, Array]:
    """The polyline cut into pieces of at most ``longest`` metres: their starts and ends (S, 2).

    Parameters
    ----------
    points : array (n, 2)
        The polyline, metres.
    longest : float
        Metres.
    """
    pts = resample(points, longest)
    if len(pts) == 1:
        return pts.copy(), pts.copy()
    return pts[:-1].copy(), pts[1:].copy()


def segment_distance(points: Array, a: Array, b: Array) -> Array:
    """Distances (P, S) in metres from each point to each segment from ``a`` to ``b``.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    a, b : array (S, 2)
        The segments' ends, metres.
    """
    d = b - a
    length2 = np.maximum(np.einsum("sd,sd->s", d, d), 1e-18)
    rel = points[:, None, :] - a[None]
    f = np.clip(np.einsum("psd,sd->ps", rel, d) / length2, 0.0, 1.0)
    gap = rel - f[..., None] * d[None]
    return np.asarray(np.hypot(gap[..., 0], gap[..., 1]))


@dataclass(frozen=True)
class _Hull:
    """Static obstacles as padded vertex arrays and radii: a disc is its centre with its radius,
    a box or a polygon its corners with radius 0. Its support in a direction ``n`` is
    ``max_v n' v + r``."""

    vertices: Array  # (n, V, 2)
    radii: Array  # (n,)

    @classmethod
    def of(cls, shapes: tuple[Any, ...]) -> _Hull:
        """The hulls of static discs, boxes and polygons. The boxes, a map's thousands, are
        packed in one go, not one small array each."""
        kinds = (Circle, Box, Polygon)
        for ob in shapes:
            if not isinstance(ob, kinds):
                raise TypeError(f"no hull for {type(ob).__name__}")
        polygons = [i for i, ob in enumerate(shapes) if isinstance(ob, Polygon)]
        size = max([4] + [len(shapes[i].vertices) for i in polygons])
        padded = np.zeros((len(shapes), size, 2))
        radii = np.zeros(len(shapes))
        boxes = [i for i, ob in enumerate(shapes) if isinstance(ob, Box)]
        if boxes:
            b = np.array([(shapes[i].x0, shapes[i].y0, shapes[i].x1, shapes[i].y1) for i in boxes])
            corners = b[:, [[0, 1], [2, 1], [2, 3], [0, 3]]]  # (k, 4, 2), counter-clockwise
            padded[boxes, :4] = corners
            padded[boxes, 4:] = corners[:, :1]
        for i, ob in enumerate(shapes):
            if isinstance(ob, Circle):
                padded[i] = (ob.x, ob.y)
                radii[i] = ob.radius
        for i in polygons:
            v = shapes[i].vertices
            padded[i, : len(v)] = v
            padded[i, len(v) :] = v[0]
        return cls(padded, radii)

    def support(self, cols: IntArray, normal: Array) -> Array:
        """``max_x n' x`` over each obstacle ``cols`` (k,) for one direction ``normal`` (2,)."""
        return np.asarray((self.vertices[cols] @ normal).max(axis=1) + self.radii[cols])


class Corridor:
    """The convex regions along one path, for one set of static obstacles.

    Parameters
    ----------
    path : array (n, 2)
        The path in use (the reference's positions), metres.
    static : ObstacleSet
        The static obstacles (no moving disc).
    inflation : float
        The robot's radius plus the margin, metres.
    arena : (xmin, ymin, xmax, ymax), optional
        The arena; a side beside an obstacle outside it has no room.
    """

    def __init__(
        self,
        path: Array,
        static: ObstacleSet,
        inflation: float,
        arena: tuple[float, float, float, float] | None = None,
    ) -> None:
        self.detour = detour(path, static, inflation, arena)
        self.starts, self.ends = pieces(simplify(self.detour.path, SIMPLIFY))
        self.static = static
        self.inflation = float(inflation)
        self.arena = arena
        self._hull = _Hull.of(static.obstacles)
        count = len(self.starts)
        self.normals = np.zeros((count, MAX_PLANES, 2))
        self.offsets = np.full((count, MAX_PLANES), -np.inf)
        self.sources = np.full((count, MAX_PLANES), -1, dtype=np.intp)
        lo = np.minimum(self.starts, self.ends) - LOCAL
        hi = np.maximum(self.starts, self.ends) + LOCAL
        self.boxes = np.column_stack([lo, hi])  # (S, 4): xmin, ymin, xmax, ymax
        self._built = np.zeros(count, dtype=bool)
        self.piece = 0  # the robot's piece at the last locate()

    def __len__(self) -> int:
        return len(self.starts)

    @property
    def sides(self) -> dict[int, float]:
        """The passing side of each obstacle the path was detoured round (see
        :class:`~linmpc.constraints.detour.Detour`)."""
        return self.detour.sides

    def around(self, points: Array) -> Array:
        """``points`` on a stretch of the path that was detoured, moved onto the way round
        (:meth:`~linmpc.constraints.detour.Detour.around`).

        Parameters
        ----------
        points : array (P, 2)
            Reference positions, metres.
        """
        return self.detour.around(points)

    def locate(self, position: Array, window: int) -> int:
        """The piece the robot at ``position`` is on: the nearest within ``window`` pieces of
        the last one, never going back (the nearest of all when it is far from those).

        Parameters
        ----------
        position : array (2,)
            Metres.
        window : int
            Pieces to search.
        """
        j0 = self.piece
        j1 = min(len(self), j0 + window)
        d = segment_distance(position[None], self.starts[j0:j1], self.ends[j0:j1])[0]
        k = int(np.argmin(d))
        if d[k] > 2.0 * LOCAL:  # lost (a new start, a long detour): search every piece
            d = segment_distance(position[None], self.starts, self.ends)[0]
            self.piece = int(np.argmin(d))
        else:
            self.piece = j0 + k
        return self.piece

    def assign(self, points: Array, start: int, window: int) -> IntArray:
        """Each stage's piece (P,): the nearest of the ``window`` pieces from the last stage's
        on, starting at ``start`` (the robot's), never going back along the horizon; the
        regions of those pieces are built.

        Parameters
        ----------
        points : array (P, 2)
            The stages' nominal positions, metres.
        start : int
            The robot's piece.
        window : int
            Pieces a horizon may span.
        """
        j1 = min(len(self), start + window)
        d = segment_distance(points, self.starts[start:j1], self.ends[start:j1]).tolist()
        out = np.empty(len(points), dtype=np.intp)
        j, ahead = 0, 3  # a stage moves at most a few pieces past the one before
        for k, row in enumerate(d):
            seg = row[j : j + ahead]
            best = min(seg)
            # Ties go forward: a plan standing at the joint of two pieces (parked at the end of
            # one) takes the next one's region, which leads on, not the last one's, which may end
            # in a wall there.
            j += max(i for i, v in enumerate(seg) if v <= best + TIE)
            out[k] = start + j
        self.build(np.unique(out))
        return out

    def stages(
        self, position: Array, states: Array, window: int, kernel: Any = None, out: Any = None
    ) -> IntArray:
        """Each stage's piece (N,) for the robot at ``position``: :meth:`locate`, then
        :meth:`assign` for the stages' positions ``states[1:, :2]``, in numpy or in the
        compiled :func:`linmpc.compiled.regions.stages_loop`, which gives the same pieces.

        Parameters
        ----------
        position : array (2,)
            The robot's, metres.
        states : array (N + 1, nx)
            The nominal states, C-ordered; the position leads each.
        window : int
            Pieces to search.
        kernel : function, optional
            :func:`linmpc.compiled.regions.stages_loop` compiled
            (:func:`linmpc.compiled.kernels.get`).
        out : array (N,) of intp, optional
            Written with the pieces when ``kernel`` is given.
        """
        if kernel is None:
            return self.assign(states[1:, :2], self.locate(position, window), window)
        piece = kernel(
            self.starts,
            self.ends,
            self.piece,
            window,
            position[0],
            position[1],
            states,
            self._built,
            out,
            2.0 * LOCAL,
            TIE,
        )
        if piece < 0:  # a piece whose region is not built yet
            piece = -1 - piece
            self.build(np.unique(out))
        self.piece = piece
        return out  # type: ignore[no-any-return]

    # Building -----------------------------------------------------------------------------
    def build(self, which: IntArray) -> None:
        """Build the regions of the pieces ``which`` not built yet.

        Parameters
        ----------
        which : array of int
            Pieces.
        """
        for j in which[~self._built[which]]:
            self._build(int(j))
            self._built[j] = True

    def _build(self, j: int) -> None:
        a, b = self.starts[j], self.ends[j]
        # Every obstacle whose grown shape meets the local box.
        near = self.static.near(np.array([a, b]), np.zeros(2), LOCAL + self.inflation)
        if not len(near):
            return
        count = max(2, int(np.ceil(float(np.hypot(*(b - a))) / SAMPLE)) + 1)
        samples = a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)
        surface, normal, clear = near.nearest(samples, np.zeros(count))
        at = np.argmin(clear, axis=0)
        cols = np.arange(clear.shape[1])
        dist, o, n = clear[at, cols], surface[at, cols], normal[at, cols]
        source = near.source  # columns in the static set
        alive = np.ones(len(cols), dtype=bool)
        infl, hull = self.inflation, self._hull
        k = 0
        while alive.any() and k < MAX_PLANES:
            i = int(np.flatnonzero(alive)[np.argmin(dist[alive])])
            if dist[i] > 0.0:
                ni = n[i]
                bi = float(ni @ o[i]) + infl
            else:  # the path runs into it, with no room to go round: a wall in front of it
                u = (b - a) / max(float(np.hypot(*(b - a))), 1e-12)
                ni = -u
                bi = float(hull.support(source[i : i + 1], ni)[0]) + infl
            self.normals[j, k], self.offsets[j, k], self.sources[j, k] = ni, bi, source[i]
            k += 1
            alive[i] = False
            rest = np.flatnonzero(alive)
            if rest.size:
                behind = hull.support(source[rest], ni) + infl <= bi + 1e-9
                alive[rest[behind]] = False


class Layers:
    """A tracker's view of the obstacles it is given: the static ones and the moving discs
    apart (kept while the same obstacles come back), and the :class:`Corridor` of the path in
    use (kept while the path and the static obstacles stay the same). Point clouds are in
    neither layer: their lines are built at every step, at each stage
    (:func:`~linmpc.obstacles.points.spread`)."""

    def __init__(self) -> None:
        self._split: tuple[ObstacleSet, ObstacleSet, ObstacleSet, IntArray] | None = None
        self._corridor: tuple[object, ObstacleSet, Corridor] | None = None
        self._said_sealed: set[tuple[float, float]] = set()  # (see corridor)
        self._none = ObstacleSet()  # the layers of a step with a sensor's points alone
        self._no_columns = np.zeros(0, dtype=np.intp)

    def split(self, obs: ObstacleSet) -> tuple[ObstacleSet, ObstacleSet, IntArray]:
        """The static obstacles of ``obs``, its moving discs, and the moving discs' columns in
        ``obs``.

        Parameters
        ----------
        obs : ObstacleSet
            A step's obstacles.
        """
        last = self._split
        if last is not None and (last[0] is obs or last[0].numbered_like(obs)):
            return last[1], last[2], last[3]
        clouds = obs.clouds
        if clouds is not None and len(clouds) == len(obs):  # a sensor's points alone
            if last is not None:
                last[1].forget()
                last[2].forget()
            self._split = (obs, self._none, self._none, self._no_columns)
            return self._none, self._none, self._no_columns
        discs = obs.circles
        moves = np.array([c.velocity != (0.0, 0.0) for c in discs], dtype=bool)
        moving_cols = np.flatnonzero(moves).astype(np.intp)  # discs lead the columns
        # A still disc is where it is whatever its t0: rebuilt without one, the same discs
        # handed as (n, 5) rows at every step give the same static set, and keep its corridor.
        still = [Circle(c.x, c.y, c.radius) for c, m in zip(discs, moves, strict=True) if not m]
        static = ObstacleSet(still + list(obs.boxes) + list(obs.polygons))
        if last is not None and last[1].numbered_like(static):
            static = last[1]
        elif last is not None:
            last[1].forget()  # a set of the step before: no cycle with its subsets is left
        moving = ObstacleSet([discs[i] for i in moving_cols])
        if last is not None:
            last[2].forget()
        self._split = (obs, static, moving, moving_cols)
        return static, moving, moving_cols

    def corridor(
        self,
        path: object,
        static: ObstacleSet,
        inflation: float,
        arena: tuple[float, float, float, float] | None,
    ) -> Corridor:
        """The corridor along ``path`` for ``static``, kept while both stay the same.

        Parameters
        ----------
        path : Reference
            The reference in use (its positions).
        static : ObstacleSet
            The static obstacles.
        inflation : float
            The robot's radius plus its margin, metres.
        arena : (xmin, ymin, xmax, ymax) or None
            Metres.
        """
        last = self._corridor
        if last is not None and last[0] is path and last[1] is static:
            return last[2]
        states = path.states  # type: ignore[attr-defined]
        corridor = Corridor(states[:, :2], static, inflation, arena)
        self._corridor = (path, static, corridor)
        for x, y in corridor.detour.sealed:
            where = (round(x, 1), round(y, 1))
            if where not in self._said_sealed:
                self._said_sealed.add(where)
                log.warning(
                    "the way at (%.2f, %.2f) is sealed: the robot (%.2f m radius with its "
                    "margin) does not fit past the obstacle there, and parks in front of it "
                    'unless a replan ([navigation] replan = "blocked") finds another path',
                    x,
                    y,
                    inflation,
                )
        return corridor
