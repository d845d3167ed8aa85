"""The settings of a scenario file's tables, each typed once (see :doc:`/scenario-format`): the
``[mpc]`` table (:class:`MPCSettings`: the tracker's :class:`~linmpc.control.config.MPCConfig`
fields and the reference's :class:`ReferenceSettings`), the planner's
(:class:`PlannerSettings`, ``[planner]``) and the Navigator's (:class:`NavigationSettings`,
``[navigation]``). Each dataclass checks its own values, and the scenario reader only adds the
file and the table to its message."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from linmpc import defaults
from linmpc.control.config import MPCConfig, check_number, with_overrides
from linmpc.errors import ConfigError

REPLAN = ("off", "blocked", "always")


PATH_METHODS = ("shortcut", "theta", "grid")


@dataclass(frozen=True)
class PlannerSettings:
    """How the reference path is made (the ``[planner]`` table, see :doc:`/scenario-format`).

    Parameters
    ----------
    path : {"shortcut", "theta", "grid"}
        "shortcut" (default): 8-connected A* then line-of-sight string pulling, staircases
        straightened (:func:`planners.straighten_stairs`); "theta": Lazy Theta*, any-angle;
        "grid": the raw 8-connected A* path.
    costmap_weight : float
        Extra A* cost factor next to obstacles (0 = none); see :func:`planners.inflation_costs`.
        Ignored by "theta".
    costmap_decay : float
        Its decay rate with distance, 1/m.
    """

    path: str = "shortcut"
    costmap_weight: float = 0.0
    costmap_decay: float = defaults.COSTMAP_DECAY

    def __post_init__(self) -> None:
        if self.path not in PATH_METHODS:
            raise ConfigError(f"path must be one of {', '.join(PATH_METHODS)}, got {self.path!r}")
        check_number("costmap_weight", self.costmap_weight, strict=False)
        check_number("costmap_decay", self.costmap_decay, strict=True)


@dataclass(frozen=True)
class NavigationSettings:
    """How a :class:`~linmpc.sim.navigator.Navigator` senses and replans (the ``[navigation]``
    table, see :doc:`/scenario-format`). Units: metres, seconds.

    Parameters
    ----------
    replan : {"off", "blocked", "always"}
        "off": plan once (a scenario without the table). "blocked": plan again when an observed
        obstacle the plan did not know crosses the rest of the path, or when progress along the
        path stalls for ``stall_time``. "always": also whenever the static obstacles seen change
        (a new one, or one seen to be gone).
    sensor_range : float
        Metres: an obstacle, known or not, reaches the controller only within this clearance of
        the robot; ``inf`` sees everything, as before.
    stall_time : float
        Seconds without progress along the path (while the reference moves on) that count as
        blocked.
    replan_interval : float
        Seconds: the least time between two replans.
    beside : bool
        Plan beside the control loop, as nav2's planner and controller servers do: the
        controller keeps tracking the old path (a new obstacle is a cut already) while the new
        one is planned from where the robot will be ``replan_delay`` later, and switches when it
        is ready. False plans inside the control step, which waits for it.
    replan_delay : float
        Seconds a replan beside the loop is taken to need: it starts from the pose the
        controller's plan predicts that much later. In a simulation it is also when the new path
        is adopted, however long the replan took on the machine, so that runs stay
        deterministic; in a real loop the path is adopted at the first step after it is ready.
    """

    replan: str = defaults.REPLAN
    sensor_range: float = math.inf
    stall_time: float = defaults.STALL_TIME
    replan_interval: float = defaults.REPLAN_INTERVAL
    beside: bool = False
    replan_delay: float = defaults.REPLAN_DELAY

    def __post_init__(self) -> None:
        if self.replan not in REPLAN:
            raise ConfigError(f"replan must be one of {REPLAN}, got {self.replan!r}")
        r = self.sensor_range
        if isinstance(r, bool) or not isinstance(r, int | float) or math.isnan(r):
            raise ConfigError(f"sensor_range must be finite metres or inf, got {r!r}")
        if r <= 0:
            raise ConfigError(f"sensor_range must be > 0 metres (inf: all seen), got {r!r}")
        check_number("stall_time", self.stall_time, strict=True)
        check_number("replan_interval", self.replan_interval, strict=True)
        check_number("replan_delay", self.replan_delay, strict=False)
        if not isinstance(self.beside, bool):
            raise ConfigError(f"beside must be true or false, got {self.beside!r}")


REFERENCE_PREFIX = "reference_"
"""The prefix of the ReferenceSettings fields among the ``[mpc]`` keys."""


@dataclass(frozen=True)
class ReferenceSettings:
    """How a planned path becomes a reference (see :meth:`linmpc.Reference.from_path`).

    In a scenario's ``[mpc]`` table each field is a key with the prefix ``reference_``, e.g.
    ``reference_speed``. Units: metres, seconds, radians.

    Parameters
    ----------
    speed : float
        Cruise speed in m/s (capped at 0.9 v_max when a scenario is planned).
    turn_rate : float
        Largest turn rate of the reference, rad/s (capped at 0.8 w_max).
    accel : float
        Acceleration and braking, m/s^2.
    max_corner_deviation : float
        Largest distance between a rounded corner and the path's vertex, metres.
    """

    speed: float = defaults.REFERENCE_SPEED
    turn_rate: float = defaults.REFERENCE_TURN_RATE
    accel: float = defaults.REFERENCE_ACCEL
    max_corner_deviation: float = defaults.MAX_CORNER_DEVIATION

    def __post_init__(self) -> None:
        for f in fields(self):
            check_number(REFERENCE_PREFIX + f.name, getattr(self, f.name), strict=True)


FROM_OTHER_TABLES = (
    *("v_max", "w_max", "robot_radius", "arena", "model", "goal_tolerance", "input_delay"),
    "footprint",
)
"""MPCConfig fields a scenario sets from ``[robot]``, ``[arena]`` and ``[goal]``, not from
``[mpc]``."""


def mpc_table_kinds() -> dict[str, tuple[type, int]]:
    """The ``[mpc]`` keys, each with its TOML kind and, for a list, its length: the
    MPCConfig fields and the ReferenceSettings fields (prefixed ``reference_``), read off the
    dataclasses, so a new field is a new key with no second list."""
    kinds: dict[str, tuple[type, int]] = {}
    named = [(f.name, f) for f in fields(MPCConfig) if f.name not in FROM_OTHER_TABLES]
    named += [(REFERENCE_PREFIX + f.name, f) for f in fields(ReferenceSettings)]
    for name, f in named:
        t = str(f.type)
        if t.startswith("tuple["):
            kinds[name] = (list, t.count(",") + 1)
        elif t.startswith("Mapping"):
            kinds[name] = (dict, 0)
        else:
            base = t.split("|")[0].strip()
            kinds[name] = ({"int": int, "float": float, "bool": bool, "str": str}[base], 0)
    return kinds


@dataclass(frozen=True)
class MPCSettings:
    """The ``[mpc]`` table, typed: the :class:`MPCConfig` fields it sets and the reference
    settings (its ``reference_*`` keys). A scenario's robot and arena give the other fields
    (:meth:`config`).

    Parameters
    ----------
    options : mapping
        MPCConfig fields and their values (those the table sets).
    reference : ReferenceSettings
        How the planned path becomes a reference.

    Raises
    ------
    ConfigError
        An unknown field or a value MPCConfig refuses.
    """

    options: Mapping[str, Any] = field(default_factory=dict)
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)

    def __post_init__(self) -> None:
        self.config()  # MPCConfig's own checks, once, when the table is read

    @classmethod
    def from_table(cls, table: Mapping[str, Any]) -> MPCSettings:
        """The settings of an ``[mpc]`` table's keys and values.

        Parameters
        ----------
        table : mapping
            ``[mpc]`` keys (MPCConfig fields and ``reference_*``) and their values.
        """
        return cls().merged(table)

    def merged(self, table: Mapping[str, Any]) -> MPCSettings:
        """These settings with the ``[mpc]`` keys of ``table`` changed.

        Parameters
        ----------
        table : mapping
            ``[mpc]`` keys and their new values.
        """
        own = {k: v for k, v in table.items() if not k.startswith(REFERENCE_PREFIX)}
        ref = {
            k[len(REFERENCE_PREFIX) :]: v
            for k, v in table.items()
            if k.startswith(REFERENCE_PREFIX)
        }
        try:
            reference = replace(self.reference, **ref)
        except TypeError as exc:
            raise ConfigError(f"unknown reference setting: {exc}") from None
        return MPCSettings({**self.options, **own}, reference)

    @property
    def dt(self) -> float:
        """The control step in seconds (the default step when the table gives none)."""
        return self.config().step

    @property
    def solver(self) -> str:
        """The QP solver named."""
        return self.config().solver

    def config(self, **others: Any) -> MPCConfig:
        """The :class:`MPCConfig` of these settings and ``others`` (fields the table does not
        set: the robot's limits, its model, the arena).

        Parameters
        ----------
        **others
            Further MPCConfig fields, or fields of the table to change.
        """
        return with_overrides(None, {**self.options, **others}, "MPCConfig")
