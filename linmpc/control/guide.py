"""The reference a receding-horizon controller reads at each step (:class:`Guide`).

It holds what decides the reference window of a step: the reference given (a new plan replaces
it, :meth:`Guide.follow`), read on the loop's clock (:class:`~linmpc.reference.clock.LoopClock`)
or, with ``reference = "progress"``, at the predicted progress along the path
(:class:`~linmpc.reference.progress.Progress`); a fresh reference from where the robot stands
once it has settled short of the goal (the re-approach, ``goal_reapproach``); and the way round
a static obstacle that the path in use runs into (the corridor of the static obstacles'
regions, :mod:`linmpc.constraints.regions`). The controller holds one and reads its public
face; the solve is the controller's own.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.constraints.regions import Corridor, Layers
from linmpc.control.config import MPCConfig
from linmpc.models import Model
from linmpc.obstacles import ObstacleSet
from linmpc.reference.clock import LoopClock
from linmpc.reference.progress import END, Progress, Window, smoothed
from linmpc.reference.timed import Reference

Array = NDArray[np.float64]


def at_rest(model: Model, state: ArrayLike, control: ArrayLike) -> bool:
    """Whether the robot's speed, given its state and the input applied, is below
    :data:`linmpc.defaults.REST_SPEED` (m/s).

    Parameters
    ----------
    model : Model
        The robot model.
    state : array (nx,)
        The measured state.
    control : array (nu,)
        The input last applied.
    """
    speed = model.velocities(np.asarray(state, dtype=float), np.asarray(control))[0]
    return bool(abs(speed) <= defaults.REST_SPEED)


class Guide:
    """The reference window of each step for a receding-horizon controller.

    Parameters
    ----------
    reference : Reference
        What to track (its dt the controller's).
    config : MPCConfig
        The controller's settings, its ``dt`` set. Those the guide reads: ``model``,
        ``horizon``, ``dt``, ``v_max``, ``w_max``, ``reference`` (``"time"`` or
        ``"progress"``), ``goal_reapproach``, the progress reference's ``cruise_speed``,
        ``arrival_time`` and weights, and ``robot_radius``, ``obstacle_margin``,
        ``obstacle_slots`` and ``arena`` for the corridor.

    Attributes
    ----------
    reference : Reference
        The reference given.
    in_use : Reference
        The reference tracked at the last step: ``reference``, or its re-approach.
    clock : LoopClock
        The clock the time reference is read on.
    progress : Progress
        The progress reference's path by arc length and its projection (used with
        ``reference = "progress"``).
    layers : Layers
        The static obstacles apart from the moving discs, and the corridor of the path in use.
    along : Window or None
        The last step's window of the path (``reference = "progress"``); None with the time
        reference.
    corridor : Corridor or None
        The corridor the last step's window went by, at the last step with static obstacles in
        reach.
    new_way_round : bool
        Whether the last step's window goes round an obstacle on the path by a corridor that the
        step before did not use (a controller's last plan then ran into the obstacle).
    """

    def __init__(self, reference: Reference, config: MPCConfig) -> None:
        self.config = config
        self._N, self._dt = config.horizon, float(config.dt or 0.0)
        self.reference = reference
        self.in_use = reference
        self._t0 = 0.0  # when in_use started
        self.layers = Layers()
        self.progress = Progress(self._N, self._dt, config.v_max, config.w_max)
        self.clock = LoopClock(self._dt)
        self.along: Window | None = None
        self.corridor: Corridor | None = None
        self.new_way_round = False
        self.reset()

    def reset(self) -> None:
        """Forget the re-approach, the progress made and the clock."""
        self._approach: tuple[Reference, float] | None = None
        self._rest_since: float | None = None  # at the path's end and at rest since then
        self.progress.forget()
        self.clock.reset()

    def follow(self, reference: Reference) -> None:
        """Track ``reference`` from now on, on its own clock.

        Parameters
        ----------
        reference : Reference
            The new reference (checked by the controller).
        """
        self.reference = reference
        self._approach = None
        self.progress.forget()

    def choose(self, s: Array, t: float) -> bool:
        """Take the reference to track at ``t`` (:attr:`in_use`): the one given, or, once the
        robot has settled short of the goal (see ``goal_reapproach``), a fresh one from where it
        stands: turn towards the goal, drive, stop. A unicycle cannot be steered sideways by a
        controller linearised around standing still (Brockett's condition), so without it a robot
        pushed off its path near the end, by a surprise say, may stop short for good.

        Returns True when a fresh re-approach begins: the controller's last plan was made for
        another reference.

        Parameters
        ----------
        s : array (nx,)
            The measured state.
        t : float
            Seconds.
        """
        if self._approach is not None and t < self._approach[1]:
            self._approach = None  # the clock went back: start over on the given reference
        ref, t0 = self._approach or (self.reference, 0.0)
        self.in_use, self._t0 = ref, t0
        if self.config.progress:  # settled at the path's end, whatever the clock says
            since = self._rest_since
            if since is None or t - since < defaults.SETTLE_TIME:
                return False
        elif t - t0 < ref.duration + defaults.SETTLE_TIME:
            return False
        goal = self.reference.states[-1, :2]
        if float(np.hypot(*(s[:2] - goal))) <= float(self.config.goal_reapproach):
            return False
        cfg = self.config
        approach = Reference.from_path(
            np.array([s[:2], goal]),
            self._dt,
            speed=0.5 * cfg.v_max,
            turn_rate=0.5 * cfg.w_max,
            start_heading=float(s[2]),
        )
        self._approach = (approach, t)
        self.in_use, self._t0 = approach, t
        self._rest_since = None
        return True

    def window(self, s: Array, t: float, obs: ObstacleSet, follows: bool) -> tuple[Array, Array]:
        """The reference window of this step, states (N + 1, nx) and inputs (N, nu) of the model:
        the time reference's on the loop's clock, or the progress reference's at the predicted
        progress; its points inside a static obstacle that the path runs into moved onto the way
        round it (not while the robot overlaps one: it first backs out the shortest way,
        :func:`linmpc.constraints.rows.escape_rows`).

        Parameters
        ----------
        s : array (nx,)
            The measured state.
        t : float
            Seconds.
        obs : ObstacleSet
            What the robot sees now.
        follows : bool
            Whether the step follows the one before (a plan is there to build on).
        """
        model = self.config.model
        if self.config.progress:
            along = self.along = self._progress_window(s, t, obs, follows)
            ref_s, ref_u = model.lift(along.states(), along.inputs(self._dt), self._dt)
        else:
            # Read on the loop's clock: the caller's t without its jitter (linmpc.reference.clock).
            read = self.clock.read(t, follows)
            ref_s, ref_u = model.lift(*self.in_use.window(read - self._t0, self._N), self._dt)
        return self._detoured(s, ref_s, obs), ref_u

    def settle(self, s: Array, t: float, u: Array) -> None:
        """Note since when the robot has been at rest at the path's end (for the re-approach of
        the progress reference).

        Parameters
        ----------
        s : array (nx,)
            The measured state.
        t : float
            Seconds.
        u : array (nu,)
            The input applied now.
        """
        theta, path = self.progress.theta, self.progress.path
        at_end = theta is not None and path is not None and theta >= path.length - END
        if at_end and at_rest(self.config.model, s, u):
            if self._rest_since is None:
                self._rest_since = t
        else:
            self._rest_since = None

    def _progress_window(self, s: Array, t: float, obs: ObstacleSet, follows: bool) -> Window:
        """The path in use at the predicted progress: the reference's positions, or, with
        static obstacles about, its way round those it runs into
        (:class:`~linmpc.constraints.detour.Detour`)."""
        cfg, ref = self.config, self.in_use
        corridor = self._corridor(obs)
        speed = float(ref.inputs[:, 0].max(initial=0.0))

        def points() -> Array:
            if corridor is None or not corridor.detour.stretches:
                return ref.states[:, :2]
            return smoothed(corridor.detour.path, speed, cfg.w_max)

        key = ref if corridor is None or not corridor.detour.stretches else corridor
        path = self.progress.use(key, points, float(ref.states[0, 2]))
        theta = self.progress.theta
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
        return self.progress.window(s[:2], float(s[2]), target, follows)

    def _corridor(self, obs: ObstacleSet) -> Corridor | None:
        """The corridor of the path in use for the static obstacles of ``obs`` (None without
        any, or without obstacle slots)."""
        cfg = self.config
        if cfg.obstacle_slots == 0 or not len(obs):
            return None
        static = self.layers.split(obs)[0]
        if not len(static):
            return None
        return self.layers.corridor(
            self.in_use, static, cfg.robot_radius + cfg.obstacle_margin, cfg.arena
        )

    def _detoured(self, s: Array, ref_s: Array, obs: ObstacleSet) -> Array:
        """``ref_s`` with its points inside a static obstacle that the path in use runs into
        moved onto the way round it (:meth:`Corridor.around`); as it is while the robot overlaps
        an obstacle, and with the progress reference, whose window already lies on the way
        round (:meth:`_progress_window`)."""
        before = self.corridor
        ref_s = self._way_round(s, ref_s, obs)
        after = self.corridor
        self.new_way_round = after is not before and after is not None and bool(after.sides)
        return ref_s

    def _way_round(self, s: Array, ref_s: Array, obs: ObstacleSet) -> Array:
        cfg = self.config
        corridor = self._corridor(obs)
        if corridor is None:
            return ref_s
        if cfg.progress:
            self.corridor = corridor
            return ref_s
        static = self.layers.split(obs)[0]
        here = static.near(s[None, :2], np.zeros(1), cfg.robot_radius)
        if len(here) and here.clearance(s[None, :2], np.zeros(1)).min() < cfg.robot_radius:
            return ref_s
        self.corridor = corridor
        pose = ref_s[:, :2]
        moved = corridor.around(pose)
        if moved is pose:
            return ref_s
        out = np.array(ref_s, dtype=np.float64)
        out[:, :2] = moved
        return out
