"""A reference that waits for the robot: the path by arc length, and each step's window of it at
the predicted progress (``[mpc] reference = "progress"``, see :doc:`/concepts/progress`).

Model predictive contouring control (Liniger, Domahidi and Morari, 2015) makes the progress
along the path part of the prediction: a path parameter ``theta`` (metres along the path) with
its own speed ``nu`` (m/s) as a decision variable. The robot's error is split into the
contouring error (sideways of the path) and the lag error (along it), weighted apart, so a
sideways offset left by a detour is not chased like a lag. The path speed is pulled towards a
cruise speed, and the kinetic energy v^2 pulls the robot's own speed down: the energy weight
sets where the robot settles between the two (:func:`steady_speed`).

Both controllers linearise the path at each stage's nominal progress (the previous plan's,
shifted): the LTV tracker writes the lines into its QP's fixed rows, the NMPC takes them as
parameters, so the side by side stays fair. This module holds what they share.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from linmpc import defaults
from linmpc.errors import ConfigError
from linmpc.models.base import wrap_angle
from linmpc.reference.polyline import distinct, simplify
from linmpc.reference.timed import rounded

Array = NDArray[np.float64]

TURN_SHARE = 0.8
"""Fraction of ``w_max`` the cruise speed leaves for turning along a bend (the reference's own
cap on its turn rate): the path speed's target is at most this times ``w_max`` over the path's
curvature there."""
BEND_FLOOR = 0.3
"""The least share of the target a bend leaves: at a kink (a turn on the spot of the
reference) the bend's cap goes to nothing, and a path speed's target of nothing would plan the
robot to stand there."""
BRAKE = defaults.REFERENCE_ACCEL
"""m/s^2: the path speed's target brakes at this rate towards the end of the path."""
HEADING_SPAN = 0.3
"""Metres over which the path's heading turns at a vertex: the heading a stage is pulled to
is interpolated between the segments' midpoints, so it does not jump at a sharp corner."""
BACK = 1.0
"""Metres behind the last projection that the next one searches (forward, the horizon's reach)."""
END = 0.05
"""Metres from the path's end within which the robot's progress counts as at the end."""
SMOOTHING = 0.1
"""Metres: a way round is simplified to this before its corners are rounded, so that a hook of
a few centimetres left by the grid search goes (such a hook parks the robot)."""


def steady_speed(target: float, progress_weight: float, energy_weight: float) -> float:
    """The speed (m/s) the robot settles at on a straight path, for a path-speed target
    ``target``: it minimises ``progress_weight (v - target)^2 + energy_weight v^2``.

    Parameters
    ----------
    target : float
        The path speed's target, m/s.
    progress_weight : float
        Weight on the path speed's shortfall, per (m/s)^2.
    energy_weight : float
        Weight on v^2, per (m/s)^2.
    """
    return target * progress_weight / (progress_weight + energy_weight)


def smoothed(points: Array, speed: float, w_max: float) -> Array:
    """A way round obstacles (a grid's string-pulled polyline, metres) as a path to follow:
    simplified to :data:`SMOOTHING` and its corners rounded as the reference's are
    (:func:`linmpc.reference.timed.rounded`, arcs of radius ``speed / (TURN_SHARE w_max)``), so
    that the robot need not stop at them to turn.

    Parameters
    ----------
    points : array (n, 2)
        Metres.
    speed : float
        The cruise speed, m/s.
    w_max : float
        The robot's turn-rate limit, rad/s.
    """
    radius = max(speed, 0.1) / (TURN_SHARE * w_max)
    return rounded(simplify(points, SMOOTHING), radius)


class Path:
    """A polyline by arc length: positions, headings and curvature at a progress ``theta``.

    Parameters
    ----------
    points : array (n, 2)
        Metres, start first; repeated points (a turn on the spot) are merged.
    heading : float
        Heading in rad of a path of one point.
    """

    def __init__(self, points: Array, heading: float = 0.0) -> None:
        self.points = pts = np.ascontiguousarray(distinct(points), dtype=np.float64)
        seg = np.diff(pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        self.s = np.r_[0.0, np.cumsum(lengths)]
        self.length = float(self.s[-1])
        if len(pts) < 2:
            self._mid = np.zeros(1)
            self._heading = np.array([float(heading)])
            self._unit = np.zeros((0, 2))
            return
        self._unit = seg / lengths[:, None]
        headings = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        # Each segment's heading held along it but for HEADING_SPAN / 2 at either end, where
        # it turns into the next one's: a corner's turn is spread over HEADING_SPAN.
        half = np.minimum(0.5 * HEADING_SPAN, 0.5 * lengths)
        self._mid = np.column_stack([self.s[:-1] + half, self.s[1:] - half]).ravel()
        self._heading = np.repeat(headings, 2)
        ds = np.diff(self._mid)
        with np.errstate(divide="ignore", invalid="ignore"):
            self._rate = np.abs(np.where(ds > 1e-12, np.diff(self._heading) / ds, 0.0))

    def at(self, theta: Array) -> tuple[Array, Array, Array]:
        """Positions (n, 2), unit tangents (n, 2) and headings (n,) at progress ``theta``.

        Parameters
        ----------
        theta : array (n,)
            Metres along the path, clipped to [0, length].
        """
        th = np.clip(np.asarray(theta, dtype=np.float64), 0.0, self.length)
        heading = np.interp(th, self._mid, self._heading)
        tangent = np.column_stack([np.cos(heading), np.sin(heading)])
        if len(self.points) < 2:
            return np.repeat(self.points, len(th), axis=0), tangent, heading
        i = np.clip(np.searchsorted(self.s, th, side="right") - 1, 0, len(self._unit) - 1)
        points = self.points[i] + (th - self.s[i])[:, None] * self._unit[i]
        return points, tangent, heading

    def curvature(self, theta: Array) -> Array:
        """``|d heading / d s|`` in 1/m at progress ``theta`` (n,).

        Parameters
        ----------
        theta : array (n,)
            Metres along the path.
        """
        if len(self._mid) < 2:
            return np.zeros(np.shape(theta))
        i = np.searchsorted(self._mid, theta, side="right") - 1
        return np.asarray(self._rate[np.clip(i, 0, len(self._rate) - 1)])

    def project(self, point: Array, lo: float = 0.0, hi: float = math.inf) -> float:
        """The progress (metres) of the point of the path between ``lo`` and ``hi`` nearest
        ``point``.

        Parameters
        ----------
        point : array (2,)
            Metres.
        lo, hi : float
            The stretch searched, metres along the path.
        """
        return float(self.nearest(np.reshape(point, (1, 2)), lo, hi)[0][0])

    def nearest(self, points: Array, lo: float = 0.0, hi: float = math.inf) -> tuple[Array, Array]:
        """For each of ``points``, the progress (metres) of the nearest point of the path
        between ``lo`` and ``hi``, and the distance to it (metres).

        Parameters
        ----------
        points : array (P, 2)
            Metres.
        lo, hi : float
            The stretch searched, metres along the path.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(self.points) < 2:
            return np.zeros(len(pts)), np.hypot(*(pts - self.points[0]).T)
        i0 = max(0, int(np.searchsorted(self.s, lo, side="right")) - 1)
        i1 = min(len(self._unit), int(np.searchsorted(self.s, hi, side="left")) + 1)
        if i1 <= i0:
            i0, i1 = 0, len(self._unit)
        a, u, start = self.points[i0:i1], self._unit[i0:i1], self.s[i0:i1]
        # Each segment clipped to the stretch [lo, hi]: from `first` to `last` along it.
        first = np.maximum(lo - start, 0.0)
        last = np.maximum(first, np.minimum(self.s[i0 + 1 : i1 + 1], hi) - start)
        rx = pts[:, None, 0] - a[None, :, 0]  # (P, segments)
        ry = pts[:, None, 1] - a[None, :, 1]
        along = np.minimum(np.maximum(rx * u[:, 0] + ry * u[:, 1], first), last)
        dx, dy = rx - along * u[:, 0], ry - along * u[:, 1]
        square = dx * dx + dy * dy
        j = np.argmin(square, axis=1)
        rows = np.arange(len(pts))
        theta = np.clip(start[j] + along[rows, j], lo, min(hi, self.length))
        return theta, np.sqrt(square[rows, j])


@dataclass
class Window:
    """A step's window of the path, at each stage's nominal progress.

    Attributes
    ----------
    theta : ndarray (N + 1,)
        Nominal progress, metres; ``theta[0]`` is the robot's own (its projection).
    points, tangents : ndarray (N + 1, 2)
        The path's positions (metres) and unit tangents there.
    headings : ndarray (N + 1,)
        The path's headings there, rad, on the robot heading's branch.
    target : ndarray (N,)
        The path speed's target at each stage, m/s.
    length : float
        The path's length, metres.
    """

    theta: Array
    points: Array
    tangents: Array
    headings: Array
    target: Array
    length: float

    def states(self) -> Array:
        """The window as reference poses (N + 1, 3): the path's points and headings."""
        return np.column_stack([self.points, self.headings])

    def inputs(self, dt: float) -> Array:
        """The window as reference inputs (N, 2): the path speed's target and the turn rate
        that follows the path's heading at the nominal progress.

        Parameters
        ----------
        dt : float
            The step, seconds.
        """
        return np.column_stack([self.target, np.diff(self.headings) / dt])


class Progress:
    """A controller's progress along the path in use: the path (kept while the path stays),
    the robot's projection on it, and each step's :class:`Window`.

    Parameters
    ----------
    horizon : int
        N.
    dt : float
        The step, seconds.
    v_max, w_max : float
        The robot's limits, m/s and rad/s.
    """

    def __init__(self, horizon: int, dt: float, v_max: float, w_max: float) -> None:
        self.horizon, self.dt = horizon, dt
        self.v_max, self.w_max = v_max, w_max
        self.path: Path | None = None
        self._limits = np.array([dt, w_max, TURN_SHARE, BEND_FLOOR, BRAKE])  # for the kernel
        self.kernel: Callable[..., float] | None = None
        """:func:`linmpc.compiled.progress.progress_window_loop` compiled, set by a tracker that
        runs its kernels: :meth:`window` then computes the same window in one call."""
        self._key: object = None
        self._theta: float | None = None  # the last projection
        self._plan: Array | None = None  # the last plan's progress (N + 1,)

    @property
    def theta(self) -> float | None:
        """The robot's progress at the last window, metres (None before the first)."""
        return self._theta

    def use(self, key: object, points: Callable[[], Array], heading: float) -> Path:
        """The path of ``points()`` (made once per ``key``, the object they come from).

        Parameters
        ----------
        key : object
            What the points come from (a reference, a corridor); a new key, a new path.
        points : callable
            Gives the path's points (n, 2), metres; called for a new key only.
        heading : float
            Heading of a path of one point, rad.
        """
        if self.path is None or key is not self._key:
            before = self.path
            self.path = path = Path(points(), heading)
            self._key = key
            self._plan = None  # the last plan's progress was along another path
            if before is None or np.hypot(*(before.points[0] - path.points[0])) > 1e-6:
                self._theta = None  # another path, not the same one gone round an obstacle
        return self.path

    def forget(self) -> None:
        """Drop the last plan's progress and projection (a new reference, a reset)."""
        self._theta = None
        self._plan = None
        self._key = None
        self.path = None

    def adopt(self, theta: Array | None) -> None:
        """Keep the progress of the plan adopted, to shift it at the next step (None: none).

        Parameters
        ----------
        theta : array (N + 1,) or None
            Metres.
        """
        self._plan = None if theta is None else np.array(theta, dtype=np.float64)

    def window(self, position: Array, heading: float, target: float, follows: bool) -> Window:
        """This step's window: the robot's projection, and each stage's nominal progress (the
        last plan's shifted by one stage when ``follows``, else the target speed's advance).

        Parameters
        ----------
        position : array (2,)
            The robot's, metres.
        heading : float
            The robot's heading, rad (the window's headings are put on its branch).
        target : float
            The path speed's target, m/s, before the bends' and the end's caps.
        follows : bool
            Whether the last plan was made at the step just before.
        """
        path = self.path
        if path is None:
            raise ConfigError("no path in use: call Progress.use first")
        N, dt = self.horizon, self.dt
        reach = self.v_max * dt * N
        lo, hi = (
            (0.0, math.inf)
            if self._theta is None
            else (self._theta - BACK, self._theta + reach + BACK)
        )
        plan = self._plan
        follows = follows and plan is not None and len(plan) == N + 1
        if self.kernel is not None and len(path.points) >= 2:
            return self._compiled_window(path, position, heading, target, lo, hi, follows)
        theta0 = path.project(position, lo, hi)
        self._theta = theta0
        if follows and plan is not None:
            theta = np.r_[theta0, plan[2:], plan[-1] + (plan[-1] - plan[-2])]
            theta = np.maximum.accumulate(np.clip(theta, theta0, path.length))
        else:
            theta = np.minimum(theta0 + target * dt * np.arange(N + 1), path.length)
        points, tangents, headings = path.at(theta)
        headings = headings + (heading + float(wrap_angle(headings[0] - heading)) - headings[0])
        bend = TURN_SHARE * self.w_max / np.maximum(path.curvature(theta[:-1]), 1e-9)
        end = np.sqrt(2.0 * BRAKE * np.maximum(path.length - theta[:-1], 0.0))
        # The path waits while the robot faces away from it (a start facing the other way): it
        # turns where it stands, as the time reference turns on the spot.
        facing = max(0.0, math.cos(heading - float(headings[0])))
        goal = np.minimum(facing * np.minimum(target, np.maximum(bend, BEND_FLOOR * target)), end)
        return Window(theta, points, tangents, headings, goal, path.length)

    def _compiled_window(
        self,
        path: Path,
        position: Array,
        heading: float,
        target: float,
        lo: float,
        hi: float,
        follows: bool,
    ) -> Window:
        """:meth:`window` in one call of its compiled loop (the same numbers)."""
        assert self.kernel is not None
        N = self.horizon
        theta, points, tangents = np.empty(N + 1), np.empty((N + 1, 2)), np.empty((N + 1, 2))
        headings, goal = np.empty(N + 1), np.empty(N)
        plan = self._plan if follows and self._plan is not None else _NO_PLAN
        self._theta = self.kernel(
            path.points,
            path.s,
            path._unit,
            path._mid,
            path._heading,
            path._rate,
            path.length,
            float(position[0]),
            float(position[1]),
            float(heading),
            float(target),
            float(lo),
            float(hi),
            plan,
            self._limits,
            theta,
            points,
            tangents,
            headings,
            goal,
        )
        return Window(theta, points, tangents, headings, goal, path.length)


_NO_PLAN = np.zeros(0)
"""The compiled window's stand-in for no plan to shift."""
