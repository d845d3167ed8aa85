"""The controller seam: what the closed loop, the Navigator and the runs read of a controller
(:class:`Controller`), the record of one of its steps (:class:`StepRecord`) and what one solve
gave (:class:`Attempt`, for :class:`~linmpc.control.receding.RecedingHorizon`).
:class:`Wrapper` passes a controller through, for code that watches or limits one (a recorder,
a deadline)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc.control.config import MPCConfig
from linmpc.models import Model
from linmpc.reference.timed import Reference

Array = NDArray[np.float64]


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
    step_cpu_s : float
        The CPU time the step's thread spent in it, seconds: on a busy machine, what the step
        cost apart from the time it waited for a core.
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
    step_cpu_s: float = 0.0


@dataclass
class Attempt:
    """What one solve of a step gave (a controller's ``_attempt``); the step makes the rest.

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
    hard : (normals (k, 2), offsets (k,)) or None
        The step's hard stage-1 cuts ``n' p_1 >= b`` the input must keep
        (:class:`~linmpc.control.safety.SafetyFilter`); None when the controller has none.
    """

    status: str
    plan: tuple[Array, Array] | None
    ready: float
    solve_time_s: float
    iterations: int | None
    max_slack: float = 0.0
    error: str | None = None
    warm_started: bool = False
    hard: tuple[Array, Array] | None = None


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
