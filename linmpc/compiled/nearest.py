"""Each obstacle kind's nearest points, in numba's subset of Python: the nearest surface point,
the unit normal towards a point and the clearance, for discs, boxes and polygons (each group's
``nearest``, :mod:`linmpc.obstacles`).

Each does its numpy twin's operations in the same order, so both give the same numbers to the
last bit (:mod:`linmpc.compiled.kernels`). This module imports only numpy, so that the kernels
can be compiled from it without importing what calls them."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from linmpc.compiled.twin import Twin

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]


def disc_nearest_loop(
    points: Array,
    times: Array,
    fallback: Array,
    c: Array,
    r: Array,
    surface: Array,
    normal: Array,
    clearance: Array,
) -> None:
    """:meth:`linmpc.obstacles.circle.Discs.nearest` as one loop: each point's nearest point
    on each disc (placed at the point's time), the outward normal, and the clearance.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    times : array (P,)
        Seconds.
    fallback : array (P, 2)
        The normal where a point is at a disc's centre.
    c, r : arrays (k, 5), (k,)
        The discs' rows (x, y, vx, vy, t0) and radii.
    surface, normal : arrays (P, k, 2)
        Written.
    clearance : array (P, k)
        Written, metres.
    """
    for i in range(points.shape[0]):
        px, py, t = points[i, 0], points[i, 1], times[i]
        for j in range(c.shape[0]):
            cx = c[j, 0] + c[j, 2] * (t - c[j, 4])
            cy = c[j, 1] + c[j, 3] * (t - c[j, 4])
            dx, dy = px - cx, py - cy
            dist = math.hypot(dx, dy)
            if dist < 1e-9:
                nx, ny = fallback[i, 0], fallback[i, 1]
            else:
                nx, ny = dx / dist, dy / dist
            normal[i, j, 0], normal[i, j, 1] = nx, ny
            surface[i, j, 0] = cx + nx * r[j]
            surface[i, j, 1] = cy + ny * r[j]
            clearance[i, j] = dist - r[j]


def box_nearest_loop(
    points: Array, boxes: Array, surface: Array, normal: Array, clearance: Array
) -> None:
    """:meth:`linmpc.obstacles.box.Boxes.nearest` as one loop: outside a box, its nearest
    point; inside, the way out through its nearest face.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    boxes : array (k, 4)
        Rows (x0, y0, x1, y1), metres.
    surface, normal : arrays (P, k, 2)
        Written.
    clearance : array (P, k)
        Written, metres (minus the depth inside).
    """
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        for j in range(boxes.shape[0]):
            x0, y0, x1, y1 = boxes[j, 0], boxes[j, 1], boxes[j, 2], boxes[j, 3]
            qx, qy = min(max(px, x0), x1), min(max(py, y0), y1)
            dx, dy = px - qx, py - qy
            dist = math.hypot(dx, dy)
            if dist < 1e-12:  # inside: leave through the nearest face (the first of ties)
                depth, fx, fy = px - x0, -1.0, 0.0
                if x1 - px < depth:
                    depth, fx, fy = x1 - px, 1.0, 0.0
                if py - y0 < depth:
                    depth, fx, fy = py - y0, 0.0, -1.0
                if y1 - py < depth:
                    depth, fx, fy = y1 - py, 0.0, 1.0
                normal[i, j, 0], normal[i, j, 1] = fx, fy
                surface[i, j, 0] = px + fx * depth
                surface[i, j, 1] = py + fy * depth
                clearance[i, j] = -depth
            else:
                normal[i, j, 0], normal[i, j, 1] = dx / dist, dy / dist
                surface[i, j, 0], surface[i, j, 1] = qx, qy
                clearance[i, j] = dist


def polygon_nearest_loop(
    points: Array,
    vertices: Array,
    planes: Array,
    surface: Array,
    normal: Array,
    clearance: Array,
) -> None:
    """:meth:`linmpc.obstacles.polygon.Polygons.nearest` as one loop: outside, the nearest
    point of the nearest edge; inside, the way out through the edge of least depth.

    Parameters
    ----------
    points : array (P, 2)
        Metres.
    vertices, planes : arrays (G, K, 2), (G, K, 3)
        The polygons' padded vertices and half-planes ``n' p <= b`` as rows (nx, ny, b).
    surface, normal : arrays (P, G, 2)
        Written.
    clearance : array (P, G)
        Written, metres (minus the depth inside).
    """
    K = vertices.shape[1]
    for i in range(points.shape[0]):
        px, py = points[i, 0], points[i, 1]
        for g in range(vertices.shape[0]):
            best, qx, qy = math.inf, 0.0, 0.0
            for k in range(K):
                vx, vy = vertices[g, k, 0], vertices[g, k, 1]
                nxt = k + 1 if k + 1 < K else 0
                ex, ey = vertices[g, nxt, 0] - vx, vertices[g, nxt, 1] - vy
                length2 = max(ex * ex + ey * ey, 1e-300)  # padded edges are points
                f = min(max(((px - vx) * ex + (py - vy) * ey) / length2, 0.0), 1.0)
                cx, cy = vx + f * ex, vy + f * ey
                dx, dy = px - cx, py - cy
                dist2 = dx * dx + dy * dy
                if dist2 < best:
                    best, qx, qy = dist2, cx, cy
            dist = math.sqrt(best)
            depth, fx, fy = -math.inf, 0.0, 0.0
            for k in range(K):
                signed = px * planes[g, k, 0] + py * planes[g, k, 1] - planes[g, k, 2]
                if signed > depth:
                    depth, fx, fy = signed, planes[g, k, 0], planes[g, k, 1]
            if depth < 0:  # inside
                normal[i, g, 0], normal[i, g, 1] = fx, fy
                surface[i, g, 0] = px - depth * fx
                surface[i, g, 1] = py - depth * fy
                clearance[i, g] = depth
            else:
                if dist < 1e-12:
                    normal[i, g, 0], normal[i, g, 1] = fx, fy
                else:
                    safe = dist
                    normal[i, g, 0] = (px - qx) / safe
                    normal[i, g, 1] = (py - qy) / safe
                surface[i, g, 0], surface[i, g, 1] = qx, qy
                clearance[i, g] = dist


DISC_NEAREST = Twin(
    "disc_nearest",
    disc_nearest_loop,
    signature=(
        "void(f8[:, ::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[:, :, ::1], "
        "f8[:, :, ::1], f8[:, ::1])"
    ),
    numpy="linmpc.obstacles.circle:Discs.nearest",
)
"""The ``disc_nearest`` kernel."""
BOX_NEAREST = Twin(
    "box_nearest",
    box_nearest_loop,
    signature="void(f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1])",
    numpy="linmpc.obstacles.box:Boxes.nearest",
)
"""The ``box_nearest`` kernel."""
POLYGON_NEAREST = Twin(
    "polygon_nearest",
    polygon_nearest_loop,
    signature=(
        "void(f8[:, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1])"
    ),
    numpy="linmpc.obstacles.polygon:Polygons.nearest",
)
"""The ``polygon_nearest`` kernel."""
