"""The project's exceptions. Every error linmpc raises on purpose derives from LinmpcError."""

from __future__ import annotations


class LinmpcError(Exception):
    """Base class of every error raised on purpose by linmpc."""


class ConfigError(LinmpcError, ValueError):
    """A controller, reference or obstacle parameter is out of range or of the wrong type."""


class ScenarioError(LinmpcError, ValueError):
    """A scenario file is unreadable, or one of its fields is invalid. The message names both."""


class PlanningError(LinmpcError):
    """The planner cannot join the start and the goal (blocked, outside the grid or unreachable)."""


class SolverNotFound(LinmpcError, LookupError):
    """A QP solver name is unknown or not installed. The message lists the available ones."""


class MissingDependency(LinmpcError, ImportError):
    """An optional extra is needed for this feature. The message names the extra to install."""


def install_line(packages: str, extra: str) -> str:
    """The commands that install an optional extra, as a message gives them: the packages from
    the index, or the extra from a linmpc checkout or wheel (linmpc itself is on no index).

    Parameters
    ----------
    packages : str
        The PyPI packages, space-separated.
    extra : str
        linmpc's extra that holds them.
    """
    return f"pip install {packages} (or, from a linmpc checkout, pip install '.[{extra}]')"


class ScenarioWarning(UserWarning):
    """A scenario is valid but likely not what its author meant (say, a map without a robot)."""
