"""The Navigator: a planned scenario, a controller, what the robot senses, and replanning.

It sits in the composition layer, beside :mod:`linmpc.scenarios.planning`: the controllers know
nothing of grids or planners. At every step it filters the obstacles to those within the sensor
range, watches for a blocked path, and, when the settings ask for it, plans again from where the
robot is, with the static obstacles it has seen marked on the map, and hands the controller the new
reference (:meth:`linmpc.control.receding.RecedingHorizon.follow`). See
:doc:`/concepts/navigation`."""

from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.control.controller import Controller, Wrapper
from linmpc.errors import PlanningError
from linmpc.obstacles import Circle, Obstacle, ObstacleSet
from linmpc.obstacles.set import Feed
from linmpc.reference.timed import Reference
from linmpc.scenarios.planning import Plan, resample
from linmpc.scenarios.planning import plan as make_plan
from linmpc.scenarios.settings import NavigationSettings

Array = NDArray[np.float64]

_SENSED_CACHE = 64  # distinct sensed subsets kept
_PATH_SAMPLE = 0.25  # m between the remaining path's points checked against new obstacles
_BLOCK_MARGIN = 0.05  # m beyond the robot radius at which a new obstacle blocks the path


@dataclass
class _Pending:
    """A replan beside the loop: when it is due, what it plans round, and its outcome (a
    simulation's, done at once, or a real loop's thread's)."""

    due: float
    marked: list[Obstacle]
    future: Future[Plan | None]


_EXECUTOR: ThreadPoolExecutor | None = None


def _executor() -> ThreadPoolExecutor:
    """The thread that plans beside the control loops of this process (one replan at a time:
    a second would only slow the first down, the planner holding the GIL)."""
    global _EXECUTOR
    if _EXECUTOR is None:
        _EXECUTOR = ThreadPoolExecutor(max_workers=1, thread_name_prefix="linmpc-replan")
    return _EXECUTOR


def _static(ob: Obstacle) -> bool:
    return not isinstance(ob, Circle) or ob.velocity == (0.0, 0.0)


class Navigator(Wrapper):
    """Track a planned scenario, sensing within a range and replanning when blocked.

    It has the controllers' step interface, so :func:`linmpc.sim.run.simulate` and your own loop
    drive it the same way; with ``replan = "off"`` and an infinite sensor range it passes
    everything through unchanged.

    Parameters
    ----------
    plan : Plan
        The planned scenario (its map, goal and first reference).
    controller : Controller
        The tracker (:class:`~linmpc.control.tracker.LTVTracker`,
        :class:`~linmpc.control.nonlinear.NMPC`, or your own: see
        :class:`~linmpc.control.controller.Controller`).
    settings : NavigationSettings, optional
        Defaults to the scenario's ``[navigation]`` table.
    simulated : bool
        Whether the loop is a simulation (:func:`linmpc.simulate` says so). A replan beside the
        loop (``beside``) is then computed when it starts and adopted exactly ``replan_delay``
        later, and its time is not the loop's (:attr:`beside_time_s`): the run is the same on
        any machine. In a real loop (False) it runs in a thread, and the new path is adopted
        at the first step after it is ready.

    Attributes
    ----------
    references : list of (float, Reference)
        Each reference in use and the time it started.
    paths : list of (float, ndarray (k, 2))
        Each planned path and the time it was planned.
    replan_times_s : list of float
        Wall time of each replan (rasterise, inflate, search, smooth, time-parameterise).
    beside_time_s : float
        Seconds of the steps so far spent on replans that a real loop runs beside it (in a
        simulation with ``beside``): a loop's own time is its step's less what this grew by.
    """

    def __init__(
        self,
        plan: Plan,
        controller: Controller,
        settings: NavigationSettings | None = None,
        *,
        simulated: bool = False,
    ) -> None:
        super().__init__(controller)
        self.plan = plan
        self.settings = settings or plan.scenario.navigation
        self.simulated = simulated
        self.beside_time_s = 0.0
        self._pending: _Pending | None = None
        self._last_plan: tuple[Array, Array] | None = None
        self._replans = 0
        self._termination: str | None = None
        self._references: list[tuple[float, Reference]] = [(0.0, plan.reference)]
        self.paths: list[tuple[float, Array]] = [(0.0, plan.path)]
        self.replan_times_s: list[float] = []
        self._t0 = 0.0  # when the reference in use started
        self._known = set(plan.known)
        self._memory: dict[Obstacle, None] = {}  # static obstacles seen, the planner not told
        self._planned: set[Obstacle] = set()  # those the path in use was planned round
        self._sensed: dict[bytes, ObstacleSet] = {}  # subsets of _sensed_of, by mask
        self._sensed_of: Any = None
        self._seen_last: Any = None  # the obstacles of the last step, and the new static ones
        self._seen_now: set[Obstacle] = set()
        self._last_replan = -math.inf
        self._stalls = 0
        self._u: Any = None
        self._t_last = 0.0
        self._feed = Feed()
        self._shifted: tuple[ObstacleSet, float, ObstacleSet] | None = None
        self._set_path(plan.path)

    # The controller's face (linmpc.control.controller.Controller): the controller's own (Wrapper)
    # but for what the Navigator adds -----------------------------------------------------------
    @property
    def replans(self) -> int:
        """How often it planned again (and the controller, if it replans itself)."""
        return self._replans + self.inner.replans

    @property
    def termination(self) -> str | None:
        """Why the run should end ("unreachable", "stalled"), or None: its own reason, else the
        controller's."""
        return self._termination or self.inner.termination

    @property
    def references(self) -> list[tuple[float, Reference]]:
        """Each reference in use and the time it started."""
        return self._references

    @property
    def controller(self) -> Controller:
        """The controller it drives."""
        return self.inner

    def follow(self, reference: Reference) -> None:
        """Hand the controller ``reference`` from the time of the last step on, and watch the
        robot's progress along it.

        Parameters
        ----------
        reference : Reference
            The new reference.
        """
        self.inner.follow(reference)
        self._start_reference(self._t_last, reference, reference.states[:, :2])

    # The loop --------------------------------------------------------------------------------
    def step(self, state: ArrayLike, t: float, obstacles: Any = ()) -> tuple[Array, Any]:
        """Sense, maybe replan, and return the controller's input and record for ``state``.

        Parameters
        ----------
        state : array (nx,)
            The measured state of the robot model.
        t : float
            Time in seconds since the start (the Navigator keeps each reference's own clock).
        obstacles : ObstacleSet or iterable of obstacles
            Everything that could be seen now; only what is in range reaches the controller.
        """
        s = np.asarray(state, dtype=float).reshape(-1)
        self._t_last = t
        seen = self._sense(s, t, self._feed(obstacles, t))
        if self._pending is not None:
            self._adopt_if_ready(t)
        if self.settings.replan != "off" and self._termination is None and s.size >= 2:
            self._watch(s, t, seen)
        u, record = self.inner.step(state, t - self._t0, self._on_its_clock(seen))
        self._u = u
        states, inputs = getattr(record, "states", None), getattr(record, "inputs", None)
        self._last_plan = None if states is None or inputs is None else (states, inputs)
        if self._t0:
            record = replace(record, t=t)
        return u, record

    def _on_its_clock(self, seen: ObstacleSet) -> ObstacleSet:
        """``seen`` with the moving discs' times on the controller's clock: after a replan the
        controller counts from the new reference's start, the obstacles from the run's."""
        if not self._t0 or not seen.moving:
            return seen
        if self._shifted is not None and self._shifted[:2] == (seen, self._t0):
            return self._shifted[2]
        shift = self._t0
        moved = [
            replace(ob, t0=ob.t0 - shift) if isinstance(ob, Circle) and not _static(ob) else ob
            for ob in seen.obstacles
        ]
        self._shifted = (seen, shift, ObstacleSet(moved))
        return self._shifted[2]

    def _sense(self, s: Array, t: float, every: ObstacleSet) -> ObstacleSet:
        """The obstacles within the sensor range of the robot (all of them when it is inf)."""
        if math.isinf(self.settings.sensor_range):
            return every
        if len(every) == 0:
            return every
        clear = every.clearance(s[None, :2], np.array([t]))[0]
        inside = clear <= self.settings.sensor_range
        if every is not self._sensed_of:  # a new set: its subsets start afresh
            self._sensed_of, self._sensed = every, {}
        key = np.packbits(inside).tobytes()
        sub = self._sensed.get(key)
        if sub is None:
            if len(self._sensed) >= _SENSED_CACHE:
                self._sensed.clear()
            sub = ObstacleSet([ob for ob, i in zip(every.obstacles, inside, strict=True) if i])
            self._sensed[key] = sub
        return sub

    def _watch(self, s: Array, t: float, seen: ObstacleSet) -> None:
        """Keep the memory of static obstacles up to date and replan when blocked."""
        if seen is not self._seen_last:  # the same set as at the last step: the same obstacles
            self._seen_last = seen
            self._seen_now = {ob for ob in seen.obstacles if _static(ob) and ob not in self._known}
        now = self._seen_now
        for ob in now:
            self._memory.setdefault(ob, None)
        self._forget_vanished(s, t, now)
        progress = self._progress(s[:2])
        self._history.append((t, progress))
        while self._history and self._history[0][0] < t - self.settings.stall_time - 1e-9:
            self._history.popleft()
        new = [ob for ob in self._memory if ob not in self._planned]
        stalled = self._stalled(s, t, progress)
        # An obstacle clear of the path ahead stays clear of it as the robot moves on: each one
        # is checked once per path.
        unchecked = [ob for ob in new if ob not in self._clear_of_path]
        blocked = bool(unchecked) and self._crosses_path(unchecked, progress)
        if not blocked:
            self._clear_of_path.update(unchecked)
        changed = set(self._memory) != self._planned  # seen, or seen to be gone
        wanted = stalled or blocked or (self.settings.replan == "always" and changed)
        if not wanted or t - self._last_replan < self.settings.replan_interval:
            return
        if self._pending is not None:  # one replan at a time
            return
        if stalled and not blocked:
            self._stalls += 1
            if self._stalls > defaults.MAX_STALLED_REPLANS:
                self._termination = "stalled"
                return
        self._replan(s, t, ahead=blocked)

    def _forget_vanished(self, s: Array, t: float, now: set[Obstacle]) -> None:
        """Drop a remembered obstacle that is in sensor range but no longer seen."""
        gone = [ob for ob in self._memory if ob not in now]
        if not gone:
            return
        if not math.isinf(self.settings.sensor_range):
            clear = ObstacleSet(gone).clearance(s[None, :2], np.array([t]))[0]
            gone = [
                ob for ob, c in zip(gone, clear, strict=True) if c <= self.settings.sensor_range
            ]
        for ob in gone:
            del self._memory[ob]

    def _stalled(self, s: Array, t: float, progress: float) -> bool:
        """No progress along the path for ``stall_time`` while the reference moved on."""
        if t - self._t0 < self.settings.stall_time or len(self._history) < 2:
            return False
        t_old, p_old = self._history[0]
        if t - t_old < self.settings.stall_time - 1e-6:
            return False
        if progress - p_old > defaults.STALL_DISTANCE:
            self._stalls = 0  # moving again
            return False
        goal = np.asarray(self.plan.scenario.goal)
        if np.hypot(*(s[:2] - goal)) <= self.plan.scenario.goal_tolerance:
            return False
        ref = self.references[-1][1].state_at(t - self._t0)[:2]
        return self._progress(ref) - progress > defaults.STALL_LAG

    def _crosses_path(self, obstacles: list[Obstacle], progress: float) -> bool:
        """Whether any of ``obstacles`` comes within the robot's radius of the path ahead."""
        ahead = self._samples[self._sample_s >= progress - 1e-9]
        if len(ahead) == 0:
            return False
        clear = ObstacleSet(obstacles).clearance(ahead, np.zeros(len(ahead)))
        return bool((clear < self.plan.scenario.radius + _BLOCK_MARGIN).any())

    def _replan(self, s: Array, t: float, *, ahead: bool) -> None:
        """Plan from the robot's pose with the remembered obstacles on the map, and splice; or,
        with ``beside``, start planning and go on: from where the robot will be when the path
        is ready, if it is under way (``ahead``: a new obstacle on the path), or from where it
        is (a stall: a robot that makes no progress is not where its plan says it will be)."""
        marked = list(self._memory)
        self._last_replan = t
        if not self.settings.beside:
            speed = 0.0
            if self._u is not None:
                speed = max(0.0, float(self.model.velocities(s, np.asarray(self._u))[0]))
            self._adopt(t, marked, self._timed_plan(marked, s, speed))
            return
        delay = self.settings.replan_delay
        pose, speed = self._predicted(s, delay) if ahead else (s, 0.0)
        if self.simulated:
            started = time.perf_counter()
            future: Future[Plan | None] = Future()
            future.set_result(self._timed_plan(marked, pose, speed))
            self.beside_time_s += time.perf_counter() - started
        else:
            future = _executor().submit(self._timed_plan, marked, pose, speed)
        self._pending = _Pending(t + delay, marked, future)

    def _timed_plan(self, marked: list[Obstacle], s: Array, speed: float) -> Plan | None:
        """The plan from pose ``s`` at ``speed`` round the ``marked`` obstacles, or None when
        there is no way; its wall time is appended to :attr:`replan_times_s`."""
        here = self.plan.scenario.with_known(marked)
        here = replace(here, start=(float(s[0]), float(s[1]), float(s[2])))
        started = time.perf_counter()
        try:
            return make_plan(here, start_speed=speed)
        except PlanningError:
            return None
        finally:  # a replan that found no way cost its time too
            self.replan_times_s.append(time.perf_counter() - started)

    def _predicted(self, s: Array, delay: float) -> tuple[Array, float]:
        """The pose and speed the last plan predicts ``delay`` seconds from now (the measured
        ones without a plan): where a replan beside the loop is to start."""
        dt = float(self.config.dt or self.plan.reference.dt)
        if self._last_plan is None:
            return s, 0.0
        states, inputs = self._last_plan
        # The plan was made one step ago: its stage k is k - 1 steps from now.
        k = min(round(delay / dt) + 1, len(inputs) - 1)
        ahead = np.asarray(states[k], dtype=float)
        speed = float(self.model.velocities(ahead, np.asarray(inputs[k]))[0])
        return ahead, max(0.0, speed)

    def _adopt_if_ready(self, t: float) -> None:
        """Switch to the path planned beside the loop once it is due (simulated) or done."""
        pending = self._pending
        assert pending is not None
        ready = t >= pending.due - 1e-9 if self.simulated else pending.future.done()
        if ready:
            self._pending = None
            self._adopt(t, pending.marked, pending.future.result())

    def _adopt(self, t: float, marked: list[Obstacle], new: Plan | None) -> None:
        """Hand the controller the new plan's reference from ``t`` on; no plan: unreachable."""
        if new is None:
            self._termination = "unreachable"
            return
        self.inner.follow(new.reference)
        self._planned = set(marked)
        self._replans += 1
        self._start_reference(t, new.reference, new.path)

    def _start_reference(self, t: float, reference: Reference, path: Array) -> None:
        """Make ``reference`` (along ``path``) the one in use from ``t`` on."""
        self._t0 = t
        self._references.append((t, reference))
        self.paths.append((t, path))
        self._set_path(path)

    # The path in use -------------------------------------------------------------------------
    def _set_path(self, path: Array) -> None:
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        self._path = np.asarray(path, dtype=float)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])
        self._sample_s, self._samples = resample(self._path, _PATH_SAMPLE)
        self._history: deque[tuple[float, float]] = deque()
        self._clear_of_path: set[Obstacle] = set()

    def _progress(self, p: Array) -> float:
        """Arc length along the path in use of the point nearest to ``p``, metres."""
        a, b = self._path[:-1], self._path[1:]
        if len(a) == 0:
            return 0.0
        d = b - a
        length2 = np.maximum(np.einsum("kd,kd->k", d, d), 1e-18)
        f = np.clip(np.einsum("kd,kd->k", p - a, d) / length2, 0.0, 1.0)
        dist = np.hypot(*(a + f[:, None] * d - p).T)
        k = int(np.argmin(dist))
        return float(self._cum[k] + f[k] * math.sqrt(length2[k]))
