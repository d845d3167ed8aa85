"""A robot's outline in its own frame (``[robot] footprint``, ``MPCConfig.footprint``): a
rectangle by its length and width, or a convex polygon's vertices, and the disc that holds it
(see :doc:`/concepts/robot`).

The tracker, the planner and the collision check hold the robot to the footprint's
circumscribed disc about its reference point (the wheel axle's midpoint, the pose the state
gives): safe for any heading, and no tighter than the outline's farthest corner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from linmpc import defaults
from linmpc.errors import ConfigError

Footprint = tuple[tuple[float, float], ...]


def footprint_of(value: Any, name: str = "footprint") -> Footprint:
    """The footprint's vertices (counter-clockwise, metres, the robot's frame: x ahead, y left)
    from ``{length, width[, offset]}`` (a rectangle centred ``offset`` ahead of the reference
    point, 0 by default) or a list of (x, y) vertices of a convex polygon.

    Parameters
    ----------
    value : mapping or sequence of (x, y)
        The footprint as given.
    name : str
        The field, for the messages.

    Raises
    ------
    ConfigError
        Another form, a size that is not a positive finite number, or a polygon that is not
        convex (three vertices or more, no zero area, no reflex vertex); the message names
        ``name``.
    """
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"length", "width", "offset"})
        if unknown or not {"length", "width"} <= set(value):
            raise ConfigError(
                f"{name} as a rectangle takes length, width and (optional) offset, got "
                f"{sorted(value)}"
            )
        length, width = (_size(name, k, value[k]) for k in ("length", "width"))
        offset = _number(name, "offset", value.get("offset", 0.0))
        x0, x1, y = offset - 0.5 * length, offset + 0.5 * length, 0.5 * width
        return ((x0, -y), (x1, -y), (x1, y), (x0, y))
    from linmpc.obstacles.polygon import Polygon

    try:
        polygon = Polygon(tuple(tuple(p) for p in value))
    except (ConfigError, TypeError, ValueError) as exc:
        raise ConfigError(
            f"{name} must be {{length, width}} or convex (x, y) vertices: {exc}"
        ) from None
    return tuple((float(x), float(y)) for x, y in polygon.points)


def circumscribed_radius(footprint: Footprint) -> float:
    """The radius of the disc about the reference point that holds the footprint: its farthest
    vertex, metres.

    Parameters
    ----------
    footprint : tuple of (x, y)
        The vertices, metres.
    """
    return float(max(math.hypot(x, y) for x, y in footprint))


def _size(name: str, key: str, v: Any) -> float:
    x = _number(name, key, v)
    if x <= 0:
        raise ConfigError(f"{name}.{key} must be > 0 m, got {v!r}")
    return x


def _number(name: str, key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
        raise ConfigError(f"{name}.{key} must be a number of metres, got {v!r}")
    x = float(v)
    if not math.isfinite(x) or abs(x) > defaults.MAX_COORDINATE:
        raise ConfigError(f"{name}.{key} must be finite metres, got {v!r}")
    return x
