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
``simulate(planned, tracker)``) and ``simulate`` are :func:`linmpc.scenario.load_scenario`,
:func:`linmpc.pipeline.plan`, :func:`linmpc.factory.make_tracker` and
:func:`linmpc.runs.simulate`, loaded when first used.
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
    from linmpc.config import MPCConfig
    from linmpc.controller import StepRecord
    from linmpc.factory import make_tracker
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
    from linmpc.obstacles import Box, Circle, ObstacleSet, Polygon
    from linmpc.pipeline import plan, plan_path
    from linmpc.reference import Reference
    from linmpc.runs import simulate
    from linmpc.scenario import load_scenario
    from linmpc.sim import from_log
    from linmpc.solvers import available_solvers, register
    from linmpc.tracker import LTVTracker

__version__ = "0.1.0"

_LAZY = {
    "MPCConfig": "linmpc.config",
    "StepRecord": "linmpc.controller",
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
    **dict.fromkeys(("Box", "Circle", "ObstacleSet", "Polygon"), "linmpc.obstacles"),
    "Reference": "linmpc.reference",
    "available_solvers": "linmpc.solvers",
    "register": "linmpc.solvers",
    "LTVTracker": "linmpc.tracker",
    # The front door.
    "load_scenario": "linmpc.scenario",
    "plan": "linmpc.pipeline",
    "plan_path": "linmpc.pipeline",
    "make_tracker": "linmpc.factory",
    "simulate": "linmpc.runs",
    "from_log": "linmpc.sim",
}
"""Each public name and the module that defines it, imported on first use."""


def __getattr__(name: str) -> Any:
    """A public name (:data:`_LAZY`), or a submodule (``linmpc.scenario``, ...), imported on
    first use so that ``import linmpc`` stays light."""
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # the next use is a plain attribute
        return value
    if not name.startswith("_"):  # a submodule, as ``import linmpc.scenario`` would give it
        try:
            return importlib.import_module(f"linmpc.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"linmpc.{name}":
                raise  # the submodule is there, something it needs is not
    raise AttributeError(f"module 'linmpc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])


__all__ = [
    "Box",
    "Circle",
    "ConfigError",
    "DiffDrive",
    "LTVTracker",
    "LinmpcError",
    "MPCConfig",
    "MissingDependency",
    "Model",
    "ObstacleSet",
    "PlanningError",
    "Polygon",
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
