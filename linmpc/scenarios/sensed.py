"""A scenario's sensed obstacles: ``[[points]]`` (a point cloud, inline or from a file) and
``[[scans]]`` (a recorded laser scan and the sensor's pose), each known to the planner as
:class:`~linmpc.Points` (see docs/scenario-format.md)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from linmpc import defaults
from linmpc.errors import LinmpcError, ScenarioError
from linmpc.obstacles.points import LaserScan, Points


class _Table(Protocol):
    """What the readers ask of one TOML table (the scenario file's reader): its values, where
    it is, and typed access with errors that name the file and the field."""

    table: Mapping[str, Any]
    source: str
    where: str

    def error(self, message: str) -> ScenarioError:
        """The error to raise, naming the file."""
        ...

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        low: float | None = None,
        strict: bool = False,
        infinite: bool = False,
    ) -> float:
        """The number ``key`` (its default if absent), checked."""
        ...

    def vector(self, key: str, size: int, default: tuple[float, ...]) -> tuple[float, ...]:
        """The ``size`` numbers ``key``, checked."""
        ...

    def string(self, key: str, default: str | None) -> str | None:
        """The non-empty string ``key``, or its default."""
        ...


def points(r: _Table) -> Points:
    """A ``[[points]]`` entry: ``xy = [[x, y], ...]`` or ``file`` (two columns of numbers,
    commas or spaces, ``#`` comments; or a ``.npy`` array), metres in the world.

    Parameters
    ----------
    r : table
        The entry.
    """
    xy = _numbers(r, "xy")
    try:
        return Points(np.asarray(xy, dtype=float).reshape(-1, 2) if np.size(xy) else xy)
    except (LinmpcError, ValueError) as exc:
        raise r.error(f"{r.where}: {exc}") from None


def scan(r: _Table) -> Points:
    """A ``[[scans]]`` entry's hits: ``ranges`` (or ``file``, one range per number),
    ``angle_min``, ``angle_increment``, ``range_min`` (0), ``range_max`` (no limit) and the
    sensor's ``pose = [x, y, theta]`` in the world (:class:`~linmpc.LaserScan`).

    Parameters
    ----------
    r : table
        The entry.
    """
    ranges = np.asarray(_numbers(r, "ranges"), dtype=float).reshape(-1)
    try:
        return LaserScan(
            ranges,
            r.number("angle_min"),
            r.number("angle_increment"),
            range_min=r.number("range_min", 0.0, low=0),
            range_max=r.number("range_max", np.inf, low=0, strict=True, infinite=True),
            pose=r.vector("pose", 3, (np.nan,) * 3) if "pose" in r.table else _missing(r, "pose"),
        ).points()
    except LinmpcError as exc:
        raise r.error(f"{r.where}: {exc}") from None


def _missing(r: _Table, key: str) -> Any:
    raise r.error(f"missing {r.where}.{key}")


def _numbers(r: _Table, key: str) -> Any:
    """The entry's inline ``key`` or the numbers of its ``file`` (relative to the scenario)."""
    if (key in r.table) == ("file" in r.table):
        raise r.error(f"{r.where}: give {key} or file, one of them")
    if key in r.table:
        values = r.table[key]
        try:
            arr = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise r.error(f"{r.where}.{key} must be numbers, got {values!r}") from None
    else:
        name = r.string("file", None)
        path = Path(str(name))
        if not path.is_absolute() and r.source != "<scenario>":
            path = Path(r.source).parent / path
        if not path.is_file():
            raise r.error(f"{r.where}.file {name!r}: no such file ({path})")
        try:
            if path.suffix == ".npy":
                arr = np.asarray(np.load(path, allow_pickle=False), dtype=float)
            else:
                text = path.read_text()
                arr = np.loadtxt(text.splitlines(), delimiter="," if "," in text else None, ndmin=1)
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            raise r.error(f"{r.where}.file {name!r}: not a table of numbers ({exc})") from None
    if arr.size > 2 * defaults.MAX_STEP_OBSTACLES:
        raise r.error(
            f"{r.where}: {arr.size} numbers, above the cap of {2 * defaults.MAX_STEP_OBSTACLES}"
            " (linmpc.defaults.MAX_STEP_OBSTACLES points)"
        )
    return arr
