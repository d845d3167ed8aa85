"""Generated test and benchmark maps: random cells, mazes and disc arenas, and MovingAI scenario
files with their optimal lengths.

Every generator takes a :class:`numpy.random.Generator`, so the same seed gives the same map.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planners.astar import astar
from planners.grid import OccupancyGrid


def random_cells(
    shape: tuple[int, int], density: float, rng: np.random.Generator
) -> NDArray[np.bool_]:
    """Block each cell independently with probability ``density``.

    Parameters
    ----------
    shape : (rows, cols)
        Grid size in cells.
    density : float
        Probability that a cell is blocked, 0 to 1.
    rng : numpy.random.Generator
        Source of randomness.
    """
    return np.asarray(rng.random(shape) < density)


def maze(shape: tuple[int, int], corridor: int, rng: np.random.Generator) -> NDArray[np.bool_]:
    """A perfect maze (one route between any two places) with corridors ``corridor`` cells wide.

    Walls are one cell thick; the maze is carved by a randomised depth-first search over a lattice
    of rooms, so it has long dead ends, as MovingAI's mazes do.

    Parameters
    ----------
    shape : (rows, cols)
        Grid size in cells.
    corridor : int
        Corridor width in cells.
    rng : numpy.random.Generator
        Source of randomness.
    """
    pitch = corridor + 1
    rooms_r, rooms_c = max(1, (shape[0] - 1) // pitch), max(1, (shape[1] - 1) // pitch)
    occ = np.ones(shape, dtype=bool)
    seen = np.zeros((rooms_r, rooms_c), dtype=bool)

    def carve(r: int, c: int) -> None:
        y, x = 1 + r * pitch, 1 + c * pitch
        occ[y : y + corridor, x : x + corridor] = False

    stack = [(0, 0)]
    seen[0, 0] = True
    carve(0, 0)
    while stack:
        r, c = stack[-1]
        options = [
            (r + dr, c + dc)
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1))
            if 0 <= r + dr < rooms_r and 0 <= c + dc < rooms_c and not seen[r + dr, c + dc]
        ]
        if not options:
            stack.pop()
            continue
        nr, nc = options[int(rng.integers(len(options)))]
        seen[nr, nc] = True
        carve(nr, nc)
        # Open the wall between the two rooms.
        y0, x0 = 1 + min(r, nr) * pitch, 1 + min(c, nc) * pitch
        if nr != r:
            occ[y0 + corridor, x0 : x0 + corridor] = False
        else:
            occ[y0 : y0 + corridor, x0 + corridor] = False
        stack.append((nr, nc))
    return occ


def disc_arena(
    shape: tuple[int, int],
    count: int,
    radius: tuple[float, float],
    rng: np.random.Generator,
) -> NDArray[np.bool_]:
    """``count`` discs with radii drawn uniformly from ``radius`` (in cells) at random centres.

    Parameters
    ----------
    shape : (rows, cols)
        Grid size in cells.
    count : int
        Number of discs.
    radius : (low, high)
        Range of radii in cells.
    rng : numpy.random.Generator
        Source of randomness.
    """
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    occ = np.zeros(shape, dtype=bool)
    for _ in range(count):
        cy, cx = rng.uniform(0, shape[0]), rng.uniform(0, shape[1])
        r = rng.uniform(*radius)
        y0, y1 = max(0, int(cy - r) - 1), min(shape[0], int(cy + r) + 2)
        x0, x1 = max(0, int(cx - r) - 1), min(shape[1], int(cx + r) + 2)
        occ[y0:y1, x0:x1] |= (rows[y0:y1] + 0.5 - cy) ** 2 + (
            cols[:, x0:x1] + 0.5 - cx
        ) ** 2 <= r * r
    return occ


def slam_map(
    shape: tuple[int, int],
    rng: np.random.Generator,
    *,
    mapped: float = 0.5,
    room: int = 120,
    wall: int = 3,
    door: int = 30,
    diagonals: float = 0.4,
    speckle: float = 0.001,
    holes: float = 0.6,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """A map in the style of map_saver's output from a SLAM run: a mapped building in a larger
    canvas of unknown cells, with rooms, doors, diagonal walls, speckle and unseen patches.

    These are what make real maps hard for a grid-to-boxes tracker: a diagonal wall becomes one
    box per row and each speckle cell a box of its own.

    Parameters
    ----------
    shape : (rows, cols)
        Canvas size in cells.
    rng : numpy.random.Generator
        Source of randomness.
    mapped : float
        Fraction of the canvas's area the building covers, 0 to 1 (centred, at a random offset).
    room : int
        Room size in cells.
    wall : int
        Wall thickness in cells.
    door : int
        Door width in cells (one door in each wall between two rooms).
    diagonals : float
        Diagonal wall segments per room, each about a room long, at random angles.
    speckle : float
        Probability that a free cell inside the building is a lone occupied cell (sensor noise).
    holes : float
        Unseen patches per room (discs of unknown cells, 3 to 12 cells across).

    Returns
    -------
    occupied, unknown : ndarray of bool (rows, cols)
        Row 0 is the bottom row, as in :class:`planners.OccupancyGrid`.
    """
    rows, cols = shape
    side = np.sqrt(np.clip(mapped, 0.0, 1.0))
    h, w = max(3 * wall, int(rows * side)), max(3 * wall, int(cols * side))
    r0 = int(rng.integers(0, rows - h + 1))
    c0 = int(rng.integers(0, cols - w + 1))
    occ = np.zeros(shape, dtype=bool)
    unknown = np.ones(shape, dtype=bool)
    unknown[r0 : r0 + h, c0 : c0 + w] = False
    inside = (slice(r0, r0 + h), slice(c0, c0 + w))
    b = occ[inside]  # a view: the building
    b[:wall, :] = b[-wall:, :] = b[:, :wall] = b[:, -wall:] = True
    for k in range(room, h - wall, room):  # walls along the rows, a door per room
        b[k : k + wall, :] = True
        for c in range(wall, w - wall, room):
            gap = c + int(rng.integers(0, max(1, min(room, w - wall - c) - door)))
            b[k : k + wall, gap : gap + door] = False
    for k in range(room, w - wall, room):  # and along the columns
        b[:, k : k + wall] = True
        for r in range(wall, h - wall, room):
            gap = r + int(rng.integers(0, max(1, min(room, h - wall - r) - door)))
            b[gap : gap + door, k : k + wall] = False
    rooms = h * w / room**2
    rr, cc = np.mgrid[0:h, 0:w]
    for _ in range(round(diagonals * rooms)):
        y, x = rng.uniform(0, h), rng.uniform(0, w)
        angle = rng.uniform(0.15, np.pi / 2 - 0.15) * rng.choice([-1, 1])
        dy, dx = np.sin(angle) * room / 2, np.cos(angle) * room / 2
        y0, y1 = int(max(0, y - abs(dy) - wall)), int(min(h, y + abs(dy) + wall + 1))
        x0, x1 = int(max(0, x - abs(dx) - wall)), int(min(w, x + abs(dx) + wall + 1))
        py, px = rr[y0:y1, x0:x1] + 0.5 - y, cc[y0:y1, x0:x1] + 0.5 - x
        along = np.clip((py * dy + px * dx) / (dy * dy + dx * dx), -1.0, 1.0)
        b[y0:y1, x0:x1] |= np.hypot(py - along * dy, px - along * dx) <= wall / 2
    b |= (rng.random(b.shape) < speckle) & ~b
    seen = unknown[inside]
    for _ in range(round(holes * rooms)):
        hy, hx, hr = rng.uniform(0, h), rng.uniform(0, w), rng.uniform(1.5, 6.0)
        hole = (rr + 0.5 - hy) ** 2 + (cc + 0.5 - hx) ** 2 <= hr * hr
        seen |= hole & ~b
    return occ, unknown


def connected_queries(
    occ: NDArray[np.bool_], count: int, rng: np.random.Generator, min_separation: float = 0.0
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``count`` (start, goal) cell pairs inside the largest 8-connected free region.

    Pairs closer than ``min_separation`` cells (straight line) are redrawn.

    Parameters
    ----------
    occ : array of bool (rows, cols)
        The map, True where blocked.
    count : int
        Number of pairs.
    rng : numpy.random.Generator
        Source of randomness.
    min_separation : float
        Smallest straight-line distance between start and goal, in cells.
    """
    labels, found = ndimage.label(~occ, structure=np.ones((3, 3)))
    if found == 0:
        raise ValueError("the map has no free cell")
    sizes = np.bincount(labels.ravel())[1:]
    cells = np.argwhere(labels == 1 + int(np.argmax(sizes)))
    out: list[tuple[tuple[int, int], tuple[int, int]]] = []
    for _ in range(100 * count):
        if len(out) == count:
            break
        a, b = cells[rng.integers(len(cells), size=2)]
        if np.hypot(*(a - b)) >= min_separation:
            out.append(((int(a[0]), int(a[1])), (int(b[0]), int(b[1]))))
    return out


def write_scen(
    path: str | Path,
    map_name: str,
    occ: NDArray[np.bool_],
    queries: Sequence[tuple[tuple[int, int], tuple[int, int]]],
) -> None:
    """Write a MovingAI ``.scen`` file for ``queries`` of (row, col) cells on ``occ``.

    Each line holds the bucket, map, width, height, start x y, goal x y and the optimal length,
    which is computed here with :func:`planners.astar` (x is the column, y the row).

    Parameters
    ----------
    path : str or Path
        The ``.scen`` file to write.
    map_name : str
        The map file name to put on each line.
    occ : array of bool (rows, cols)
        The map, True where blocked.
    queries : sequence of ((row, col), (row, col))
        Start and goal cells.
    """
    grid = OccupancyGrid(occ, 1.0)
    lines = ["version 1"]
    for start, goal in queries:
        best = astar(grid, start, goal).length
        lines.append(
            f"{int(best // 4)}\t{map_name}\t{occ.shape[1]}\t{occ.shape[0]}\t"
            f"{start[1]}\t{start[0]}\t{goal[1]}\t{goal[0]}\t{best:.8f}"
        )
    Path(path).write_text("\n".join(lines) + "\n")
