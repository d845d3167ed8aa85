"""Map files: ROS map_server (YAML + image) and MovingAI grid maps (.map) and scenarios (.scen)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

MAX_CELLS = 4096 * 4096
"""Largest grid accepted, in cells (a 200 m square at 5 cm). It bounds what a file or a typo can
make the planner allocate: A* keeps about 30 bytes per cell, the distance transform 8."""

Array = NDArray[np.float64]

MOVINGAI_PASSABLE = frozenset(".GS")


class MapError(ValueError):
    """A map file is unreadable or malformed; the message names the file, line and field."""


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MapError(f"{path}: cannot read map file: {exc}") from None


def read_movingai(path: str | Path) -> NDArray[np.bool_]:
    """The blocked cells of a MovingAI ``.map`` file (row r = the r-th map line).

    Parameters
    ----------
    path : str or Path
        The ``.map`` file; LF or CRLF line endings.

    Returns
    -------
    ndarray of bool (height, width)
        True where blocked; '.', 'G' and 'S' are passable, every other character blocked.
    """
    p = Path(path)
    lines = _read_text(p).replace("\r\n", "\n").replace("\r", "\n").split("\n")
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        text = lines[i].strip()
        if text:
            key, _, value = text.partition(" ")
            header[key.lower()] = value.strip()
        i += 1
    if i == len(lines):
        raise MapError(f"{p}: no 'map' line after the header")
    dims = {}
    for key in ("height", "width"):
        try:
            dims[key] = int(header[key])
        except KeyError:
            raise MapError(f"{p}: header has no '{key}' line") from None
        except ValueError:
            raise MapError(f"{p}: header {key} {header[key]!r} is not an integer") from None
        if dims[key] < 1:
            raise MapError(f"{p}: header {key} must be >= 1, got {dims[key]}")
    h, w = dims["height"], dims["width"]
    if h * w > MAX_CELLS:
        raise MapError(f"{p}: {h} x {w} cells exceed the cap of {MAX_CELLS}")
    body = lines[i + 1 :]
    while body and not body[-1].strip():
        body.pop()
    rows = body[:h]
    if len(rows) < h:
        raise MapError(f"{p}: header says height {h} but the map has {len(rows)} lines")
    occ = np.empty((h, w), dtype=bool)
    for r, row in enumerate(rows):
        if len(row) != w:
            raise MapError(f"{p}: line {i + 2 + r}: {len(row)} characters, header width is {w}")
        occ[r] = [ch not in MOVINGAI_PASSABLE for ch in row]
    return occ


@dataclass(frozen=True)
class ScenEntry:
    """One query of a MovingAI ``.scen`` file: (x, y) are (col, row) cells.

    Attributes
    ----------
    bucket : int
        The file's difficulty bucket.
    map : str
        The map file the query is for.
    width, height : int
        The map's size in cells.
    start, goal : (x, y)
        Cells as (column, row).
    optimal_length : float
        The optimal length the file states, in cells.
    """

    bucket: int
    map: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float

    @property
    def start_cell(self) -> tuple[int, int]:
        """The start as (row, col)."""
        return self.start[1], self.start[0]

    @property
    def goal_cell(self) -> tuple[int, int]:
        """The goal as (row, col)."""
        return self.goal[1], self.goal[0]


def read_scen(path: str | Path) -> list[ScenEntry]:
    """The queries of a MovingAI ``.scen`` file (a ``version`` line, then tab-separated rows).

    Parameters
    ----------
    path : str or Path
        The ``.scen`` file.
    """
    p = Path(path)
    out = []
    for n, raw in enumerate(_read_text(p).replace("\r\n", "\n").split("\n"), start=1):
        line = raw.strip()
        if not line or line.lower().startswith("version"):
            continue
        parts = line.split()
        if len(parts) != 9:
            raise MapError(f"{p}: line {n}: expected 9 fields, got {len(parts)}")
        try:
            b, w, h, sx, sy, gx, gy = (int(parts[k]) for k in (0, 2, 3, 4, 5, 6, 7))
            length = float(parts[8])
        except ValueError:
            raise MapError(f"{p}: line {n}: a field is not a number: {line!r}") from None
        out.append(ScenEntry(b, parts[1], w, h, (sx, sy), (gx, gy), length))
    return out


UNKNOWN = ("threshold", "blocked", "free")
"""How map_saver's unknown cells are read (see :func:`read_ros_yaml`)."""
UNKNOWN_GREY = 205
"""The grey map_saver writes for an unknown cell (trinary and scale images)."""


@dataclass(frozen=True, eq=False)
class RosMap:
    """A map_server map in the world frame, as :func:`read_ros_yaml` returns it.

    Attributes
    ----------
    occupied : ndarray of bool (rows, cols)
        True where blocked. Row 0 is the bottom row, so row index grows with y.
    unknown : ndarray of bool (rows, cols)
        True where the map does not know the cell: map_saver's unknown grey, a value between the
        thresholds, or (with an origin yaw) a cell outside the rotated image. Whether such a
        cell is blocked is ``occupied``'s business; this mask is for messages and figures.
    resolution : float
        Metres per cell.
    origin : (x, y)
        World position in metres of the outer corner of cell (0, 0).
    """

    occupied: NDArray[np.bool_]
    unknown: NDArray[np.bool_]
    resolution: float
    origin: tuple[float, float]


def read_ros_yaml(
    path: str | Path, *, unknown_blocked: bool = True, unknown: str = "threshold"
) -> RosMap:
    """Read a ROS map_server map: the YAML and the image it names.

    Parameters
    ----------
    path : str or Path
        The YAML file (loaded with ``yaml.safe_load``); ``image`` is relative to it.
    unknown_blocked : bool
        Whether cells between the free and occupied thresholds count as blocked.
    unknown : {"threshold", "blocked", "free"}
        The cells map_saver marks unknown (grey 205, or 255 in raw mode): "threshold" classes
        them by the thresholds like any other pixel (map_server's reading: with
        ``free_thresh = 0.25`` they come out free); "blocked" or "free" decides them outright,
        whatever the thresholds.

    Returns
    -------
    RosMap
        The blocked and unknown cells, the resolution and the origin. A non-zero origin yaw
        turns the image about its lower-left corner, as map_server does; the grid returned is
        the world-aligned grid, at the map's resolution, that holds the turned image (nearest
        pixel per cell). Its cells outside the image are blocked and unknown.
    """
    p = Path(path)
    if unknown not in UNKNOWN:
        raise MapError(f"{p}: unknown must be one of {', '.join(UNKNOWN)}, got {unknown!r}")
    try:
        import yaml
        from PIL import Image
    except ImportError as exc:
        raise MapError(f"{p}: reading ROS maps needs PyYAML and Pillow ({exc})") from None
    try:
        meta = yaml.safe_load(_read_text(p))
    except yaml.YAMLError as exc:
        raise MapError(f"{p}: not valid YAML: {_yaml_problem(exc)}") from None
    if not isinstance(meta, dict):
        raise MapError(f"{p}: expected a mapping of map_server keys, got {type(meta).__name__}")
    res = _field(p, meta, "resolution", positive=True)
    origin = meta.get("origin")
    if not isinstance(origin, list | tuple) or len(origin) not in (2, 3):
        raise MapError(f"{p}: origin must be [x, y, yaw], got {origin!r}")
    ox, oy = (_number(p, "origin", v) for v in origin[:2])
    yaw = _number(p, "origin", origin[2]) if len(origin) == 3 else 0.0
    occ_t = _field(p, meta, "occupied_thresh", default=0.65, unit=True)
    free_t = _field(p, meta, "free_thresh", default=0.196, unit=True)
    if free_t >= occ_t:
        # map_server reads a pixel as free below free_thresh and occupied above occupied_thresh:
        # crossed thresholds would make a pixel both.
        raise MapError(f"{p}: free_thresh ({free_t!r}) must be below occupied_thresh ({occ_t!r})")
    negate = meta.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise MapError(f"{p}: negate must be 0 or 1, got {negate!r}")
    mode = meta.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise MapError(f"{p}: mode must be trinary, scale or raw, got {mode!r}")
    image = meta.get("image")
    if not isinstance(image, str) or not image:
        raise MapError(f"{p}: image must name the map's image file, got {image!r}")
    img_path = (p.parent / image) if not Path(image).is_absolute() else Path(image)
    try:
        with Image.open(img_path) as im:
            if im.width * im.height > MAX_CELLS:
                raise MapError(f"{img_path}: {im.width} x {im.height} pixels exceed the cap")
            pixels = _grey(im)
    except MapError:
        raise
    except Exception as exc:  # Pillow raises many types for a bad image
        raise MapError(f"{img_path}: cannot read the map image: {exc}") from None
    pixels = pixels[::-1]  # image row 0 is the top; grid row 0 is the bottom
    if mode == "raw":
        occupied = (pixels > occ_t * 100.0) & (pixels <= 100.0)
        between = pixels > 100.0
        marked = between
    else:
        occ = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
        occupied = occ > occ_t
        between = ~occupied & ~(occ < free_t)
        marked = np.rint(pixels) == (255 - UNKNOWN_GREY if negate else UNKNOWN_GREY)
    blocked = occupied | (between if unknown_blocked else False)
    if unknown != "threshold":
        blocked = np.where(marked, unknown == "blocked", blocked)
    unseen = (between | marked) & ~occupied
    if abs(math.remainder(yaw, 2.0 * math.pi)) > 1e-12:
        return _turned(p, blocked, unseen, res, (ox, oy), yaw)
    return RosMap(np.ascontiguousarray(blocked), np.ascontiguousarray(unseen), res, (ox, oy))


def _turned(
    path: Path,
    blocked: NDArray[np.bool_],
    unseen: NDArray[np.bool_],
    res: float,
    origin: tuple[float, float],
    yaw: float,
) -> RosMap:
    """The map whose image is turned by ``yaw`` about ``origin``, resampled onto the
    world-aligned grid that holds it: each cell takes the pixel under its centre."""
    from scipy import ndimage

    rows, cols = blocked.shape
    c, s = math.cos(yaw), math.sin(yaw)
    turn = np.array([[c, -s], [s, c]])
    corners = np.array([[0, 0], [cols, 0], [0, rows], [cols, rows]], dtype=float) * res @ turn.T
    lo = corners.min(axis=0) + origin
    # The world grid's extent, snapped so a quarter turn maps cells onto pixels exactly.
    size = np.ceil((corners.max(axis=0) - corners.min(axis=0)) / res - 1e-9).astype(int)
    if int(size[0]) * int(size[1]) > MAX_CELLS:
        raise MapError(
            f"{path}: the map turned by its origin yaw needs {size[0]} x {size[1]} cells, "
            f"above the cap of {MAX_CELLS}"
        )
    jj, ii = np.meshgrid(np.arange(size[0]), np.arange(size[1]))
    world = np.stack([lo[0] + (jj + 0.5) * res, lo[1] + (ii + 0.5) * res], axis=-1) - origin
    local = world @ turn / res - 0.5  # the image's (col, row), row 0 at the bottom
    where = [np.rint(local[..., 1]), np.rint(local[..., 0])]
    codes = blocked.astype(np.uint8) + 2 * unseen.astype(np.uint8)
    picked = ndimage.map_coordinates(codes, where, order=0, mode="constant", cval=3)
    return RosMap(
        np.ascontiguousarray(picked % 2 == 1),
        np.ascontiguousarray(picked >= 2),
        res,
        (float(lo[0]), float(lo[1])),
    )


def _grey(im: Any) -> NDArray[np.float64]:
    """The image as grey levels 0..255, as map_server reads it. A 16-bit grey image (Pillow's
    modes "I;16" and "I") is scaled down from its full range, not clipped, as converting to "L"
    would. A colour pixel's grey is the mean of its colour channels (alpha left out), as
    map_server averages them, not Pillow's weighted luminance."""
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        values = np.asarray(im, dtype=float)
        top = 65535.0 if im.mode.startswith("I;16") or values.max(initial=0) > 255 else 255.0
        return np.asarray(values * (255.0 / top))
    if im.mode in ("L", "LA"):
        return np.asarray(im.getchannel(0), dtype=float)
    return np.asarray(np.asarray(im.convert("RGB"), dtype=float).mean(axis=2), dtype=float)


def write_ros_map(
    path: str | Path,
    occupied: NDArray[np.bool_],
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    *,
    unknown: NDArray[np.bool_] | None = None,
    bits: int = 8,
    yaw: float = 0.0,
) -> Path:
    """Write a grid as a ROS map_server map, as map_saver does: ``path`` (YAML) and a PGM image
    beside it.

    Blocked cells are black (0), free ones white (254) and unknown ones grey (205), in trinary
    mode, so :func:`read_ros_yaml` reads back the same grid.

    Parameters
    ----------
    path : str or Path
        The YAML file to write; the image gets the same name with ``.pgm``.
    occupied : ndarray of bool (rows, cols)
        True where blocked; row 0 is the bottom (lowest y) row.
    resolution : float
        Metres per cell.
    origin : (x, y)
        World position in metres of the lower-left cell's outer corner.
    unknown : ndarray of bool (rows, cols), optional
        True where the map does not know the cell (written grey unless also occupied).
    bits : {8, 16}
        Grey depth of the PGM; a 16-bit image holds the same greys scaled to 0..65535.
    yaw : float
        The origin's yaw in radians, written to the YAML as it is (the grid is the image).

    Returns
    -------
    Path
        The YAML file.
    """
    from PIL import Image

    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16, got {bits!r}")
    p = Path(path)
    occ = np.asarray(occupied, dtype=bool)
    grey = np.where(occ, 0, 254)
    if unknown is not None:
        grey = np.where(np.asarray(unknown, dtype=bool) & ~occ, UNKNOWN_GREY, grey)
    image = grey[::-1].astype(np.uint8)
    if bits == 16:
        Image.fromarray((image.astype(np.uint16) * 257).astype(np.uint16)).save(
            p.with_suffix(".pgm")
        )
    else:
        Image.fromarray(image, mode="L").save(p.with_suffix(".pgm"))
    p.write_text(
        f"image: {p.with_suffix('.pgm').name}\nresolution: {float(resolution)!r}\n"
        f"origin: [{float(origin[0])!r}, {float(origin[1])!r}, {float(yaw)!r}]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
    return p


def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapError(f"{path}: {key} must be a finite number, got {value!r}")
    return float(value)


def _yaml_problem(exc: Exception) -> str:
    """PyYAML's error in one line: what is wrong and where (its own text spans several, with
    the offending line drawn under a caret)."""
    problem = getattr(exc, "problem", None) or str(exc).strip().splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
    return f"{problem}{where}"


def _field(
    path: Path,
    meta: dict[str, Any],
    key: str,
    *,
    default: float | None = None,
    positive: bool = False,
    unit: bool = False,
) -> float:
    """The number ``meta[key]`` (or ``default``): > 0 if ``positive``, in [0, 1] if ``unit``."""
    if key not in meta:
        if default is None:
            raise MapError(f"{path}: missing {key}")
        return default
    v = _number(path, key, meta[key])
    if positive and v <= 0:
        raise MapError(f"{path}: {key} must be > 0, got {v!r}")
    if unit and not 0.0 <= v <= 1.0:
        raise MapError(f"{path}: {key} is a probability, between 0 and 1, got {v!r}")
    return v


def write_movingai(path: str | Path, occ: NDArray[np.bool_], *, crlf: bool = False) -> None:
    """Write a MovingAI ``.map`` file: '@' for blocked cells, '.' for free ones.

    Parameters
    ----------
    path : str or Path
        The ``.map`` file to write.
    occ : array of bool (rows, cols)
        True where blocked; row r becomes the r-th map line.
    crlf : bool
        Write CRLF line endings instead of LF.
    """
    rows = ["".join("@" if b else "." for b in row) for row in np.asarray(occ, dtype=bool)]
    nl = "\r\n" if crlf else "\n"
    head = ["type octile", f"height {len(rows)}", f"width {len(rows[0])}", "map"]
    Path(path).write_bytes((nl.join(head + rows) + nl).encode())
