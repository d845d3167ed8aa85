"""Time-parameterised references: turn a polyline in metres into states and inputs every dt.

The polyline's corners are rounded with circular arcs whose distance from the corner is bounded,
so the reference heading is continuous; a corner too tight for an arc becomes a stop and a turn
on the spot. The speed profile keeps v <= speed, ``|w| <= turn_rate``, accelerates and brakes at
``accel`` and ends at rest on the last point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from linmpc import defaults
from linmpc.errors import ConfigError
from linmpc.models.base import wrap_angle
from linmpc.reference.polyline import distinct

Array = NDArray[np.float64]
IntArray = NDArray[np.intp]

_MIN_ARC_RADIUS = 0.05  # m; a tighter corner is taken as a stop and a turn on the spot
_DS = 0.05  # m; spacing of the dense geometric samples


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{name} must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class Reference:
    """States and inputs sampled every ``dt`` seconds, ending at rest.

    Attributes
    ----------
    states : ndarray (K, 3)
        (x, y, theta) at t = k dt, in m, m, rad; theta is continuous (unwrapped).
    inputs : ndarray (K, 2)
        (v, w) from sample k to k + 1, in m/s, rad/s; the last row is zero (at rest).
    dt : float
        Sample period in seconds.
    """

    states: Array
    inputs: Array
    dt: float

    def __post_init__(self) -> None:
        s = np.asarray(self.states, dtype=float)
        u = np.asarray(self.inputs, dtype=float)
        if s.ndim != 2 or s.shape[1] != 3 or len(s) < 1:
            raise ConfigError(f"reference states must have shape (K, 3), got {s.shape}")
        if u.shape != (len(s), 2):
            raise ConfigError(f"reference inputs must have shape ({len(s)}, 2), got {u.shape}")
        if not (np.isfinite(s).all() and np.isfinite(u).all()):
            raise ConfigError("reference states and inputs must be finite")
        _positive("dt", self.dt)
        object.__setattr__(self, "states", s)
        object.__setattr__(self, "inputs", u)

    @property
    def duration(self) -> float:
        """Time in seconds at which the reference comes to rest on its last point."""
        return (len(self.states) - 1) * self.dt

    @property
    def goal(self) -> Array:
        """The final state (x, y, theta)."""
        return np.asarray(self.states[-1], dtype=np.float64)

    @classmethod
    def from_path(
        cls,
        points: ArrayLike,
        dt: float = defaults.DT,
        *,
        speed: float = defaults.REFERENCE_SPEED,
        turn_rate: float = defaults.REFERENCE_TURN_RATE,
        accel: float = defaults.REFERENCE_ACCEL,
        max_corner_deviation: float = defaults.MAX_CORNER_DEVIATION,
        start_heading: float | None = None,
        start_speed: float = 0.0,
    ) -> Reference:
        """Time-parameterise a polyline.

        Parameters
        ----------
        points : array (n, 2), n >= 2
            Waypoints in metres, start first. Repeated points count once: the same point twice
            is a reference at rest there.
        dt : float
            Sample period in seconds.
        speed : float
            Cruise speed in m/s; keep it below the robot's v_max to leave room for corrections.
        turn_rate : float
            Largest reference turn rate in rad/s; keep it below the robot's w_max.
        accel : float
            Acceleration and braking in m/s^2.
        max_corner_deviation : float
            Largest distance in metres between a rounded corner and the polyline's vertex.
        start_heading : float, optional
            Heading of the robot at the start, in rad. When it differs from the first segment's
            direction the reference first turns on the spot.
        start_speed : float
            Speed in m/s at the first point (capped at ``speed``; 0 where the reference turns on
            the spot first): a reference spliced in under a moving robot starts at its speed.

        Returns
        -------
        Reference
        """
        dt = _positive("dt", dt)
        speed = _positive("speed", speed)
        turn_rate = _positive("turn_rate", turn_rate)
        accel = _positive("accel", accel)
        max_dev = _positive("max_corner_deviation", max_corner_deviation)
        try:
            pts = np.asarray(points, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"points must be (x, y) numbers, got {points!r}") from None
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 1:
            raise ConfigError(f"points must be an (n, 2) array of (x, y), got shape {pts.shape}")
        if len(pts) < 2:
            # One point is more likely a path cut short than a wish to stand still: say so.
            raise ConfigError(
                f"points must hold a start and an end, got one point {pts[0].tolist()} (give "
                "the same point twice for a reference that stays there)"
            )
        if not np.isfinite(pts).all():
            row = int(np.argwhere(~np.isfinite(pts))[0, 0])
            raise ConfigError(f"points[{row}] must be finite, got {pts[row].tolist()}")
        if start_heading is not None and not math.isfinite(float(start_heading)):
            raise ConfigError(f"start_heading must be finite, got {start_heading!r}")
        v0 = float(start_speed)
        if not math.isfinite(v0) or v0 < 0:
            raise ConfigError(f"start_speed must be a finite number >= 0, got {start_speed!r}")
        pts = distinct(pts)
        length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
        if length / _DS > defaults.MAX_REFERENCE_SAMPLES:
            raise ConfigError(
                f"the path is {length:.3g} m long, more than the {defaults.MAX_REFERENCE_SAMPLES} "
                f"samples of {_DS:g} m a reference holds"
            )
        xy, th, ds = _dense_geometry(pts, speed / turn_rate, max_dev, start_heading)
        times = _time_law(ds, np.diff(th), speed, turn_rate, accel, min(v0, speed))
        return cls._sample(xy, th, times, dt)

    @classmethod
    def _sample(cls, xy: Array, th: Array, times: Array, dt: float) -> Reference:
        n = max(1, math.ceil(times[-1] / dt - 1e-9))
        if n > defaults.MAX_REFERENCE_SAMPLES:
            raise ConfigError(
                f"the reference takes {times[-1]:.3g} s, {n} steps of dt = {dt:g} s, above the "
                f"cap of {defaults.MAX_REFERENCE_SAMPLES}"
            )
        t = np.minimum(np.arange(n + 1) * dt, times[-1])
        states = np.column_stack(
            [np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1]), np.interp(t, times, th)]
        )
        states[-1] = (xy[-1, 0], xy[-1, 1], th[-1])
        inputs = np.zeros((len(states), 2))
        inputs[:-1, 0] = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1) / dt
        inputs[:-1, 1] = np.diff(states[:, 2]) / dt
        return cls(states, inputs, dt)

    def window(self, t: float, horizon: int) -> tuple[Array, Array]:
        """The reference over a horizon starting at time ``t``.

        Parameters
        ----------
        t : float
            Start time in seconds; past the end the reference stays at rest on the goal.
        horizon : int
            Number of steps N.

        Returns
        -------
        states : ndarray (N + 1, 3)
        inputs : ndarray (N, 2)
        """
        k = max(0.0, float(t)) / self.dt
        i0 = math.floor(k + 1e-9)
        frac = k - i0
        last = len(self.states) - 1
        here: slice | IntArray
        u_here: slice | IntArray
        u_ahead: slice | IntArray
        ahead: slice | IntArray
        if i0 + horizon + 1 <= last:  # inside the reference: slices, cheaper than an index array
            here, ahead = slice(i0, i0 + horizon + 1), slice(i0 + 1, i0 + horizon + 2)
            u_here, u_ahead = slice(i0, i0 + horizon), slice(i0 + 1, i0 + horizon + 1)
        else:  # held at the goal past the end
            here = np.minimum(np.arange(i0, i0 + horizon + 1), last)
            ahead = np.minimum(here + 1, last)
            u_here, u_ahead = here[:-1], ahead[:-1]
        states, inputs = self.states[here], self.inputs[u_here]
        if frac > 1e-9:
            states = states + frac * (self.states[ahead] - states)
            inputs = inputs + frac * (self.inputs[u_ahead] - inputs)
        elif isinstance(here, slice):  # the caller's own arrays, never views of the reference
            states, inputs = states.copy(), inputs.copy()
        return states, inputs

    def state_at(self, t: float) -> Array:
        """The reference state (x, y, theta) at time ``t`` in seconds.

        Parameters
        ----------
        t : float
            Time in seconds; clamped to [0, duration].
        """
        return np.asarray(self.window(t, 0)[0][0], dtype=np.float64)


def rounded(
    points: ArrayLike,
    arc_radius: float,
    max_corner_deviation: float = defaults.MAX_CORNER_DEVIATION,
) -> Array:
    """A polyline with its corners rounded as :meth:`Reference.from_path` rounds them, sampled
    densely (every few centimetres), metres.

    Parameters
    ----------
    points : array (n, 2)
        Waypoints in metres (repeated points are dropped).
    arc_radius : float
        The largest arc radius in metres (the reference's speed over its turn rate).
    max_corner_deviation : float
        Largest distance in metres between a rounded corner and its vertex.
    """
    return _dense_geometry(distinct(points), arc_radius, max_corner_deviation, None)[0]


def _dense_geometry(
    pts: Array, arc_radius: float, max_dev: float, start_heading: float | None
) -> tuple[Array, Array, Array]:
    """Dense samples (x, y, theta) along the rounded polyline, and the distance between them.

    A turn on the spot shows as consecutive samples with the same position and different heading.
    """
    if len(pts) == 1:
        h = 0.0 if start_heading is None else float(start_heading)
        return pts.copy(), np.array([h]), np.zeros(0)
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    unit = seg / length[:, None]
    heading = np.arctan2(unit[:, 1], unit[:, 0])
    turns = wrap_angle(np.diff(heading))
    turns[np.isclose(np.abs(turns), np.pi)] = np.pi

    # Tangent length of each corner: bounded by the deviation and by the segments' share.
    n_seg = len(length)
    tangent = np.zeros(n_seg + 1)
    radius = np.zeros(n_seg + 1)
    for j in range(1, n_seg):
        phi = abs(float(turns[j - 1]))
        if phi < 1e-6:
            continue
        share_in = length[j - 1] * (1.0 if j == 1 else 0.5)
        share_out = length[j] * (1.0 if j == n_seg - 1 else 0.5)
        half = 0.5 * phi
        r = min(arc_radius, max_dev / (1.0 / math.cos(half) - 1.0) if half < math.pi / 2 else 0.0)
        r = min(r, 0.999 * min(share_in, share_out) / math.tan(half)) if half < math.pi / 2 else 0.0
        if r >= _MIN_ARC_RADIUS:
            radius[j] = r
            tangent[j] = r * math.tan(half)

    h0 = float(heading[0]) if start_heading is None else float(start_heading)
    theta = h0 + float(wrap_angle(heading[0] - h0))
    xs: list[Array] = [pts[:1]]
    ths: list[Array] = [np.array([h0])]
    if abs(theta - h0) > 1e-9:
        xs.append(pts[:1])
        ths.append(np.array([theta]))
    for i in range(n_seg):
        a = pts[i] + unit[i] * tangent[i]
        b = pts[i + 1] - unit[i] * tangent[i + 1]
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / _DS))
        f = np.linspace(0.0, 1.0, n + 1)[1:]
        xs.append(a + f[:, None] * (b - a))
        ths.append(np.full(n, theta))
        if i == n_seg - 1:
            break
        phi = float(turns[i])
        if radius[i + 1] > 0:
            r = radius[i + 1]
            sign = 1.0 if phi > 0 else -1.0
            centre = b + sign * r * np.array([-math.sin(theta), math.cos(theta)])
            m = max(2, math.ceil(r * abs(phi) / _DS))
            arc_h = theta + np.linspace(0.0, phi, m + 1)[1:]
            xs.append(centre + sign * r * np.column_stack([np.sin(arc_h), -np.cos(arc_h)]))
            ths.append(arc_h)
        else:
            xs.append(b[None, :])
            ths.append(np.array([theta + phi]))
        theta += phi
    xy = np.concatenate(xs)
    th = np.concatenate(ths)
    xy[-1] = pts[-1]
    return xy, th, np.linalg.norm(np.diff(xy, axis=0), axis=1)


def _time_law(
    ds: Array, dth: Array, speed: float, turn_rate: float, accel: float, start: float = 0.0
) -> Array:
    """Times of the dense samples under the speed, turn-rate and acceleration limits."""
    n = len(ds) + 1
    if n == 1:
        return np.zeros(1)
    moving = ds > 1e-12
    # Speed cap at each interval from the turn rate: |dth| / dt <= turn_rate with dt = ds / v.
    with np.errstate(divide="ignore", invalid="ignore"):
        cap = np.where(np.abs(dth) > 1e-12, turn_rate * ds / np.abs(dth), speed)
    cap = np.where(moving, np.minimum(cap, speed), 0.0)
    vmax = np.full(n, speed)
    vmax[0], vmax[-1] = start, 0.0
    vmax[:-1] = np.minimum(vmax[:-1], cap)
    vmax[1:] = np.minimum(vmax[1:], cap)
    # A turn on the spot sits between two samples at rest; elsewhere the cap bounds both ends.
    v = vmax.copy()
    for i in range(1, n):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2.0 * accel * ds[i - 1]))
    for i in range(n - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * accel * ds[i]))
    vsum = v[:-1] + v[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_move = np.where(vsum > 1e-12, 2.0 * ds / vsum, 2.0 * np.sqrt(ds / accel))
    t_turn = np.abs(dth) / turn_rate
    dt = np.where(moving, np.maximum(t_move, t_turn), t_turn)
    return np.concatenate([[0.0], np.cumsum(dt)])
