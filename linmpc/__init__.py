"""linmpc: energy-efficient path tracking for differential-drive robots.

A linear time-varying MPC tracks a time-parameterised reference. At every step the robot model
(the unicycle by default) is linearised into a sparse QP with a fixed sparsity pattern, obstacles
become half-planes tangent to them, and any QP solver can be chosen by name.

``import linmpc`` loads only numpy, scipy and the default solver (OSQP); the simulation, the
scenario files, the plots and the nonlinear reference live in modules imported on demand.
"""

from linmpc.config import MPCConfig
from linmpc.controller import StepRecord
from linmpc.errors import (
    ConfigError,
    LinmpcError,
    MissingDependency,
    PlanningError,
    ScenarioError,
    SolverNotFound,
)
from linmpc.models import DiffDrive, Model, Unicycle, euler_step, exact_step, make_model, wrap_angle
from linmpc.obstacles import Box, Circle, ObstacleSet
from linmpc.reference import Reference
from linmpc.solvers import available_solvers, register
from linmpc.tracker import LTVTracker

__version__ = "0.1.0"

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
    "Reference",
    "ScenarioError",
    "SolverNotFound",
    "StepRecord",
    "Unicycle",
    "__version__",
    "available_solvers",
    "euler_step",
    "exact_step",
    "make_model",
    "register",
    "wrap_angle",
]
