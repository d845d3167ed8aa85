"""linmpc: energy-efficient path tracking for differential-drive robots.

A linear time-varying MPC tracks a time-parameterised reference. At every step the robot model
(the unicycle by default) is linearised into a sparse QP with a fixed sparsity pattern, obstacles
become half-planes tangent to them, and any QP solver can be chosen by name.

``import linmpc`` loads nothing but the exceptions: every name below, the tracker itself
included, is imported from its module when first used, so that a command line reads its
arguments, and a control loop starts, without paying for what it does not use.

The common path needs this one import::

    import linmpc

    run = linmpc.simulate(linmpc.plan(linmpc.load_scenario("paper")))
    print(run.summary())
    run.to_json("result.json")

``load_scenario``, ``plan``, ``make_tracker`` (a tracker with other settings, for
``simulate(planned, tracker)``) and ``simulate`` are :func:`linmpc.scenarios.files.load_scenario`,
:func:`linmpc.scenarios.planning.plan`, :func:`linmpc.scenarios.factory.make_tracker` and
:func:`linmpc.sim.run.simulate`, loaded when first used.
"""

from typing import TYPE_CHECKING, Any

from linmpc.errors import (
    ConfigError,
    LinmpcError,
    MissingDependency,
    PlanningError,
    ScenarioError,
    ScenarioWarning,
    SolverNotFound,
)

if TYPE_CHECKING:  # what type checkers and editors see; at run time, __getattr__ below
    from linmpc.control.config import MPCConfig
    from linmpc.control.controller import StepRecord
    from linmpc.control.tracker import LTVTracker
    from linmpc.models import (
        DiffDrive,
        Model,
        Unicycle,
        body_velocity,
        euler_step,
        exact_step,
        make_model,
        wheel_speeds,
        wrap_angle,
    )
    from linmpc.obstacles import Box, Circle, LaserScan, ObstacleSet, Points, Polygon
    from linmpc.reference.timed import Reference
    from linmpc.scenarios import generate
    from linmpc.scenarios.factory import make_tracker
    from linmpc.scenarios.files import load_scenario
    from linmpc.scenarios.planning import plan, plan_path
    from linmpc.sim.log import from_log
    from linmpc.sim.recorder import Recorder
    from linmpc.sim.run import simulate
    from linmpc.solvers import available_solvers, register

__version__ = "0.1.0"

_LAZY = {
    "MPCConfig": "linmpc.control.config",
    "StepRecord": "linmpc.control.controller",
    **dict.fromkeys(
        (
            "DiffDrive",
            "Model",
            "Unicycle",
            "body_velocity",
            "euler_step",
            "exact_step",
            "make_model",
            "wheel_speeds",
            "wrap_angle",
        ),
        "linmpc.models",
    ),
    **dict.fromkeys(
        ("Box", "Circle", "LaserScan", "ObstacleSet", "Points", "Polygon"), "linmpc.obstacles"
    ),
    "Reference": "linmpc.reference.timed",
    "available_solvers": "linmpc.solvers",
    "register": "linmpc.solvers",
    "LTVTracker": "linmpc.control.tracker",
    # The front door.
    "load_scenario": "linmpc.scenarios.files",
    "plan": "linmpc.scenarios.planning",
    "plan_path": "linmpc.scenarios.planning",
    "make_tracker": "linmpc.scenarios.factory",
    "simulate": "linmpc.sim.run",
    "from_log": "linmpc.sim.log",
    "Recorder": "linmpc.sim.recorder",
}
"""Each public name and the module that defines it, imported on first use."""
_MODULES = {"generate": "linmpc.scenarios.generate"}
"""Modules by a short public name: ``linmpc.generate.random_crowd(rng)``."""


def __getattr__(name: str) -> Any:
    """A public name (:data:`_LAZY`), or a submodule (``linmpc.scenarios.files``, ...), imported on
    first use so that ``import linmpc`` stays light."""
    import importlib

    if name in _LAZY or name in _MODULES:
        value = (
            importlib.import_module(_MODULES[name])
            if name in _MODULES
            else getattr(importlib.import_module(_LAZY[name]), name)
        )
        globals()[name] = value  # the next use is a plain attribute
        return value
    if not name.startswith("_"):  # a submodule, as ``import linmpc.scenarios.files`` would give it
        try:
            return importlib.import_module(f"linmpc.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"linmpc.{name}":
                raise  # the submodule is there, something it needs is not
    raise AttributeError(f"module 'linmpc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY, *_MODULES])


__all__ = [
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
]
