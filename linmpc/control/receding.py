"""What every receding-horizon controller here shares (:class:`RecedingHorizon`): the step as a
template over one solve each (:meth:`RecedingHorizon._attempt`), the checks of its inputs, the
plan it keeps, and the step record. The reference window of a step is its
:class:`~linmpc.control.guide.Guide`'s; the input it returns passes its
:class:`~linmpc.control.safety.SafetyFilter`."""

from __future__ import annotations

import logging
import math
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from dataclasses import replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.control.config import MPCConfig
from linmpc.control.controller import Attempt, StepRecord
from linmpc.control.delay import Commands
from linmpc.control.guide import Guide, at_rest
from linmpc.control.safety import FALLBACK_BRAKE, SafetyFilter
from linmpc.errors import ConfigError
from linmpc.models import wrap_angle
from linmpc.obstacles import Obstacle, ObstacleSet
from linmpc.obstacles.set import Feed
from linmpc.reference.clock import LoopClock
from linmpc.reference.timed import Reference

Array = NDArray[np.float64]

log = logging.getLogger("linmpc")


@runtime_checkable
class Planned(Protocol):
    """What a controller takes of a plan (a :class:`~linmpc.scenarios.planning.Plan`, from
    :func:`linmpc.plan` or :func:`linmpc.plan_path`): its reference, and the settings of its
    robot, arena and ``[mpc]`` table."""

    @property
    def reference(self) -> Reference:
        """The time-parameterised path."""
        ...

    def tracker_config(self) -> MPCConfig:
        """The controllers' settings of the planned scenario."""
        ...


def planned(
    source: Reference | Planned, config: MPCConfig | None
) -> tuple[Reference, MPCConfig | None]:
    """The reference a controller tracks and its settings: a plan's own (unless ``config`` is
    given), or ``config`` beside a bare reference.

    Parameters
    ----------
    source : Reference or Plan
        What to track.
    config : MPCConfig or None
        Settings given explicitly; they win over a plan's.

    Raises
    ------
    ConfigError
        ``source`` is neither.
    """
    if isinstance(source, Reference):
        return source, config
    if isinstance(source, Planned):
        return source.reference, source.tracker_config() if config is None else config
    raise ConfigError(
        f"a controller tracks a linmpc.Reference or a Plan (linmpc.plan_path, linmpc.plan, whose "
        f"robot and [mpc] settings it keeps), got {type(source).__name__}: pass plan or "
        "plan.reference, or use linmpc.make_tracker(plan)"
    )


class RecedingHorizon(ABC):
    """Base of the controllers: checks the inputs, keeps the plan, and returns the input its
    safety filter lets through.

    Parameters
    ----------
    reference : Reference
        What to track; its dt is the controller's step (a ``dt`` the configuration gives must
        equal it).
    config : MPCConfig
        The settings. Those the base uses: ``model`` (the state the controller measures and the
        input it returns, and their limits with ``v_max`` and ``w_max``), ``horizon``, ``dt``,
        ``max_fallbacks`` (failed solves in a row served from the shifted previous plan before
        braking), and what its guide reads (:class:`~linmpc.control.guide.Guide`:
        ``reference``, ``goal_reapproach``, ...).

    Attributes
    ----------
    guide : Guide
        The reference window of each step: the clock, the progress, the re-approach and the way
        round an obstacle on the path.
    safety : SafetyFilter
        The fallback after a failed solve, the limits and the hard stage-1 cuts on the input.
    """

    def __init__(self, reference: Reference, config: MPCConfig) -> None:
        if config.dt is None and isinstance(reference, Reference):  # the reference holds it
            config = replace(config, dt=reference.dt)
        self._N, self._dt = config.horizon, float(config.dt or 0.0)
        self.config = config
        self.model = config.model
        self.guide = Guide(self._checked(reference), config)
        arena = None if config.arena is None else (config.arena, config.robot_radius)
        self.safety = SafetyFilter(
            config.model, self._dt, config.v_max, config.w_max, config.max_fallbacks, arena
        )
        self._feed = Feed()
        self._commands = Commands(config.model, config.input_delay) if config.input_delay else None
        self._rebase_from: float | None = None  # the old clock's last time, after follow()
        self._logged: set[str] = set()
        self._stepping = threading.Lock()
        self._cpu_start = 0.0  # time.thread_time() when the step began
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
    def reference(self) -> Reference:
        """The reference given (the last one :meth:`follow` was handed)."""
        return self.guide.reference

    @property
    def references(self) -> Sequence[tuple[float, Reference]]:
        """The reference in use, from t = 0 (a Navigator lists each one it planned)."""
        return [(0.0, self.reference)]

    @property
    def clock(self) -> LoopClock:
        """The clock the time reference is read on: each step's ``t`` without its jitter. Its
        ``gain = 1.0`` reads the reference at ``t`` itself."""
        return self.guide.clock

    @property
    def plan(self) -> tuple[Array, Array] | None:
        """The plan in use, states (N + 1, nx) and inputs (N, nu), or None before the first step
        and after a reset or a new reference."""
        return self._plan

    @property
    def applied(self) -> Array:
        """The input returned at the last step (zeros before the first)."""
        return self._applied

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
        return at_rest(self.model, state, control)

    def reset(self) -> None:
        """Forget the previous plan, the warm start and the failure count."""
        self._plan: tuple[Array, Array] | None = None
        self._t_prev: float | None = None
        self._applied = np.zeros(self.model.nu)
        self.safety.reset()
        self.guide.reset()
        self._rebase_from = None
        if self._commands is not None:
            self._commands.reset()

    def follow(self, reference: Reference) -> None:
        """Track ``reference`` from now on (a new plan, say), on its own clock.

        The plan made for the old reference is dropped, so the next step linearises around the
        new one; the input applied last is kept for the rate cost and limits.

        Parameters
        ----------
        reference : Reference
            The new reference; its dt must equal the controller's.
        """
        self.guide.follow(self._checked(reference))
        self._plan = None
        self._rebase_from, self._t_prev = self._t_prev, None
        self._on_failure()  # the warm start belongs to the old plan

    def follows(self, t: float) -> bool:
        """Whether a plan from the step just before ``t`` is there to build on: ``t`` is the
        previous step's plus one period, to the nearest whole step (within ``dt / 2``, so that
        a wall clock's jitter keeps the warm start; two periods later is a missed step).

        Parameters
        ----------
        t : float
            The step's time, seconds.
        """
        return (
            self._plan is not None
            and self._t_prev is not None
            and abs(t - self._t_prev - self._dt) < 0.5 * self._dt
        )

    def step(
        self,
        state: ArrayLike,
        t: float,
        obstacles: ObstacleSet | Iterable[Obstacle] | ArrayLike = (),
    ) -> tuple[Array, StepRecord]:
        """Compute the input for the measured ``state`` at time ``t``.

        Every controller here takes the same steps: check the inputs and take the guide's
        reference window (:meth:`_begin`), solve (:meth:`_attempt`, each controller's own), then
        adopt the plan or fall back, and pass the input through the safety filter
        (:meth:`_conclude`).

        Parameters
        ----------
        state : array (nx,)
            The measured state of the model, (x, y, theta) in m, m, rad for the unicycle.
        t : float
            Time in seconds on the reference's clock, at least 0. A ``t`` earlier than the
            last step's (by more than ``dt / 2``) starts over: the controller is reset, as by
            :meth:`reset`, and says so once, as a warning on the ``linmpc`` logger.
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

        Raises
        ------
        ConfigError
            A state that is not ``nx`` finite numbers, a ``t`` that is not finite or is
            negative, obstacles of no known form, or a call while another thread is in
            ``step`` (a controller serves one loop).
        """
        if not self._stepping.acquire(blocking=False):
            raise ConfigError(
                f"{type(self).__name__}.step was called while another thread was in it: a "
                "controller holds one warm start and one plan, so give each thread its own "
                "controller (or hold a lock around step)"
            )
        try:
            self._cpu_start = time.thread_time()
            start, s, t, obs, ref_s, ref_u = self._begin(state, t, obstacles)
            u, record = self._conclude(start, t, s, self._attempt(s, t, obs, ref_s, ref_u))
            if self._commands is not None:
                self._commands.send(t - self._commands.delay, u)
            return u, record
        finally:
            self._stepping.release()

    @abstractmethod
    def _attempt(self, s: Array, t: float, obs: ObstacleSet, ref_s: Array, ref_u: Array) -> Attempt:
        """Build and solve this step's problem for the measured state ``s`` (its heading on
        the reference's branch) at ``t``, with the obstacles ``obs`` and the reference window
        ``ref_s`` (N + 1, nx), ``ref_u`` (N, nu); may not raise for a solver's fault."""

    @abstractmethod
    def _on_failure(self) -> None:
        """Drop whatever warm start a failed solve leaves unusable."""

    def _begin(
        self, state: ArrayLike, t: float, obstacles: ObstacleSet | Iterable[Obstacle] | ArrayLike
    ) -> tuple[float, Array, float, ObstacleSet, Array, Array]:
        """Validate the step's inputs and take the guide's window; the state's heading moved
        onto the reference's branch."""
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
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ConfigError(f"t must be a number of seconds, got {t!r}") from None
        if not math.isfinite(t) or t < 0:
            raise ConfigError(
                f"t must be finite and at least 0 (seconds on the reference's clock), got {t!r}"
            )
        measured_at = t
        obs = self._feed(obstacles, measured_at)
        if self._commands is not None:  # plan from where the robot is when u takes effect
            t = measured_at + self._commands.delay
            if self._rebase_from is not None:  # a new reference: its clock, one step on
                self._commands.shift(t - self._rebase_from - self._dt)
                self._rebase_from = None
            s = self._commands.ahead(s, measured_at, t)
        if self._t_prev is not None and t < self._t_prev - 0.5 * self._dt:
            self._went_back(t)
        if self.guide.choose(s, t):
            self._plan = None  # the old plan was made for the old reference
        ref_s, ref_u = self.guide.window(s, t, obs, self.follows(t))
        s[2] = ref_s[0, 2] + float(wrap_angle(s[2] - ref_s[0, 2]))
        return start, s, t, obs, ref_s, ref_u

    def _went_back(self, t: float) -> None:
        """Start over at ``t``, earlier than the last step's time (a restarted run, a reset
        clock): the plan, the warm start and the guide's progress belong to the later time.
        Said once per controller, on the ``linmpc`` logger."""
        if "went back" not in self._logged:
            self._logged.add("went back")
            log.warning(
                "%s: t went back from %.3f s to %.3f s; the plan, the warm start and the "
                "progress are reset (call reset() first to say so)",
                type(self).__name__,
                self._t_prev,
                t,
            )
        self.reset()

    def _conclude(
        self, start: float, t: float, s: Array, attempt: Attempt
    ) -> tuple[Array, StepRecord]:
        """Adopt the attempt's plan (or fall back when it has none) and return the input the
        safety filter lets through, and the record.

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
            self.safety.reset()
        else:
            self._on_failure()
            self._plan, fallback = self.safety.fall_back(self._plan)
            max_slack = 0.0
        if self._plan is None:
            self._plan = (np.tile(s, (self._N + 1, 1)), np.zeros((self._N, self.model.nu)))
            fallback = FALLBACK_BRAKE
        plan_s, plan_u = self._plan
        planned = None if fallback == FALLBACK_BRAKE else plan_u[0]
        u = self.safety.control(s, planned, self._applied, attempt.hard)
        self._applied = u
        self._t_prev = t
        if self.config.progress:
            self.guide.settle(s, t, u)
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
            step_cpu_s=time.thread_time() - self._cpu_start,
            iterations=attempt.iterations,
            max_slack=max_slack,
            error=error,
            warm_started=attempt.warm_started,
        )
        return u, record

    def _checked(self, reference: Reference) -> Reference:
        if not isinstance(reference, Reference):
            raise ConfigError(f"reference must be a linmpc.Reference, got {type(reference)!r}")
        if abs(reference.dt - self._dt) > 1e-12:
            raise ConfigError(
                f"reference dt {reference.dt} differs from the controller's dt {self._dt}"
            )
        return reference
