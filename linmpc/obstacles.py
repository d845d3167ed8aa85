"""Obstacles seen by the controller, and the half-plane cuts tangent to them.

A disc may move at constant velocity. A box is axis-aligned. For a point p, each obstacle gives
its nearest surface point q, the unit normal n from q towards p and the clearance ``|p - q|``
(negative inside). The MPC keeps the robot on the far side of the tangent line through q:
``n' p >= n' q + r_robot + margin``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.errors import ConfigError

Array = NDArray[np.float64]


def _num(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class Circle:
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


@dataclass(frozen=True)
class Box:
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


Obstacle = Circle | Box


class ObstacleSet:
    """Obstacles packed into arrays for vectorised distance and cut computations.

    Parameters
    ----------
    obstacles : iterable of Circle or Box, or array (n, 3) of discs (x, y, radius)
        What the controller sees.
    """

    def __init__(self, obstacles: Iterable[Obstacle] | ArrayLike = ()) -> None:
        circles: list[Circle] = []
        boxes: list[Box] = []
        if isinstance(obstacles, np.ndarray):
            arr = np.asarray(obstacles, dtype=float).reshape(-1, 3)
            circles = [Circle(*row) for row in arr]
        else:
            for i, ob in enumerate(obstacles):  # type: ignore[arg-type]
                if isinstance(ob, Circle):
                    circles.append(ob)
                elif isinstance(ob, Box):
                    boxes.append(ob)
                elif isinstance(ob, Sequence) and len(ob) == 3:
                    circles.append(Circle(*ob))
                else:
                    raise ConfigError(
                        f"obstacles[{i}] must be a Circle, a Box or (x, y, r): {ob!r}"
                    )
        self.circles = tuple(circles)
        self.boxes = tuple(boxes)
        self._c = np.array([[c.x, c.y, c.velocity[0], c.velocity[1], c.t0] for c in circles])
        self._c = self._c.reshape(-1, 5)
        self._r = np.array([c.radius for c in circles], dtype=float)
        self._b = np.array([[b.x0, b.y0, b.x1, b.y1] for b in boxes], dtype=float).reshape(-1, 4)
        self._index()

    def _index(self) -> None:
        """Bounding boxes of the static obstacles, for the cheap test in :meth:`near`."""
        c, r = self._c, self._r
        self._moving = np.flatnonzero((c[:, 2] != 0.0) | (c[:, 3] != 0.0))
        self._bbox = np.vstack(
            [np.column_stack([c[:, 0] - r, c[:, 1] - r, c[:, 0] + r, c[:, 1] + r]), self._b]
        )

    def __len__(self) -> int:
        return len(self.circles) + len(self.boxes)

    def near(self, points: ArrayLike, times: ArrayLike, distance: float) -> ObstacleSet:
        """The obstacles that may come within ``distance`` metres of ``points``.

        A cheap, conservative test on bounding boxes (a moving disc is swept over the span of
        ``times``); it lets the controller skip every obstacle out of reach of its horizon.

        Parameters
        ----------
        points : array (P, 2)
            Positions in metres.
        times : array (P,)
            Their times in seconds.
        distance : float
            Metres.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        lo = p.min(axis=0) - distance
        hi = p.max(axis=0) + distance
        box = self._bbox
        if self._moving.size:
            t = np.asarray(times, dtype=float).reshape(-1)
            ends = self._centres(np.array([t.min(), t.max()]))[:, self._moving]
            r = self._r[self._moving, None]
            box = box.copy()
            box[self._moving, :2] = ends.min(axis=0) - r
            box[self._moving, 2:] = ends.max(axis=0) + r
        keep = np.flatnonzero(
            (box[:, 2] >= lo[0])
            & (box[:, 0] <= hi[0])
            & (box[:, 3] >= lo[1])
            & (box[:, 1] <= hi[1])
        )
        nc = len(self.circles)
        if keep.size == len(box):
            return self
        keep_c, keep_b = keep[keep < nc], keep[keep >= nc] - nc
        sub = ObstacleSet.__new__(ObstacleSet)
        sub.circles = tuple(self.circles[i] for i in keep_c)
        sub.boxes = tuple(self.boxes[i] for i in keep_b)
        sub._c, sub._r, sub._b = self._c[keep_c], self._r[keep_c], self._b[keep_b]
        sub._moving = np.flatnonzero((sub._c[:, 2] != 0.0) | (sub._c[:, 3] != 0.0))
        sub._bbox = box[keep]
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
        if self.boxes or not self.circles:
            parts.append(self._box_part(p))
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

        Each cut is tangent to the obstacle grown by ``inflation``. For a box it is taken at the
        point nearest to the nominal point. For a disc it is taken at the nominal point's radial
        direction, unless the nominal point is inside the grown disc or that direction has not yet
        turned round the disc, on the passing side, past the tangent through the robot's own
        position; then that tangent is used. So a cut
        never excludes both the robot (outside the grown disc) and its nominal point, and a robot
        facing a disc slides past it along the tangent instead of stalling in front of it.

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
            Turn disc cuts towards the passing side as described; False keeps the radial cuts.

        Returns
        -------
        normal : ndarray (P, n, 2)
            Unit normals pointing away from the obstacles.
        offset : ndarray (P, n)
            Right-hand sides b, metres.
        clearance : ndarray (P, n)
            Clearance of each nominal point from each obstacle, metres (negative inside).
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        h = np.asarray(headings, dtype=float).reshape(-1)
        direction = np.column_stack([np.cos(h), np.sin(h)])
        parts = []
        if self.circles:
            centre = self._centres(np.asarray(times, dtype=float).reshape(-1))
            left = np.column_stack([-direction[:, 1], direction[:, 0]])
            radial, dist = self._radial(p, centre, left)
            clear = dist - self._r[None, :]
            normal = radial
            if turn:
                normal = self._turn_towards_side(
                    p,
                    direction,
                    centre,
                    np.asarray(position, dtype=float).reshape(2),
                    float(inflation),
                    radial,
                    clear,
                    arena,
                )
            offset = np.einsum("pnd,pnd->pn", normal, centre) + self._r[None, :] + inflation
            parts.append((normal, offset, clear))
        if self.boxes or not parts:
            surface, normal, clear = self._box_part(p)
            parts.append((normal, np.einsum("pnd,pnd->pn", normal, surface) + inflation, clear))
        if len(parts) == 1:
            return parts[0]
        return (
            np.concatenate([parts[0][0], parts[1][0]], axis=1),
            np.concatenate([parts[0][1], parts[1][1]], axis=1),
            np.concatenate([parts[0][2], parts[1][2]], axis=1),
        )

    def _centres(self, t: Array) -> Array:
        c = self._c
        return np.asarray(c[None, :, 0:2] + c[None, :, 2:4] * (t[:, None, None] - c[None, :, 4:5]))

    def _turn_towards_side(
        self,
        p: Array,
        direction: Array,
        centre: Array,
        position: Array,
        inflation: float,
        radial: Array,
        clearance: Array,
        arena: tuple[float, float, float, float] | None,
    ) -> Array:
        grown = self._r[None, :] + inflation
        side = self._passing_side(p, direction, centre, clearance, grown, arena)
        rel0 = position[None, None, :] - centre
        d0 = np.hypot(rel0[..., 0], rel0[..., 1])
        phi0 = np.arctan2(rel0[..., 1], rel0[..., 0])
        reach = np.arccos(np.minimum(grown / np.maximum(d0, 1e-12), 1.0))
        phi = np.arctan2(radial[..., 1], radial[..., 0])
        rel = side[None, :] * _wrap(phi - phi0)
        # A nominal point inside the grown disc says little about where to pass: use the tangent.
        turn = (rel < reach) | (clearance < inflation)
        if not turn.any():
            return radial
        psi = np.where(turn, phi0 + side[None, :] * reach, phi)
        return np.stack([np.cos(psi), np.sin(psi)], axis=-1)

    def _passing_side(
        self,
        p: Array,
        direction: Array,
        centre: Array,
        clearance: Array,
        grown: Array,
        arena: tuple[float, float, float, float] | None,
    ) -> Array:
        """+1 to pass a disc turning counter-clockwise round it (on its right), -1 clockwise.

        Read off the nominal trajectory where it comes closest; where it runs through the centre,
        take the side with more room from the other obstacles and the arena walls.
        """
        nc = centre.shape[1]
        k = np.argmin(clearance, axis=0)
        cols = np.arange(nc)
        d = direction[k]
        rel = p[k] - centre[k, cols]
        cross = d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0]
        side = -np.sign(cross)
        tied = np.abs(cross) < 1e-3 * np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-9)
        for j in np.flatnonzero(tied):
            lft = np.array([-d[j, 1], d[j, 0]])
            cand = centre[k[j], j] + np.outer([1.0, -1.0], lft) * (grown[0, j] + 0.5)
            room = self.clearance(cand, np.full(2, 0.0))
            room[:, j] = np.inf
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
        return np.asarray(side, dtype=np.float64)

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


def _wrap(a: Array) -> Array:
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi)
