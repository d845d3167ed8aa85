"""Robot models (see :doc:`/concepts/models`): a registry of the shipped ones by name.

A new model is a :class:`Model` subclass in its own module and one line in :data:`MODELS`.
"""

from __future__ import annotations

from typing import Any

from linmpc import defaults
from linmpc.errors import ConfigError
from linmpc.models.base import Model, wrap_angle
from linmpc.models.diffdrive import DiffDrive, body_velocity, wheel_speeds
from linmpc.models.unicycle import Unicycle, euler_step, exact_step

MODELS: dict[str, type[Model]] = {
    Unicycle.name: Unicycle,
    DiffDrive.name: DiffDrive,
}
"""Models by the name a scenario's ``[robot] model`` gives."""


def make_model(name: str = defaults.MODEL, **parameters: Any) -> Model:
    """The model called ``name`` with ``parameters`` (its dataclass fields).

    Parameters
    ----------
    name : str
        A key of :data:`MODELS`.
    **parameters
        The model's parameters, e.g. ``wheel_base=0.8``.

    Raises
    ------
    ConfigError
        An unknown name or parameter, or a bad value.
    """
    if not isinstance(name, str) or name not in MODELS:
        raise ConfigError(f"robot.model {name!r} is unknown; allowed: {', '.join(sorted(MODELS))}")
    cls = MODELS[name]
    unknown = sorted(set(parameters) - set(cls.parameters()))
    if unknown:
        raise ConfigError(
            f"model {name!r} has no parameter {', '.join(unknown)}; "
            f"allowed: {', '.join(cls.parameters()) or 'none'}"
        )
    return cls(**parameters)


__all__ = [
    "MODELS",
    "DiffDrive",
    "Model",
    "Unicycle",
    "body_velocity",
    "euler_step",
    "exact_step",
    "make_model",
    "wheel_speeds",
    "wrap_angle",
]
