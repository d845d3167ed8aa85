"""Axis-aligned boxes: :class:`Box` and its :class:`Boxes` (a map's cells, merged, are boxes)."""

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
)
from linmpc.obstacles.nlp import FAR, softplus

if TYPE_CHECKING:
    from planners import OccupancyGrid

_FIELDS = ("x0", "y0", "x1", "y1")


@dataclass(frozen=True)
class Box(Shape):
    """An axis-aligned box [x0, x1] x [y0, y1] in metres.

    Raises
    ------
    ConfigError
        A corner that is not finite, or ``x0 > x1`` or ``y0 > y1``.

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

    group: ClassVar[type[Group]]
    nlp_size: ClassVar[int] = 4
    parked: ClassVar[tuple[float, ...]] = (FAR, FAR, 1.0, 1.0)

    def __post_init__(self) -> None:
        vals = [finite(f"box {n}", getattr(self, n)) for n in _FIELDS]
        x0, y0, x1, y1 = vals
        for low, a, high, b in (("x0", x0, "x1", x1), ("y0", y0, "y1", y1)):
            if a > b:
                raise ConfigError(
                    f"Box takes (xmin, ymin, xmax, ymax), but {low} = {a:g} > {high} = {b:g}; "
                    "give the lower-left corner first"
                )
        for name, v in zip(_FIELDS, vals, strict=True):
            object.__setattr__(self, name, v)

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
        return ca.sqrt(softplus(ca, ax) ** 2 + softplus(ca, ay) ** 2 + 1e-12) - inflation


class Boxes(Group):
    """Boxes packed into arrays: rows (x0, y0, x1, y1), and their corners as (2, k) rows.

    Parameters
    ----------
    members : sequence of Box
        The boxes.
    rows : ndarray (k, 4), optional
        Their rows, when the caller has them already (a subset of a map's boxes).
    """

    kind = Box

    def __init__(self, members: Any, rows: Array | None = None) -> None:
        super().__init__(members)
        if rows is None:
            rows = np.array([[b.x0, b.y0, b.x1, b.y1] for b in self.members], dtype=float)
        self.b: Array = rows.reshape(-1, 4)
        self._bbox: Array = self.b.T.copy()  # (4, k): contiguous rows, for the window test
        self.lo, self.hi = self._bbox[:2], self._bbox[2:]

    def take(self, keep: IntArray) -> Boxes:
        return Boxes(tuple(map(self.members.__getitem__, keep.tolist())), self.b[keep])

    def same(self, other: Group) -> bool:
        assert isinstance(other, Boxes)
        return self.b.shape == other.b.shape and np.array_equal(self.b, other.b)

    def bbox(self) -> Array:
        return self._bbox

    def nearest(self, p: Array, t: Array, fb: Array) -> tuple[Array, Array, Array]:
        kernel = kernels.get("box_nearest")
        if kernel is not None:
            out = nearest_outputs(len(p), len(self.b))
            kernel(*contiguous(p, self.b), *out)
            return out
        b = self.b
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

    def tangents(self, p: Array, t: Array, inflation: float) -> tuple[Array, Array, Array]:
        cut = box_tangents(p[:, :, None], self.lo, self.hi, inflation)
        if cut is None:  # a point inside a box: leave through its nearest face
            return super().tangents(p, t, inflation)
        return cut[0].transpose(0, 2, 1), cut[1], cut[2]

    def nearest_tangents(
        self, p: Array, inflation: float, slots: int
    ) -> tuple[Array, Array, Array, IntArray] | None:
        """The boxes are ranked on their squared distances, and only the chosen ones get a tangent:
        in one compiled loop (:func:`linmpc.compiled.cuts.box_cuts_loop`), or in a few array
        operations over every stage and box. None when a point is inside a chosen box.

        Parameters
        ----------
        p : ndarray (P, 2)
            Points, metres (C-ordered).
        inflation : float
            Robot radius plus margin, metres.
        slots : int
            Cuts per point (fewer than the boxes).
        """
        kernel = kernels.get("box_cuts")
        if kernel is not None:
            P = len(p)
            normal, offset = np.empty((P, slots, 2)), np.empty((P, slots))
            dist, pick = np.empty((P, slots)), np.empty((P, slots), dtype=np.intp)
            if not kernel(p, self.b, inflation, normal, offset, dist, pick):
                return None
            return normal, offset, dist, pick
        q = p[:, :, None]
        # This runs at every step with tens of boxes in reach: a few array operations over
        # every stage and box, then the tangents of the k chosen per stage.
        gap = q - np.minimum(np.maximum(q, self.lo), self.hi)
        gap *= gap
        pick = smallest(gap[:, 0] + gap[:, 1], slots)
        box = self.b[pick].transpose(0, 2, 1)  # (P, 4, k)
        cuts = box_tangents(q, box[:, :2], box[:, 2:], inflation)
        if cuts is None:
            return None
        normal, offset, dist = cuts
        return normal.transpose(0, 2, 1), offset, dist, pick


Box.group = Boxes


SELECT_BY_MIN = 32
"""Columns beyond which :func:`smallest` takes k argmins rather than argpartition."""


def box_tangents(
    p: Array, lo: Array, hi: Array, inflation: float
) -> tuple[Array, Array, Array] | None:
    """Cuts tangent to boxes at their points nearest to ``p``: ``n' p >= n' q + inflation``.

    Every array has x and y as its middle axis, so that broadcasting runs along the boxes
    (the last axis), few operations over every stage and box at once.

    Parameters
    ----------
    p : ndarray (P, 2, 1)
        The points, metres.
    lo, hi : ndarray (2, n) or (P, 2, n)
        The boxes' lower and upper corners, metres.
    inflation : float
        Robot radius plus margin, metres.

    Returns
    -------
    tuple or None
        The unit normals (P, 2, n), the offsets and the clearances (P, n); None when a point is
        inside a box, where the nearest point gives no normal.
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


def smallest(values: Array, k: int) -> IntArray:
    """Columns of the ``k`` smallest values in each row of ``values`` (P, n), n > k.

    ``argpartition`` runs a selection per row, which on a map's window (a hundred boxes for each
    of twenty stages) cost more than the distances themselves; ``k`` vectorised ``argmin`` over
    the rows cost the same whatever n, so those take the rows beyond :data:`SELECT_BY_MIN`
    columns (docs/benchmarks/tuning.md).

    Parameters
    ----------
    values : ndarray (P, n)
        The values.
    k : int
        How many per row.
    """
    if values.shape[1] <= SELECT_BY_MIN:
        return np.argpartition(values, k - 1, axis=1)[:, :k]
    left = values.copy()
    rows = np.arange(len(values))
    pick = np.empty((len(values), k), dtype=np.intp)
    for j in range(k):
        pick[:, j] = col = left.argmin(axis=1)
        left[rows, col] = np.inf
    return pick
