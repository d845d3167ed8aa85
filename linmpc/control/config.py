"""The tracker's settings (:class:`MPCConfig`): every field of a scenario's ``[mpc]`` table but
the reference's, with the robot's limits, its model and the arena, each checked when set (see
:doc:`/scenario-format`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from linmpc import defaults
from linmpc.control.footprint import circumscribed_radius, footprint_of
from linmpc.errors import ConfigError
from linmpc.models import Model, Unicycle
from linmpc.models.weights import CostWeights, ProgressWeights, QPWeights

LINEARIZE = ("previous", "reference")
FORMULATIONS = ("sparse", "condensed")
REFERENCES = ("time", "progress")


def check_number(name: str, v: object, *, strict: bool) -> None:
    """Refuse a ``v`` that is not a finite number > 0 (``strict``) or >= 0.

    Parameters
    ----------
    name : str
        The setting's name, for the message.
    v : object
        Its value.
    strict : bool
        Whether 0 is refused too.

    Raises
    ------
    ConfigError
        ``v`` is not such a number.
    """
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{name} must be a finite number, got {v!r}")
    if v < 0 or (strict and v == 0):
        raise ConfigError(f"{name} must be {'>' if strict else '>='} 0, got {v!r}")


@dataclass(frozen=True)
class MPCConfig:
    """Settings of :class:`LTVTracker`. Units: metres, seconds, radians.

    Parameters
    ----------
    horizon : int
        N, prediction steps.
    dt : float or None
        Step in seconds. None (the default) takes the reference's, which is where the step is
        held; a value given must equal it.
    v_max, w_max : float
        Input limits ``|v| <= v_max`` (m/s), ``|w| <= w_max`` (rad/s).
    robot_radius : float
        Robot disc radius in metres.
    arena : (xmin, ymin, xmax, ymax) or None
        Box the robot's disc must stay in, metres; None for no box.
    state_weights : (3,)
        Q on (x, y, theta) errors.
    terminal_factor : float
        Terminal weight P = terminal_factor * Q.
    input_weights : (2,)
        R on (v - v_ref, w - w_ref).
    rate_weights : (2,)
        S on input changes between stages.
    energy_weight : float
        Weight on v^2, the paper's kinetic energy, per (m/s)^2.
    reference : {"time", "progress"}
        "time" tracks the reference by the clock (the paper's way); "progress" makes the
        progress along the path part of the prediction, so the reference waits for the robot
        and the energy weight trades v^2 against progress (see :doc:`/concepts/progress`).
    contour_weight, lag_weight : float
        With ``reference = "progress"``: the weights on the error sideways of the path and
        along it, per m^2, in place of Q on x and y (Q on the heading stays, R on v goes).
    progress_weight : float
        With ``reference = "progress"``: the weight on the path speed's shortfall from its
        target, per (m/s)^2. On a straight path the robot settles at ``target *
        progress_weight / (progress_weight + energy_weight)``
        (:func:`linmpc.reference.progress.steady_speed`).
    cruise_speed : float or None
        With ``reference = "progress"``: the speed in m/s to cruise at, whatever the energy
        weight (the target is raised to make up for it). None: the target is the reference's
        own cruise speed, and the energy weight slows the robot below it.
    arrival_time : float or None
        With ``reference = "progress"``: seconds on the reference's clock by which to arrive;
        the cruise speed is the rest of the path over the time left, at every step (at most
        ``v_max``). Give it or ``cruise_speed``, not both.
    obstacle_slots : int
        Obstacle rows per stage (the nearest obstacles fill them).
    obstacle_margin : float
        Extra clearance in metres in the cuts.
    prediction_growth : float
        m/s: a moving obstacle's predicted disc grows by this much per second of lead time
        (the uncertainty of a constant-velocity prediction; see :doc:`/concepts/people`).
    prediction_growth_max : float
        Metres: the most it grows by.
    slack_l1, slack_l2 : float
        Exact (L1, per m) and quadratic (per m^2) penalty on the obstacle and arena slacks. The
        default is quadratic only: an L1 term makes the QP ill-conditioned for OSQP (see
        :doc:`/concepts/qp`).
    first_stage_weight : float
        Factor on the slack penalties at stage 1, halving at each later stage down to 1: the
        near stages decide the input applied now, so their cuts are kept nearly hard.
    turn_cuts : bool
        For the cuts of :func:`linmpc.constraints.cuts.stage_cuts` (the moving discs' rows, and the
        figures): turn a disc's cut towards a passing side; False gives the plain radial cut. Static
        obstacles get the lines of their regions instead (:doc:`/concepts/regions`).
    linearize : {"previous", "reference"}
        Nominal trajectory: the shifted previous plan (its last stage reseeded from the
        reference), or the reference itself.
    jacobian_min_speed : float
        Floor on ``|v|`` in m/s inside the Jacobians, never above the reference's own speed.
    max_fallbacks : int
        Failed solves in a row served from the shifted previous plan before braking.
    goal_reapproach : float
        Metres. A robot that has settled farther than this from the reference's end gets a
        fresh approach reference from where it stands (``inf`` turns this off); see
        :class:`linmpc.control.receding.RecedingHorizon`.
    goal_tolerance : float
        Metres: how near the reference's end the robot must be to have reached it
        (:meth:`~linmpc.control.receding.RecedingHorizon.reached`); a scenario's ``[goal]
        tolerance``.
    time_limit : float or None
        Per-step budget for the solver in seconds. A solve that runs past it counts as failed
        (the fallback serves the step). It is passed to a solver that can stop itself at it
        (OSQP) and refused, with a :class:`~linmpc.errors.ConfigError`, for one that cannot.
    input_delay : float
        Seconds between the state a command is computed from and the moment the drive applies
        it (0: at once; at most :data:`linmpc.defaults.MAX_INPUT_DELAY`). The tracker predicts
        the state at that moment from the commands already sent, and plans from there
        (:mod:`linmpc.control.delay`). A scenario's ``[robot] input_delay``.
    footprint : mapping, sequence of (x, y), or None
        The robot's outline in its own frame (:func:`linmpc.control.footprint.footprint_of`:
        ``{"length": ..., "width": ...}`` or convex vertices), kept as its vertices; with it,
        ``robot_radius`` is the footprint's circumscribed disc about the reference point (the
        tracker holds the robot to that disc). A scenario's ``[robot] footprint``.
    formulation : {"sparse", "condensed"}
        "sparse" keeps the states as variables (banded, for sparse solvers); "condensed"
        eliminates them and gives a dense QP in the inputs (for dense active-set solvers).
    solver : str
        QP solver name, see :func:`linmpc.available_solvers`.
    solver_options : mapping
        Settings passed to the solver backend.
    model : Model
        The robot model (see :doc:`/concepts/models`); the paper's unicycle by default.
    """

    horizon: int = defaults.HORIZON
    dt: float | None = None
    v_max: float = defaults.V_MAX
    w_max: float = defaults.W_MAX
    robot_radius: float = defaults.ROBOT_RADIUS
    arena: tuple[float, float, float, float] | None = None
    state_weights: tuple[float, float, float] = defaults.STATE_WEIGHTS
    terminal_factor: float = defaults.TERMINAL_FACTOR
    input_weights: tuple[float, float] = defaults.INPUT_WEIGHTS
    rate_weights: tuple[float, float] = defaults.RATE_WEIGHTS
    energy_weight: float = defaults.ENERGY_WEIGHT
    reference: str = defaults.REFERENCE
    contour_weight: float = defaults.CONTOUR_WEIGHT
    lag_weight: float = defaults.LAG_WEIGHT
    progress_weight: float = defaults.PROGRESS_WEIGHT
    cruise_speed: float | None = None
    arrival_time: float | None = None
    obstacle_slots: int = defaults.OBSTACLE_SLOTS
    obstacle_margin: float = defaults.OBSTACLE_MARGIN
    prediction_growth: float = defaults.PREDICTION_GROWTH
    prediction_growth_max: float = defaults.PREDICTION_GROWTH_MAX
    slack_l1: float = defaults.SLACK_L1
    slack_l2: float = defaults.SLACK_L2
    first_stage_weight: float = defaults.FIRST_STAGE_WEIGHT
    turn_cuts: bool = True
    linearize: str = defaults.LINEARIZE
    jacobian_min_speed: float = defaults.JACOBIAN_MIN_SPEED
    max_fallbacks: int = defaults.MAX_FALLBACKS
    goal_reapproach: float = defaults.GOAL_REAPPROACH
    goal_tolerance: float = defaults.GOAL_TOLERANCE
    time_limit: float | None = None
    input_delay: float = 0.0
    footprint: Any = None
    formulation: str = "sparse"
    solver: str = defaults.SOLVER
    solver_options: Mapping[str, Any] = field(default_factory=dict)
    model: Model = field(default_factory=Unicycle)

    def __new__(cls, *args: Any, **kwargs: Any) -> MPCConfig:
        # A misspelt field would be the generated __init__'s TypeError, with no nearest name.
        check_field_names(kwargs, "MPCConfig")
        return super().__new__(cls)

    def __post_init__(self) -> None:
        if self.footprint is not None:
            outline = footprint_of(self.footprint)
            object.__setattr__(self, "footprint", outline)
            object.__setattr__(self, "robot_radius", circumscribed_radius(outline))
        self._check_sizes()
        self._check_numbers()
        self._check_times()
        self._check_reference()
        self._check_choices()

    def _check_sizes(self) -> None:
        for name in ("horizon", "obstacle_slots", "max_fallbacks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise ConfigError(f"{name} must be an integer, got {v!r}")
        if self.horizon < 1:
            raise ConfigError(f"horizon must be >= 1, got {self.horizon}")
        if self.horizon > defaults.MAX_HORIZON:
            raise ConfigError(
                f"horizon must be <= {defaults.MAX_HORIZON} (the QP grows with it), "
                f"got {self.horizon}"
            )
        if self.obstacle_slots < 0 or self.max_fallbacks < 0:
            raise ConfigError("obstacle_slots and max_fallbacks must be >= 0")
        if self.obstacle_slots > defaults.MAX_OBSTACLE_SLOTS:
            raise ConfigError(
                f"obstacle_slots must be <= {defaults.MAX_OBSTACLE_SLOTS} (each is a row of every "
                f"stage), got {self.obstacle_slots}"
            )

    def _check_numbers(self) -> None:
        if self.dt is not None:
            check_number("dt", self.dt, strict=True)
        positive = ("v_max", "w_max", "goal_tolerance")
        nonneg = (
            "robot_radius",
            "terminal_factor",
            "energy_weight",
            "obstacle_margin",
            "prediction_growth",
            "prediction_growth_max",
            "slack_l1",
            "slack_l2",
            "first_stage_weight",
            "jacobian_min_speed",
            "contour_weight",
            "lag_weight",
            "progress_weight",
        )
        for name in positive + nonneg:
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{name} must be a finite number, got {v!r}")
            if (name in positive and v <= 0) or v < 0:
                raise ConfigError(
                    f"{name} must be {'> 0' if name in positive else '>= 0'}, got {v!r}"
                )
        for name, size in (("state_weights", 3), ("input_weights", 2), ("rate_weights", 2)):
            w = np.asarray(getattr(self, name), dtype=float)
            if w.shape != (size,) or not np.isfinite(w).all() or (w < 0).any():
                raise ConfigError(f"{name} must be {size} finite numbers >= 0, got {w!r}")
        if min(self.input_weights) + min(self.rate_weights) <= 0 and self.energy_weight <= 0:
            raise ConfigError("input_weights must be > 0 to keep the QP strictly convex")

    def _check_times(self) -> None:
        g = self.goal_reapproach
        if isinstance(g, bool) or not isinstance(g, int | float) or not g >= 0:
            raise ConfigError(f"goal_reapproach must be metres >= 0 (inf: off), got {g!r}")
        if self.time_limit is not None and (
            isinstance(self.time_limit, bool)
            or not isinstance(self.time_limit, int | float)
            or not math.isfinite(self.time_limit)
            or self.time_limit <= 0
        ):
            raise ConfigError(f"time_limit must be None or seconds > 0, got {self.time_limit!r}")
        d = self.input_delay
        if (
            isinstance(d, bool)
            or not isinstance(d, int | float)
            or not 0 <= d <= defaults.MAX_INPUT_DELAY
        ):
            raise ConfigError(
                f"input_delay must be seconds from 0 to {defaults.MAX_INPUT_DELAY:g} "
                f"(linmpc.defaults.MAX_INPUT_DELAY), got {d!r}"
            )
        for name in ("cruise_speed", "arrival_time"):
            v = getattr(self, name)
            if v is not None and (
                isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
            ):
                raise ConfigError(f"{name} must be None or a finite number > 0, got {v!r}")
            if v is not None and v <= 0:
                raise ConfigError(f"{name} must be None or a finite number > 0, got {v!r}")

    def _check_reference(self) -> None:
        if self.reference not in REFERENCES:
            raise ConfigError(f"reference must be one of {REFERENCES}, got {self.reference!r}")
        if self.cruise_speed is not None and self.arrival_time is not None:
            raise ConfigError(
                f"cruise_speed ({self.cruise_speed!r}) and arrival_time ({self.arrival_time!r}) "
                "both given: give one, or neither"
            )
        asked = [n for n in ("cruise_speed", "arrival_time") if getattr(self, n) is not None]
        if asked and self.reference != "progress":
            raise ConfigError(
                f"{asked[0]} ({getattr(self, asked[0])!r}) needs reference = 'progress' (the "
                f"time reference's speed is reference_speed), got reference {self.reference!r}"
            )
        if self.reference == "progress" and self.progress_weight <= 0:
            raise ConfigError(
                f"progress_weight must be > 0 with reference 'progress', got "
                f"{self.progress_weight!r}"
            )

    def _check_choices(self) -> None:
        if not isinstance(self.turn_cuts, bool):
            raise ConfigError(f"turn_cuts must be True or False, got {self.turn_cuts!r}")
        if self.formulation not in FORMULATIONS:
            raise ConfigError(
                f"formulation must be one of {FORMULATIONS}, got {self.formulation!r}"
            )
        if self.linearize not in LINEARIZE:
            raise ConfigError(f"linearize must be one of {LINEARIZE}, got {self.linearize!r}")
        if not isinstance(self.model, Model):
            raise ConfigError(f"model must be a linmpc.models.Model, got {self.model!r}")
        if self.arena is not None:
            a = np.asarray(self.arena, dtype=float)
            if a.shape != (4,) or not np.isfinite(a).all() or a[2] <= a[0] or a[3] <= a[1]:
                raise ConfigError(f"arena must be (xmin, ymin, xmax, ymax), got {self.arena!r}")

    @property
    def step(self) -> float:
        """The step in seconds: ``dt``, or the default step when the reference is not known yet.
        A controller's ``config`` always has its reference's."""
        return defaults.DT if self.dt is None else float(self.dt)

    @property
    def reach(self) -> float:
        """Metres: how far the robot can go over the horizon (plus the margin). Obstacles
        farther than this from every nominal stage get no cut."""
        return self.v_max * self.step * self.horizon + self.obstacle_margin

    @property
    def progress(self) -> bool:
        """Whether the reference waits for the robot (``reference = "progress"``)."""
        return self.reference == "progress"

    @property
    def cost_weights(self) -> CostWeights:
        """The weights of the tracking cost these settings give. With the progress reference
        the errors of x and y and of v are not weighed: the contouring and lag errors and the
        path speed's shortfall take their place (:attr:`progress_weights`)."""
        state, inputs = self.state_weights, self.input_weights
        if self.progress:
            state, inputs = (0.0, 0.0, state[2]), (0.0, inputs[1])
        return CostWeights(
            state_weights=state,
            terminal_factor=self.terminal_factor,
            input_weights=inputs,
            rate_weights=self.rate_weights,
            energy_weight=self.energy_weight,
            slack_l1=self.slack_l1,
            slack_l2=self.slack_l2,
            first_stage_weight=self.first_stage_weight,
            dt=self.step,
        )

    @property
    def progress_weights(self) -> ProgressWeights | None:
        """The weights of the progress reference's terms; None with ``reference = "time"``."""
        if not self.progress:
            return None
        return ProgressWeights(
            self.contour_weight, self.lag_weight, self.progress_weight, self.terminal_factor
        )

    def weights(self) -> QPWeights:
        """The QP cost weights these settings give, per component of the model."""
        return self.model.weights(self.cost_weights)


def with_overrides(config: MPCConfig | None, overrides: Mapping[str, Any], who: str) -> MPCConfig:
    """``config`` (the defaults when None) with ``overrides``, its fields by name; an unknown
    name is a :class:`~linmpc.errors.ConfigError` with the nearest field's name.

    Parameters
    ----------
    config : MPCConfig or None
        The settings to start from.
    overrides : mapping
        MPCConfig fields and their new values.
    who : str
        What is being built ("tracker", "NMPC"), for the message.
    """
    check_field_names(overrides, who)
    return replace(config or MPCConfig(), **overrides)


def check_field_names(given: Mapping[str, Any], who: str) -> None:
    """Refuse a name in ``given`` that is no MPCConfig field, naming the nearest one.

    Parameters
    ----------
    given : mapping
        Settings by name.
    who : str
        What is being built ("tracker", "NMPC", "MPCConfig"), for the message.

    Raises
    ------
    ConfigError
        An unknown name, with a did-you-mean where one is close.
    """
    names = [f.name for f in fields(MPCConfig)]
    unknown = sorted(set(given) - set(names))
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0], names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"unknown {who} option {unknown[0]!r}{hint} (the options are MPCConfig's fields: "
            f"{', '.join(names)})"
        )
