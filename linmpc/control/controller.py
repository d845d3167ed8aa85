"""The controller seam: what the closed loop, the Navigator and the runs read of a controller
(:class:`Controller`), and what every receding-horizon controller here shares
(:class:`RecedingHorizon`): the step record, the plan it keeps, the fallback when a solve fails,
and the guarantees on the input it returns. :class:`Wrapper` passes a controller through, for
code that watches or limits one (a recorder, a deadline)."""

from __future__ import annotations

import logging
import math
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.constraints.regions import Corridor, Layers
from linmpc.control.config import MPCConfig
from linmpc.errors import ConfigError
from linmpc.models import Model, wrap_angle
from linmpc.obstacles import Obstacle, ObstacleSet
from linmpc.obstacles.set import Feed
from linmpc.reference.clock import LoopClock
from linmpc.reference.progress import END, Progress, Window, smoothed
from linmpc.reference.timed import Reference

Array = NDArray[np.float64]

log = logging.getLogger("linmpc")

FALLBACK_SHIFTED = "shifted"
FALLBACK_BRAKE = "brake"


@dataclass(frozen=True)
class StepRecord:
    """What happened at one controller step.

    Attributes
    ----------
    t : float
        Time of the step in seconds.
    status : str
        The solver's status: "solved", "inaccurate", "infeasible" or "failed".
    fallback : str or None
        None when the new plan was used, "shifted" when the previous plan was, "brake" when the
        controller stopped the robot.
    control : ndarray (nu,)
        The input returned, within the limits ((v, w) for the unicycle).
    states : ndarray (N + 1, nx)
        Predicted states of the plan in use.
    inputs : ndarray (N, nu)
        Predicted inputs of the plan in use.
    fill_time_s : float
        Seconds spent preparing the problem (linearising, filling values).
    solve_time_s : float
        The solver's own time in seconds.
    step_time_s : float
        Wall time of the whole step in seconds.
    iterations : int or None
        Solver iterations, if reported.
    max_slack : float
        Largest obstacle slack in the plan, metres (0 when every cut holds).
    error : str or None
        Why the solver failed, when it raised or returned something unusable (the exception's
        type and message); None otherwise. A "failed" status with no error is the solver's
        own verdict (out of iterations, out of time).
    warm_started : bool
        Whether the solver started from the previous step's solution (and duals). A step follows the
        previous one when its ``t`` is the previous ``t`` plus ``dt`` to within ``dt / 2``, so a
        loop that passes a jittery wall clock keeps its warm start (and the time reference is read
        on :class:`linmpc.reference.clock.LoopClock`, without the jitter); after a reset, a failure,
        a missed period or a clock that went back it is False.
    """

    t: float
    status: str
    fallback: str | None
    control: Array
    states: Array
    inputs: Array
    fill_time_s: float
    solve_time_s: float
    step_time_s: float
    iterations: int | None
    max_slack: float
    error: str | None = None
    warm_started: bool = False


@dataclass
class Attempt:
    """What one solve of a step gave (:meth:`RecedingHorizon._attempt`); the step makes the rest.

    Attributes
    ----------
    status : str
        The solver's status: "solved", "inaccurate", "infeasible" or "failed".
    plan : (ndarray (N + 1, nx), ndarray (N, nu)) or None
        The new plan's states and inputs; None when the solve gave nothing usable.
    ready : float
        ``time.perf_counter()`` when the problem was ready for the solver.
    solve_time_s : float
        The solver's own time in seconds.
    iterations : int or None
        Solver iterations, if reported.
    max_slack : float
        Largest obstacle slack in the plan, metres.
    error : str or None
        Why the solver failed, when it raised or returned something unusable.
    warm_started : bool
        Whether the solver started from the previous step's solution.
    """

    status: str
    plan: tuple[Array, Array] | None
    ready: float
    solve_time_s: float
    iterations: int | None
    max_slack: float = 0.0
    error: str | None = None
    warm_started: bool = False


@runtime_checkable
class Controller(Protocol):
    """What the closed loop (:func:`linmpc.sim.loop.closed_loop`), the
    :class:`~linmpc.sim.navigator.Navigator` and the runs read of a controller: the LTV tracker,
    the NMPC, a Navigator round either, or your own (a :class:`Wrapper` subclass passes
    everything through but what it changes).

    Attributes
    ----------
    kind : str
        "ltv", "nmpc", or a name of your own.
    solver_name : str
        The solver as named ("osqp", "qpsolvers:osqp", "ipopt", ...).
    config : MPCConfig
        The settings (the horizon among them).
    model : Model
        The robot model: the state it measures and the input it returns.
    termination : str or None
        None while it goes on; a reason ("unreachable", "stalled") ends the run.
    replans : int
        How often it planned again.
    references : sequence of (float, Reference)
        Each reference it tracked and the time it started.
    """

    @property
    def kind(self) -> str: ...

    @property
    def solver_name(self) -> str: ...

    @property
    def config(self) -> MPCConfig: ...

    @property
    def model(self) -> Model: ...

    @property
    def termination(self) -> str | None: ...

    @property
    def replans(self) -> int: ...

    @property
    def references(self) -> Sequence[tuple[float, Reference]]: ...

    def step(self, state: ArrayLike, t: float, obstacles: Any = ()) -> tuple[Array, StepRecord]:
        """The input for the measured ``state`` at time ``t`` and the step's record.

        Parameters
        ----------
        state : array (nx,)
            The measured state of the robot model ((x, y, theta) in metres and radians for
            the unicycle).
        t : float
            Time in seconds.
        obstacles : object
            The visible obstacles (an ObstacleSet, obstacle objects or arrays).
        """
        ...

    def follow(self, reference: Reference) -> None:
        """Track ``reference`` from now on, on its own clock.

        Parameters
        ----------
        reference : Reference
            The new reference.
        """
        ...


class Wrapper:
    """A controller that passes everything to ``inner``: subclass it and override what you
    watch or change (``step``, say), and the rest of the :class:`Controller` face stays
    ``inner``'s.

    Parameters
    ----------
    inner : Controller
        The controller wrapped.
    """

    def __init__(self, inner: Controller) -> None:
        self.inner = inner

    @property
    def kind(self) -> str:
        """The inner controller's kind."""
        return self.inner.kind

    @property
    def solver_name(self) -> str:
        """The inner controller's solver."""
        return self.inner.solver_name

    @property
    def config(self) -> MPCConfig:
        """The inner controller's settings."""
        return self.inner.config

    @property
    def model(self) -> Model:
        """The inner controller's model."""
        return self.inner.model

    @property
    def termination(self) -> str | None:
        """The inner controller's reason to stop, or None."""
        return self.inner.termination

    @property
    def replans(self) -> int:
        """The inner controller's replans."""
        return self.inner.replans

    @property
    def references(self) -> Sequence[tuple[float, Reference]]:
        """The inner controller's references."""
        return self.inner.references

    def step(self, state: ArrayLike, t: float, obstacles: Any = ()) -> tuple[Array, StepRecord]:
        """The inner controller's step.

        Parameters
        ----------
        state : array (nx,)
            The measured state.
        t : float
            Time in seconds.
        obstacles : object
            The visible obstacles.
        """
        return self.inner.step(state, t, obstacles)

    def follow(self, reference: Reference) -> None:
        """Hand ``reference`` to the inner controller.

        Parameters
        ----------
        reference : Reference
            The new reference.
        """
        self.inner.follow(reference)


class RecedingHorizon(ABC):
    """Base of the controllers: checks inputs, keeps the plan, falls back, clips the output.

    Parameters
    ----------
    reference : Reference
        What to track; its dt is the controller's step (a ``dt`` the configuration gives must
        equal it).
    config : MPCConfig
        The settings. Those the base uses: ``model`` (the state the controller measures and the
        input it returns, and their limits with ``v_max`` and ``w_max``), ``horizon``, ``dt``,
        ``max_fallbacks`` (failed solves in a row served from the shifted previous plan before
        braking) and ``goal_reapproach``: once the reference has been at rest at its last
        point for ``SETTLE_TIME`` seconds, a robot still farther than this (metres) from that
        point gets a fresh reference from where it stands: turn towards the point, drive,
        stop. A unicycle cannot be steered sideways by a controller linearised around
        standing still (Brockett's condition), so without this a robot pushed off its path near
        the end, by a surprise say, may stop short for good. ``inf`` turns it off.

    Attributes
    ----------
    clock : linmpc.reference.clock.LoopClock
        The clock the time reference is read on: each step's ``t`` without its jitter. Its
        ``gain = 1.0`` reads the reference at ``t`` itself.
    """

    def __init__(self, reference: Reference, config: MPCConfig) -> None:
        if config.dt is None and isinstance(reference, Reference):  # the reference holds it
            config = replace(config, dt=reference.dt)
        self._N, self._dt = config.horizon, float(config.dt or 0.0)
        self.reference = self._checked(reference)
        self.config = config
        self.model = config.model
        self._v_max, self._w_max = config.v_max, config.w_max
        self._max_fallbacks = config.max_fallbacks
        self._reapproach = float(config.goal_reapproach)
        self._feed = Feed()
        self._layers = Layers()  # the static obstacles apart, and the regions of the path
        self._detour: Corridor | None = None  # the corridor the last step's reference used
        # With the progress reference: the path in use by arc length, and this step's window.
        self._progress = Progress(self._N, self._dt, config.v_max, config.w_max)
        self.clock = LoopClock(self._dt)
        self._along: Window | None = None
        self._logged: set[str] = set()
        RecedingHorizon.reset(self)

    kind = "receding-horizon"
    termination: str | None = None
    """A controller alone never ends a run (a :class:`~linmpc.sim.navigator.Navigator` may)."""
    replans = 0

    @property
    def solver_name(self) -> str:
        """The solver as named in the settings."""
        return self.config.solver

    @property
    def references(self) -> Sequence[tuple[float, Reference]]:
        """The reference in use, from t = 0 (a Navigator lists each one it planned)."""
        return [(0.0, self.reference)]

    def reached(self, state: ArrayLike, tolerance: float | None = None) -> bool:
        """Whether the robot is within ``tolerance`` metres of the reference's last point.

        Parameters
        ----------
        state : array (nx,)
            The measured state; its first two entries are the position, metres.
        tolerance : float, optional
            Metres; by default the settings' ``goal_tolerance`` (a tracker made from a plan has
            the scenario's goal tolerance).
        """
        if tolerance is None:
            tolerance = self.config.goal_tolerance
        goal = self.reference.states[-1, :2]
        return bool(np.hypot(*(np.asarray(state, dtype=float)[:2] - goal)) <= tolerance)

    def at_rest(self, state: ArrayLike, control: ArrayLike) -> bool:
        """Whether the robot's speed, given its state and the input applied, is below
        :data:`linmpc.defaults.REST_SPEED` (m/s).

        Parameters
        ----------
        state : array (nx,)
            The measured state.
        control : array (nu,)
            The input last applied.
        """
        speed = self.model.velocities(np.asarray(state, dtype=float), np.asarray(control))[0]
        return bool(abs(speed) <= defaults.REST_SPEED)

    def reset(self) -> None:
        """Forget the previous plan, the warm start and the failure count."""
        self._plan: tuple[Array, Array] | None = None
        self._t_prev: float | None = None
        self._u_prev = np.zeros(self.model.nu)
        self._failures = 0
        self._approach: tuple[Reference, float] | None = None
        self._rest_since: float | None = None  # at the path's end and at rest since then
        self._progress.forget()
        self.clock.reset()

    def _begin(
        self, state: ArrayLike, t: float, obstacles: ObstacleSet | Iterable[Obstacle] | ArrayLike
    ) -> tuple[float, Array, float, ObstacleSet, Array, Array]:
        """Validate the step's inputs; the state's heading moved onto the reference's branch."""
        start = time.perf_counter()
        model = self.model
        try:
            s = np.array(state, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            s = np.zeros(0)
        if s.shape != (model.nx,) or not np.isfinite(s).all():
            raise ConfigError(
                f"state must be {model.nx} finite numbers ({', '.join(model.state_names)}) "
                f"for the {model.name} model, got {state!r}"
            )
        t = float(t)
        if not math.isfinite(t):
            raise ConfigError(f"t must be finite, got {t!r}")
        obs = self._feed(obstacles, t)
        ref, t0 = self._reference_at(s, t)
        self._in_use = ref  # the path the obstacle regions are built along
        if self.config.progress:
            window = self._along = self._progress_window(s, t, obs)
            ref_s, ref_u = model.lift(window.states(), window.inputs(self._dt), self._dt)
        else:
            # Read on the loop's clock: the caller's t without its jitter (linmpc.reference.clock).
            read = self.clock.read(t, self._follows(t))
            ref_s, ref_u = model.lift(*ref.window(read - t0, self._N), self._dt)
        s[2] = ref_s[0, 2] + float(wrap_angle(s[2] - ref_s[0, 2]))
        return start, s, t, obs, ref_s, ref_u

    def _progress_window(self, s: Array, t: float, obs: ObstacleSet) -> Window:
        """The path in use at the predicted progress (``reference = "progress"``): the
        reference's positions, or, with static obstacles about, its way round those it runs
        into (:class:`~linmpc.constraints.detour.Detour`)."""
        cfg, ref = self.config, self._in_use
        corridor = self._corridor(obs)
        speed = float(ref.inputs[:, 0].max(initial=0.0))

        def points() -> Array:
            if corridor is None or not corridor.detour.stretches:
                return ref.states[:, :2]
            return smoothed(corridor.detour.path, speed, cfg.w_max)

        key = ref if corridor is None or not corridor.detour.stretches else corridor
        path = self._progress.use(key, points, float(ref.states[0, 2]))
        theta = self._progress.theta
        left = path.length - (0.0 if theta is None else theta)
        # A speed asked for is kept whatever the energy weight: the target is raised by the
        # shortfall the weight leaves (linmpc.reference.progress.steady_speed).
        shortfall = 1.0 + cfg.energy_weight / cfg.progress_weight
        if cfg.arrival_time is not None:
            time_left = cfg.arrival_time - t
            wanted = cfg.v_max if time_left <= 0 else min(left / time_left, cfg.v_max)
            target = shortfall * wanted
        elif cfg.cruise_speed is not None:
            target = shortfall * min(cfg.cruise_speed, cfg.v_max)
        else:
            target = min(speed, cfg.v_max)
        return self._progress.window(s[:2], float(s[2]), target, self._follows(t))

    def _corridor(self, obs: ObstacleSet) -> Corridor | None:
        """The corridor of the path in use for the static obstacles of ``obs`` (None without
        any, or without obstacle slots)."""
        cfg = self.config
        if cfg.obstacle_slots == 0 or not len(obs):
            return None
        static = self._layers.split(obs)[0]
        if not len(static):
            return None
        return self._layers.corridor(
            self._in_use, static, cfg.robot_radius + cfg.obstacle_margin, cfg.arena
        )

    def follow(self, reference: Reference) -> None:
        """Track ``reference`` from now on (a new plan, say), on its own clock.

        The plan made for the old reference is dropped, so the next step linearises around the
        new one; the input applied last is kept for the rate cost and limits.

        Parameters
        ----------
        reference : Reference
            The new reference; its dt must equal the controller's.
        """
        self.reference = self._checked(reference)
        self._plan = None
        self._t_prev = None
        self._approach = None
        self._progress.forget()
        self._on_failure()  # the warm start belongs to the old plan

    def _detoured(self, s: Array, ref_s: Array, obs: ObstacleSet) -> Array:
        """The reference window with its points inside a static obstacle that the path in use
        runs into moved onto the way round it (:meth:`Corridor.around`). Not while the robot
        overlaps an obstacle: it first backs out the shortest way
        (:func:`linmpc.constraints.rows.escape_rows`). With the progress reference the window
        already lies on the way round (:meth:`_progress_window`)."""
        cfg = self.config
        corridor = self._corridor(obs)
        if corridor is None:
            return ref_s
        if cfg.progress:
            self._detour = corridor
            return ref_s
        static = self._layers.split(obs)[0]
        here = static.near(s[None, :2], np.zeros(1), cfg.robot_radius)
        if len(here) and here.clearance(s[None, :2], np.zeros(1)).min() < cfg.robot_radius:
            return ref_s
        self._detour = corridor
        pose = ref_s[:, :2]
        moved = corridor.around(pose)
        if moved is pose:
            return ref_s
        out = np.array(ref_s, dtype=np.float64)
        out[:, :2] = moved
        return out

    def _checked(self, reference: Reference) -> Reference:
        if not isinstance(reference, Reference):
            raise ConfigError(f"reference must be a linmpc.Reference, got {type(reference)!r}")
        if abs(reference.dt - self._dt) > 1e-12:
            raise ConfigError(
                f"reference dt {reference.dt} differs from the controller's dt {self._dt}"
            )
        return reference

    def _reference_at(self, s: Array, t: float) -> tuple[Reference, float]:
        """The reference to track at ``t`` and its start time (see ``goal_reapproach``)."""
        if self._approach is not None and t < self._approach[1]:
            self._approach = None  # the clock went back: start over on the user's reference
        ref, t0 = self._approach or (self.reference, 0.0)
        if self.config.progress:  # settled at the path's end, whatever the clock says
            since = self._rest_since
            if since is None or t - since < defaults.SETTLE_TIME:
                return ref, t0
        elif t - t0 < ref.duration + defaults.SETTLE_TIME:
            return ref, t0
        goal = self.reference.states[-1, :2]
        if float(np.hypot(*(s[:2] - goal))) <= self._reapproach:
            return ref, t0
        approach = Reference.from_path(
            np.array([s[:2], goal]),
            self._dt,
            speed=0.5 * self._v_max,
            turn_rate=0.5 * self._w_max,
            start_heading=float(s[2]),
        )
        self._approach = (approach, t)
        self._plan = None  # the old plan was made for the old reference
        self._rest_since = None
        return approach, t

    def _follows(self, t: float) -> bool:
        """Whether a plan from the step just before ``t`` is there to build on: ``t`` is the
        previous step's plus one period, to the nearest whole step (within ``dt / 2``, so that
        a wall clock's jitter keeps the warm start; two periods later is a missed step)."""
        return (
            self._plan is not None
            and self._t_prev is not None
            and abs(t - self._t_prev - self._dt) < 0.5 * self._dt
        )

    def _conclude(
        self, start: float, t: float, s: Array, attempt: Attempt
    ) -> tuple[Array, StepRecord]:
        """Adopt the attempt's plan (or fall back when it has none) and return the input and
        the record.

        A solver error is logged once per distinct message, on the ``linmpc`` logger.
        """
        error = attempt.error
        if error is not None and error not in self._logged:
            self._logged.add(error)
            log.warning("%s: solver failed at t = %.3f s: %s", type(self).__name__, t, error)
        fallback: str | None = None
        max_slack = attempt.max_slack
        if attempt.plan is not None:
            self._plan = attempt.plan
            self._failures = 0
        else:
            fallback = self._fall_back()
            max_slack = 0.0
        if self._plan is None:
            self._plan = (np.tile(s, (self._N + 1, 1)), np.zeros((self._N, self.model.nu)))
            fallback = FALLBACK_BRAKE
        plan_s, plan_u = self._plan
        chosen = self.model.brake(s, self._dt) if fallback == FALLBACK_BRAKE else plan_u[0]
        u = self.model.clip(s, chosen, self._u_prev, self._dt, self._v_max, self._w_max)
        brake = self.model.clip(
            s, self.model.brake(s, self._dt), self._u_prev, self._dt, self._v_max, self._w_max
        )
        u = self._safe(s, u, brake)
        self._u_prev = u
        self._t_prev = t
        if self.config.progress:
            self._settle(s, t, u)
        record = StepRecord(
            t=t,
            status=attempt.status,
            fallback=fallback,
            control=u.copy(),
            states=plan_s.copy(),
            inputs=plan_u.copy(),
            fill_time_s=attempt.ready - start,
            solve_time_s=attempt.solve_time_s,
            step_time_s=time.perf_counter() - start,
            iterations=attempt.iterations,
            max_slack=max_slack,
            error=error,
            warm_started=attempt.warm_started,
        )
        return u, record

    def _settle(self, s: Array, t: float, u: Array) -> None:
        """Note since when the robot has been at rest at the path's end (for the goal
        re-approach of the progress reference)."""
        theta, path = self._progress.theta, self._progress.path
        at_end = theta is not None and path is not None and theta >= path.length - END
        if at_end and self.at_rest(s, u):
            if self._rest_since is None:
                self._rest_since = t
        else:
            self._rest_since = None

    def _safe(self, s: Array, u: Array, brake: Array) -> Array:
        """The input to apply in state ``s`` instead of ``u``, given the hardest braking input
        ``brake`` (both within the limits): ``u`` itself, unless the controller knows hard
        constraints that ``u`` breaks (see :class:`~linmpc.control.tracker.LTVTracker`)."""
        return u

    @abstractmethod
    def _on_failure(self) -> None:
        """Drop whatever warm start a failed solve leaves unusable."""

    def _fall_back(self) -> str:
        """Serve the previous plan shifted by one step, or brake after too many failures."""
        self._failures += 1
        self._on_failure()
        if self._plan is None or self._failures > self._max_fallbacks:
            return FALLBACK_BRAKE
        prev_s, prev_u = self._plan
        self._plan = (
            np.vstack([prev_s[1:], prev_s[-1:]]),
            np.vstack([prev_u[1:], np.zeros((1, self.model.nu))]),
        )
        return FALLBACK_SHIFTED

    def step(
        self,
        state: ArrayLike,
        t: float,
        obstacles: ObstacleSet | Iterable[Obstacle] | ArrayLike = (),
    ) -> tuple[Array, StepRecord]:
        """Compute the input for the measured ``state`` at time ``t``.

        Every controller here takes the same steps: check the inputs and window the reference
        (:meth:`_begin`), solve (:meth:`_attempt`, each controller's own), then adopt the plan
        or fall back, and clip the input to the limits (:meth:`_conclude`).

        Parameters
        ----------
        state : array (nx,)
            The measured state of the model, (x, y, theta) in m, m, rad for the unicycle.
        t : float
            Time in seconds on the reference's clock.
        obstacles : ObstacleSet, iterable of Circle/Box/Polygon, array, or None
            What the robot sees now; discs may move. An array is (n, 3) discs (x, y, r), (n, 5)
            moving discs (x, y, r, vx, vy) placed at ``t``, or (n, 4) boxes (xmin, ymin, xmax,
            ymax) as :meth:`planners.OccupancyGrid.boxes` gives them; metres and m/s.

        Returns
        -------
        control : ndarray (nu,)
            The input, (v, w) in m/s and rad/s for the unicycle; always finite and within the
            limits.
        record : StepRecord
        """
        start, s, t, obs, ref_s, ref_u = self._begin(state, t, obstacles)
        return self._conclude(start, t, s, self._attempt(s, t, obs, ref_s, ref_u))

    @abstractmethod
    def _attempt(self, s: Array, t: float, obs: ObstacleSet, ref_s: Array, ref_u: Array) -> Attempt:
        """Build and solve this step's problem for the measured state ``s`` (its heading on
        the reference's branch) at ``t``, with the obstacles ``obs`` and the reference window
        ``ref_s`` (N + 1, nx), ``ref_u`` (N, nu); may not raise for a solver's fault."""
