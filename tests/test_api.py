"""The public names, where the docs say they are: every name of ``linmpc.__all__`` from
``import linmpc``, the documented names of the rooms' packages (``linmpc.solvers``,
``linmpc.models``, ``linmpc.obstacles``, ``planners``), and every dotted ``linmpc.`` name the
README, the docs pages and the tutorials mention, so that a module that moves takes its mentions
with it."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

import linmpc

ROOT = Path(__file__).resolve().parent.parent

FRONT_DOOR = {
    "Box",
    "Circle",
    "ConfigError",
    "DiffDrive",
    "LTVTracker",
    "LaserScan",
    "LinmpcError",
    "MPCConfig",
    "MissingDependency",
    "Model",
    "ObstacleSet",
    "PlanningError",
    "Points",
    "Polygon",
    "Recorder",
    "Reference",
    "ScenarioError",
    "ScenarioWarning",
    "SolverNotFound",
    "StepRecord",
    "Unicycle",
    "__version__",
    "available_solvers",
    "body_velocity",
    "euler_step",
    "exact_step",
    "from_log",
    "generate",
    "load_scenario",
    "make_model",
    "make_tracker",
    "plan",
    "plan_path",
    "register",
    "simulate",
    "wheel_speeds",
    "wrap_angle",
}
"""``import linmpc`` gives these (DESIGN's contracts and the README)."""

ROOM_NAMES = {
    "linmpc.solvers": {"available_solvers", "register", "make_backend", "from_function"},
    "linmpc.models": {"MODELS", "Model", "Unicycle", "DiffDrive", "make_model"},
    "linmpc.obstacles": {
        *("KINDS", "Obstacle", "Circle", "Box", "Polygon", "Points", "LaserScan", "ObstacleSet"),
    },
    "planners": {"OccupancyGrid", "astar", "GridPath", "NoPathError"},
}
"""Names the docs import from a room's package."""


def test_the_front_door_has_every_public_name():
    assert set(linmpc.__all__) == FRONT_DOOR
    for name in FRONT_DOOR:
        assert getattr(linmpc, name) is not None, name
    assert set(linmpc.__all__) <= set(dir(linmpc))


def test_a_front_door_name_is_the_object_its_module_defines():
    from linmpc.control.tracker import LTVTracker
    from linmpc.scenarios.planning import plan_path
    from linmpc.sim.log import from_log

    assert linmpc.LTVTracker is LTVTracker
    assert linmpc.plan_path is plan_path and linmpc.from_log is from_log


@pytest.mark.parametrize("package", sorted(ROOM_NAMES))
def test_the_rooms_packages_give_their_documented_names(package):
    module = importlib.import_module(package)
    missing = sorted(n for n in ROOM_NAMES[package] if not hasattr(module, n))
    assert not missing


def _resolves(dotted: str) -> bool:
    """Whether ``dotted`` is a module, or a name reached from the longest module it starts with."""
    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def _mentions() -> dict[str, set[str]]:
    texts = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    texts += sorted((ROOT / "examples").glob("*.py"))
    found: dict[str, set[str]] = {}
    for path in texts:
        for name in re.findall(r"(?<![\w./-])linmpc(?:\.[A-Za-z_]\w*)+", path.read_text()):
            found.setdefault(name.rstrip("."), set()).add(path.relative_to(ROOT).as_posix())
    return found


def test_every_dotted_name_the_docs_mention_exists():
    mentions = _mentions()
    assert len(mentions) > 50  # the check sees the docs
    broken = {name: sorted(where) for name, where in mentions.items() if not _resolves(name)}
    assert broken == {}


def test_the_check_sees_a_name_that_moved():
    assert _resolves("linmpc.control.tracker.LTVTracker")
    assert not _resolves("linmpc.tracker.LTVTracker")  # where it was before the rooms
