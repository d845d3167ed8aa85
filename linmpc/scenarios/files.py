"""Scenario files (TOML): the arena, the robot, start and goal, obstacles, surprises, MPC and sim.

Every key but ``[start]`` and ``[goal]`` has a default, the paper's value. Unknown keys are an
error, so a typo never silently falls back to a default. See :doc:`/scenario-format`.
"""

from __future__ import annotations

import importlib.util
import math
import re
import sys
import time
import warnings
from collections.abc import Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from linmpc import defaults
from linmpc.control.footprint import Footprint, circumscribed_radius, footprint_of
from linmpc.errors import LinmpcError, ScenarioError, ScenarioWarning, install_line
from linmpc.models import MODELS, Model, make_model, wrap_angle
from linmpc.obstacles import Box, Circle, Polygon
from linmpc.scenarios import sensed as sensed_tables
from linmpc.scenarios.placement import check_placement
from linmpc.scenarios.scenario import Scenario, Surprise
from linmpc.scenarios.settings import (
    REFERENCE_PREFIX,
    MPCSettings,
    NavigationSettings,
    PlannerSettings,
    mpc_table_kinds,
)
from planners import OccupancyGrid
from planners.maps import MAX_CELLS, UNKNOWN

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_MPC_FIELDS = mpc_table_kinds()
MPC_KEYS: dict[str, type] = {k: kind for k, (kind, _) in _MPC_FIELDS.items()}
"""Keys of ``[mpc]`` and their TOML types: every MPCConfig field but those ``[robot]`` and
``[arena]`` set, and the ReferenceSettings fields as ``reference_*`` (see
:func:`linmpc.scenarios.settings.mpc_table_kinds`)."""

ROBOT_KEYS = ("radius", "v_max", "w_max", "mass", "model", "input_delay", "footprint")
"""``[robot]``'s own keys; the rest it may hold are its model's parameters."""

KEYS: dict[str, frozenset[str]] = {
    "": frozenset(
        {"name", "arena", "robot", "start", "goal", "obstacles", "rectangles", "polygons"}
        | {"surprises", "points", "scans"}
        | {"mpc", "sim", "planner", "navigation"}
    ),
    "arena": frozenset({"width", "height", "resolution", "origin", "map", "unknown"}),
    "robot": frozenset(
        set(ROBOT_KEYS) | {name for cls in MODELS.values() for name in cls.parameters()}
    ),
    "start": frozenset({"x", "y", "theta"}),
    "goal": frozenset({"x", "y", "tolerance"}),
    "obstacles": frozenset({"x", "y", "radius"}),
    "rectangles": frozenset({"x0", "y0", "x1", "y1", "xmin", "ymin", "xmax", "ymax"}),
    "polygons": frozenset({"points"}),
    "points": frozenset({"xy", "file"}),
    "scans": frozenset(
        {"ranges", "file", "angle_min", "angle_increment", "range_min", "range_max", "pose"}
    ),
    "surprises": frozenset({"on_path", "x", "y", "radius", "appear_at", "velocity"}),
    "mpc": frozenset(MPC_KEYS),
    "planner": frozenset(f.name for f in fields(PlannerSettings)),
    "sim": frozenset({"max_time", "seed"}),
    "navigation": frozenset(f.name for f in fields(NavigationSettings)),
}
"""The keys each table may hold ("" is the top level); any other key is an error."""


class _Reader:
    """Typed access to one TOML table, with errors that name the file and the field."""

    def __init__(
        self, source: str, table: Mapping[str, Any], where: str, allowed: frozenset[str] | set[str]
    ):
        self.source, self.table, self.where = source, table, where
        if not isinstance(table, Mapping):
            raise self.error(f"{where} must be a table, got {table!r}")
        unknown = sorted(set(table) - allowed)
        if unknown:
            import difflib

            guesses = [difflib.get_close_matches(str(k), allowed, n=1) for k in unknown]
            hint = "".join(
                f"did you mean {self._name(g[0])!r} for {self._name(k)!r}? "
                for k, g in zip(unknown, guesses, strict=True)
                if g
            )
            raise self.error(
                f"unknown key{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(self._name(k) for k in unknown)}; {hint}"
                f"allowed: {', '.join(sorted(allowed))}"
            )

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, message: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {message}")

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        low: float | None = None,
        strict: bool = False,
        infinite: bool = False,
    ) -> float:
        if key not in self.table:
            if default is None:
                raise self.error(f"missing {self._name(key)}")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(f"{self._name(key)} must be a number, got {value!r}")
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (infinite and v > 0)):
            raise self.error(f"{self._name(key)} must be finite, got {value!r}")
        if low is not None and (v < low or (strict and v == low)):
            raise self.error(
                f"{self._name(key)} must be {'>' if strict else '>='} {low:g}, got {value!r}"
            )
        return v

    def integer(self, key: str, default: int, *, low: int) -> int:
        value = self.table.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"{self._name(key)} must be an integer, got {value!r}")
        if value < low:
            raise self.error(f"{self._name(key)} must be >= {low}, got {value!r}")
        return value

    def string(self, key: str, default: str | None) -> str | None:
        value = self.table.get(key, default)
        if value is not None and (not isinstance(value, str) or not value):
            raise self.error(f"{self._name(key)} must be a non-empty string, got {value!r}")
        return value

    def vector(self, key: str, size: int, default: tuple[float, ...]) -> tuple[float, ...]:
        value = self.table.get(key, list(default))
        if not isinstance(value, list) or len(value) != size:
            raise self.error(f"{self._name(key)} must be a list of {size} numbers, got {value!r}")
        sub = _Reader(
            self.source,
            {str(i): v for i, v in enumerate(value)},
            self._name(key),
            {str(i) for i in range(size)},
        )
        return tuple(sub.number(str(i)) for i in range(size))


def scenario_dir() -> Path:
    """The shipped scenarios (the benchmark suite): the ``suite`` folder beside this module in
    an installed package, or ``examples/scenarios`` in a source checkout."""
    here = Path(__file__).resolve().parent
    shipped = here / "suite"
    if shipped.is_dir():
        return shipped
    return here.parents[1] / "examples" / "scenarios"


def shipped_scenarios() -> list[str]:
    """Names of the shipped scenarios, each loadable as ``load_scenario(name)``."""
    return sorted(p.stem for p in scenario_dir().glob("*.toml"))


def describe_shipped() -> list[tuple[str, str]]:
    """Each shipped scenario's name and what it is: the first sentence of the comment that
    opens its file (empty when there is none), after "[maps] extra:" where it reads a map
    file (which needs PyYAML and Pillow)."""
    found = []
    for name in shipped_scenarios():
        text = (scenario_dir() / f"{name}.toml").read_text(encoding="utf-8")
        arena = tomllib.loads(text).get("arena", {})
        needs = "[maps] extra: " if isinstance(arena, dict) and "map" in arena else ""
        comment = []
        for line in text.splitlines():
            if not line.startswith("#"):
                break
            comment.append(line.lstrip("#").strip())
        words = " ".join(comment)
        end = re.search(r"\.\s+(?=[A-Z])", words)  # a sentence's end, not "Fig. 6"
        found.append((name, needs + (words if end is None else words[: end.start() + 1])))
    return found


def safe_name(name: str) -> str:
    """``name`` as one safe file or folder name: letters, digits, ``-``, ``_`` and ``.`` kept,
    every other run of characters (a path separator among them) made ``_``, no leading dot;
    ``scenario`` if nothing is left. A scenario's name never decides where a file goes.

    Parameters
    ----------
    name : str
        A scenario's name.
    """
    safe = re.sub(r"[^\w.-]+", "_", str(name), flags=re.ASCII).lstrip("._")
    return safe[:100] or "scenario"


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file, or a shipped scenario by name.

    Parameters
    ----------
    path : str or Path
        A TOML file (see :doc:`/scenario-format`), or the name of a shipped scenario such as
        ``"paper"`` (see :func:`shipped_scenarios`) when no file of that name exists.

    Raises
    ------
    ScenarioError
        The file cannot be read or parsed, or a field is invalid; the message names it.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1:
        named = scenario_dir() / f"{p.name}.toml"
        if not named.is_file():
            raise ScenarioError(
                f"{path}: no such file, and no shipped scenario of that name "
                f"(shipped: {', '.join(shipped_scenarios())})"
            )
        p = named
    return parse_scenario(read_toml(p, "scenario"), source=str(p))


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file as a dict, or a :class:`ScenarioError` naming the file.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is ("scenario", "sweep"), for the message.
    """
    p = Path(path)
    if p.exists() and not p.is_file():  # a FIFO or a device would block, a folder fail late
        raise ScenarioError(f"{p}: cannot read {what} file: not a regular file")
    try:
        text = p.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read {what} file: {exc}") from None
    try:
        data: dict[str, Any] = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML: {exc}") from None
    return data


def parse_scenario(
    data: Mapping[str, Any], *, source: str = "<scenario>", grid: OccupancyGrid | None = None
) -> Scenario:
    """Validate a scenario given as a parsed TOML mapping.

    Parameters
    ----------
    data : mapping
        The TOML document as a dict.
    source : str
        Name used in error messages (usually the file path).
    grid : planners.OccupancyGrid, optional
        The arena as a grid, in place of ``arena.map``: it sets the arena's size, origin and
        resolution, and its blocked cells are known obstacles.
    """
    started = time.perf_counter()
    top = _Reader(source, data, "", KEYS[""])

    def table(key: str) -> _Reader:
        return _Reader(source, data.get(key, {}), key, KEYS[key])

    name = top.string("name", Path(source).stem or "scenario") or "scenario"
    width, height, resolution, origin, map_grid = _arena(table("arena"), source, grid)
    radius, v_max, w_max, mass, model, outline = _robot(
        table("robot"), source, map_grid is not None
    )
    for key in ("start", "goal"):
        if key not in data:
            raise top.error(f"missing [{key}] table")
    st, gl = table("start"), table("goal")
    # A heading is an angle: one beyond [-pi, pi] is wrapped into it, so that turning changes
    # it (at 1e300 rad, adding w dt changes nothing); pi itself is kept as given.
    theta = st.number("theta", 0.0)
    if abs(theta) > math.pi:
        theta = float(wrap_angle(theta))
    start = (st.number("x"), st.number("y"), theta)
    goal = (gl.number("x"), gl.number("y"))
    tolerance = gl.number("tolerance", defaults.GOAL_TOLERANCE, low=0, strict=True)
    obstacles, rectangles, polygons = _known(source, data)
    sensed = (
        *(sensed_tables.points(r) for r in _array(source, data, "points")),
        *(sensed_tables.scan(r) for r in _array(source, data, "scans")),
    )
    surprises = tuple(_surprise(r) for r in _array(source, data, "surprises"))
    mpc = _mpc(table("mpc"))
    _check_speeds(table("mpc"), mpc, v_max)
    planner = _planner(table("planner"))
    sim = table("sim")
    max_time = sim.number("max_time", defaults.MAX_TIME, low=0, strict=True)
    steps = max_time / mpc.dt
    if steps > defaults.MAX_STEPS:
        raise sim.error(
            f"sim.max_time {max_time:g} s at mpc.dt {mpc.dt:g} s is {steps:.3g} control steps, "
            f"above the cap of {defaults.MAX_STEPS}"
        )
    seed = sim.integer("seed", 0, low=0)
    scenario = Scenario(
        name=name,
        width=width,
        height=height,
        resolution=resolution,
        radius=radius,
        v_max=v_max,
        w_max=w_max,
        mass=mass,
        start=start,
        goal=goal,
        goal_tolerance=tolerance,
        obstacles=obstacles,
        rectangles=rectangles,
        surprises=surprises,
        mpc=mpc,
        max_time=max_time,
        seed=seed,
        source=source,
        origin=origin,
        planner=planner,
        map_grid=map_grid,
        map_boxes=()
        if map_grid is None
        else tuple(Box(*(float(v) for v in row)) for row in map_grid.boxes()),
        model=model,
        polygons=polygons,
        points=sensed,
        input_delay=_input_delay(table("robot")),
        footprint=outline,
        navigation=_navigation(table("navigation")),
    )
    check_placement(scenario)
    return replace(scenario, load_time_s=time.perf_counter() - started)


def _arena(
    arena: _Reader, source: str, grid: OccupancyGrid | None
) -> tuple[float, float, float, tuple[float, float], OccupancyGrid | None]:
    """The ``[arena]`` table: its size, resolution and origin, and its map, if any (which sets
    all three)."""
    width = arena.number("width", defaults.ARENA_WIDTH, low=0, strict=True)
    height = arena.number("height", defaults.ARENA_HEIGHT, low=0, strict=True)
    resolution = arena.number("resolution", defaults.GRID_RESOLUTION, low=0, strict=True)
    cells = math.ceil(width / resolution) * math.ceil(height / resolution)
    if cells > MAX_CELLS:
        raise arena.error(
            f"arena.width {width:g} x arena.height {height:g} m at arena.resolution "
            f"{resolution:g} m needs {cells} planner cells, above the cap of {MAX_CELLS}"
        )
    ox, oy = arena.vector("origin", 2, (0.0, 0.0))
    origin = (ox, oy)
    map_grid = _map(arena, source) if grid is None else _given(arena, grid)
    if map_grid is not None:
        rows, cols = map_grid.shape
        resolution = map_grid.resolution
        width, height = cols * resolution, rows * resolution
        origin = map_grid.origin
    if max(width, height, *map(abs, origin)) > defaults.MAX_COORDINATE:
        raise arena.error(
            f"the arena, {width:g} x {height:g} m from ({origin[0]:g}, {origin[1]:g}), reaches "
            f"beyond {defaults.MAX_COORDINATE:g} m of 0"
        )
    return width, height, resolution, origin, map_grid


def _robot(
    robot: _Reader, source: str, on_map: bool
) -> tuple[float, float, float, float, Model, Footprint | None]:
    """The ``[robot]`` table: its radius (its footprint's disc, with one), limits, mass, model
    and footprint."""
    radius = robot.number("radius", defaults.ROBOT_RADIUS, low=0, strict=True)
    outline = _footprint(robot)
    if outline is not None:
        radius = circumscribed_radius(outline)
    elif on_map and "radius" not in robot.table:
        warnings.warn(
            f"{source}: a map scenario without [robot] radius: the paper's "
            f"{defaults.ROBOT_RADIUS:g} m robot is assumed; give your robot's radius",
            ScenarioWarning,
            stacklevel=3,
        )
    v_max = robot.number("v_max", defaults.V_MAX, low=0, strict=True)
    w_max = robot.number("w_max", defaults.W_MAX, low=0, strict=True)
    mass = robot.number("mass", defaults.MASS, low=0, strict=True)
    return radius, v_max, w_max, mass, _model(robot), outline


def _footprint(robot: _Reader) -> Footprint | None:
    """``[robot] footprint``'s vertices, or None without one; with ``radius`` too, the
    footprint's disc is the robot's (said once, as a ScenarioWarning)."""
    if "footprint" not in robot.table:
        return None
    try:
        outline = footprint_of(robot.table["footprint"], "robot.footprint")
    except LinmpcError as exc:
        raise robot.error(str(exc)) from None
    if "radius" in robot.table:
        warnings.warn(
            f"{robot.source}: [robot] radius and footprint both given: the footprint's disc "
            f"({circumscribed_radius(outline):.3g} m about the reference point) is the robot's",
            ScenarioWarning,
            stacklevel=4,
        )
    return outline


def _input_delay(robot: _Reader) -> float:
    """``[robot] input_delay``, seconds from 0 to :data:`linmpc.defaults.MAX_INPUT_DELAY`."""
    delay = robot.number("input_delay", 0.0, low=0)
    if delay > defaults.MAX_INPUT_DELAY:
        raise robot.error(
            f"robot.input_delay must be at most {defaults.MAX_INPUT_DELAY:g} s "
            f"(linmpc.defaults.MAX_INPUT_DELAY), got {delay:g}"
        )
    return delay


def _known(
    source: str, data: Mapping[str, Any]
) -> tuple[tuple[Circle, ...], tuple[Box, ...], tuple[Polygon, ...]]:
    """The obstacles the planner knows: ``[[obstacles]]``, ``[[rectangles]]``, ``[[polygons]]``."""
    obstacles = tuple(
        _shape(r, Circle, r.number("x"), r.number("y"), r.number("radius", low=0, strict=True))
        for r in _array(source, data, "obstacles")
    )
    rectangles = tuple(_rectangle(r) for r in _array(source, data, "rectangles"))
    polygons = tuple(_polygon(r) for r in _array(source, data, "polygons"))
    return obstacles, rectangles, polygons


CORNERS = ("x0", "y0", "x1", "y1")
BOUNDS = ("xmin", "ymin", "xmax", "ymax")


def _rectangle(r: _Reader) -> Box:
    """A ``[[rectangles]]`` entry: two opposite corners ``x0, y0, x1, y1`` in either order, or
    ``xmin, ymin, xmax, ymax`` as :class:`Box` and the (n, 4) arrays take them."""
    named = [names for names in (CORNERS, BOUNDS) if set(names) & set(r.table)]
    if len(named) > 1:
        raise r.error(f"{r.where}: give {', '.join(CORNERS)} or {', '.join(BOUNDS)}, not both")
    names = named[0] if named else CORNERS
    x0, y0, x1, y1 = (r.number(k) for k in names)
    if names == BOUNDS and (x0 >= x1 or y0 >= y1):
        raise r.error(
            f"{r.where} is empty or inside out: xmin < xmax and ymin < ymax, got "
            f"xmin {x0:g}, xmax {x1:g}, ymin {y0:g}, ymax {y1:g}"
        )
    if x0 == x1 or y0 == y1:
        raise r.error(f"{r.where} is empty: x0 == x1 or y0 == y1")
    # Two opposite corners, in either order (docs/scenario-format.md).
    (x0, x1), (y0, y1) = sorted((x0, x1)), sorted((y0, y1))
    box: Box = _shape(r, Box, x0, y0, x1, y1)
    return box


SECTIONS = ("mpc", "navigation")
"""The scenario tables that :func:`override` may change."""


def override(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """``scenario`` with ``section.key`` values changed, each checked as the file's would be.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    overrides : mapping
        ``"mpc.KEY"`` or ``"navigation.KEY"`` -> value.

    Raises
    ------
    ScenarioError
        A key of no such table or field, or a value it refuses; the message names both.
    """
    tables: dict[str, dict[str, Any]] = {name: {} for name in SECTIONS}
    for key, value in overrides.items():
        section, dot, name = key.partition(".")
        if not dot or section not in tables or not name:
            raise ScenarioError(
                f"{scenario.source}: override {key!r} must be mpc.KEY or navigation.KEY"
            )
        tables[section][name] = value
    mpc, nav = scenario.mpc, scenario.navigation
    if tables["mpc"]:
        reader = _Reader(scenario.source, tables["mpc"], "mpc", KEYS["mpc"])
        mpc = _mpc(reader, scenario.mpc)
        _check_speeds(reader, mpc, scenario.v_max)
    if tables["navigation"]:
        reader = _Reader(scenario.source, tables["navigation"], "navigation", KEYS["navigation"])
        try:
            nav = replace(nav, **reader.table)
        except LinmpcError as exc:
            raise reader.error(f"navigation.{exc}") from None
    return replace(scenario, mpc=mpc, navigation=nav)


def _check_speeds(r: _Reader, mpc: MPCSettings, v_max: float) -> None:
    """A speed the ``[mpc]`` table sets must be one the robot can drive: ``reference_speed`` at
    most 0.9 ``v_max`` and ``cruise_speed`` at most ``v_max``. (The default reference speed is
    capped instead, so that a slow robot needs no setting.)"""
    share = defaults.REFERENCE_SPEED_SHARE  # the tracker keeps the rest to correct with
    if "reference_speed" in r.table and mpc.reference.speed > share * v_max:
        raise r.error(
            f"mpc.reference_speed must be at most {share:g} robot.v_max "
            f"({share * v_max:g} m/s), got {r.table['reference_speed']!r}"
        )
    cruise = mpc.options.get("cruise_speed")
    if "cruise_speed" in r.table and cruise is not None and cruise > v_max:
        raise r.error(
            f"mpc.cruise_speed must be at most robot.v_max ({v_max:g} m/s), "
            f"got {r.table['cruise_speed']!r}"
        )


def _navigation(r: _Reader) -> NavigationSettings:
    try:
        return NavigationSettings(**r.table)
    except LinmpcError as exc:
        raise r.error(f"navigation.{exc}") from None


def _planner(r: _Reader) -> PlannerSettings:
    try:
        return PlannerSettings(**r.table)
    except LinmpcError as exc:
        raise r.error(f"planner.{exc}") from None


def _map(arena: _Reader, source: str) -> OccupancyGrid | None:
    """The ROS map that ``arena.map`` names, relative to the scenario file; it sets the arena."""
    name = arena.string("map", None)
    if name is None:
        if "unknown" in arena.table:
            raise arena.error("arena.unknown applies to a map: give arena.map too")
        return None
    _no_clash(arena, "arena.map")
    path = Path(name)
    if not path.is_absolute() and source != "<scenario>":
        path = Path(source).parent / path
    missing = [m for m in ("yaml", "PIL") if importlib.util.find_spec(m) is None]
    if missing:
        raise arena.error(
            f"arena.map needs PyYAML and Pillow ({', '.join(missing)} missing): "
            + install_line("pyyaml pillow", "maps")
        )
    unknown = arena.string("unknown", "threshold")
    if unknown not in UNKNOWN:
        raise arena.error(f"arena.unknown must be one of {', '.join(UNKNOWN)}, got {unknown!r}")
    try:
        return OccupancyGrid.from_ros_yaml(path, unknown=str(unknown))
    except ValueError as exc:  # MapError, or a grid above the size cap
        raise arena.error(f"arena.map {name!r}: {exc}") from None


def _no_clash(arena: _Reader, what: str) -> None:
    clash = sorted({"width", "height", "resolution", "origin"} & set(arena.table))
    if clash:
        raise arena.error(
            f"arena.{clash[0]} cannot be given with {what}: the map sets the arena's size, "
            f"origin and resolution"
        )


def _given(arena: _Reader, grid: OccupancyGrid) -> OccupancyGrid:
    """A grid handed in as the arena (see :func:`parse_scenario`)."""
    if not isinstance(grid, OccupancyGrid):
        raise arena.error(f"the arena must be a planners.OccupancyGrid, got {grid!r}")
    if "map" in arena.table:
        raise arena.error("give arena.map or a grid, not both")
    _no_clash(arena, "a grid")
    return grid


def _array(source: str, data: Mapping[str, Any], key: str) -> list[_Reader]:
    items = data.get(key, [])
    if not isinstance(items, list):
        raise ScenarioError(
            f"{source}: {key} must be an array of tables ([[{key}]]), got {items!r}"
        )
    return [_Reader(source, item, f"{key}[{i}]", KEYS[key]) for i, item in enumerate(items)]


def _shape(r: _Reader, kind: Any, *values: float) -> Any:
    """The obstacle of ``kind`` with these values, its own refusal naming the file and table."""
    try:
        return kind(*values)
    except LinmpcError as exc:
        raise r.error(f"{r.where}: {exc}") from None


def _polygon(r: _Reader) -> Polygon:
    if "points" not in r.table:
        raise r.error(f"{r.where}: missing points = [[x, y], ...]")
    points = r.table["points"]
    ok = isinstance(points, list) and all(
        isinstance(pt, list)
        and len(pt) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pt)
        for pt in points
    )
    if not ok:
        raise r.error(f"{r.where}.points must be a list of [x, y] numbers, got {points!r}")
    try:
        return Polygon(tuple((float(x), float(y)) for x, y in points))
    except LinmpcError as exc:
        raise r.error(f"{r.where}.points: {exc}") from None


def _surprise(r: _Reader) -> Surprise:
    radius = r.number("radius", low=0, strict=True)
    appear = r.number("appear_at", 0.0, low=0)
    velocity = r.vector("velocity", 2, (0.0, 0.0))
    if "on_path" in r.table:
        if "x" in r.table or "y" in r.table:
            raise r.error(f"{r.where}: give on_path or x and y, not both")
        frac = r.number("on_path", low=0)
        if frac > 1:
            raise r.error(f"{r.where}.on_path must be in [0, 1], got {frac!r}")
        return Surprise(radius, appear, (velocity[0], velocity[1]), on_path=frac)
    if "x" not in r.table and "y" not in r.table:
        raise r.error(f"{r.where}: give on_path, or x and y")
    return Surprise(radius, appear, (velocity[0], velocity[1]), x=r.number("x"), y=r.number("y"))


def _model(robot: _Reader) -> Model:
    """The ``[robot] model`` with the parameters of it that the table sets."""
    name = robot.string("model", defaults.MODEL)
    assert name is not None
    if name not in MODELS:
        raise robot.error(f"robot.model {name!r} is unknown; allowed: {', '.join(sorted(MODELS))}")
    own = MODELS[name].parameters()
    others = sorted(k for k in robot.table if k in KEYS["robot"] - set(ROBOT_KEYS) and k not in own)
    if others:
        raise robot.error(
            f"robot.{others[0]} is not a parameter of model {name!r}; "
            f"allowed: {', '.join(own) or 'none'}"
        )
    params = {k: robot.number(k, low=0, strict=True) for k in own if k in robot.table}
    try:
        return make_model(name, **params)
    except LinmpcError as exc:
        raise robot.error(str(exc)) from None


def _mpc(r: _Reader, base: MPCSettings | None = None) -> MPCSettings:
    """The ``[mpc]`` table's values typed, on top of ``base`` (the defaults without it)."""
    out: dict[str, Any] = {}
    for key, kind in MPC_KEYS.items():
        if key not in r.table:
            continue
        if kind is bool:
            if not isinstance(r.table[key], bool):
                raise r.error(f"mpc.{key} must be true or false, got {r.table[key]!r}")
            out[key] = r.table[key]
        elif kind is int:
            out[key] = r.integer(key, 0, low=1 if key == "horizon" else 0)
        elif kind is str:
            out[key] = r.string(key, None)
        elif kind is list:
            out[key] = r.vector(key, _MPC_FIELDS[key][1], ())
            if min(out[key]) < 0:
                raise r.error(f"mpc.{key} must be >= 0, got {r.table[key]!r}")
        elif kind is dict:
            if not isinstance(r.table[key], Mapping):
                raise r.error(f"mpc.{key} must be a table of solver settings, got {r.table[key]!r}")
            out[key] = dict(r.table[key])
        else:
            strict = key in ("dt", "time_limit", "cruise_speed", "arrival_time") or key.startswith(
                REFERENCE_PREFIX
            )
            out[key] = r.number(key, low=0, strict=strict)
    # The tracker's own checks, in one place: a value MPCConfig refuses is refused here, naming
    # the file. (Solver settings are checked by the solver itself, when the tracker is built.)
    try:
        settings = (base or MPCSettings()).merged(out)
    except LinmpcError as exc:
        raise r.error(f"mpc.{exc}") from None  # its messages start with the field's name
    if "solver" in out:
        from linmpc.solvers import resolve

        try:
            resolve(out["solver"])
        except LinmpcError as exc:
            raise r.error(f"mpc.solver: {exc}") from None
    return settings
