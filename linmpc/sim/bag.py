"""A run recorded on a robot, read from a ROS 1 or ROS 2 bag or an MCAP file: its laser scans and
its odometry, as :class:`~linmpc.LaserScan` objects and the log :func:`linmpc.from_log` scores
(:func:`read_bag`). Needs the ``rosbags`` package (the ``bags`` extra)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from linmpc.errors import ConfigError, MissingDependency, install_line
from linmpc.obstacles.points import LaserScan

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Recording:
    """What a bag holds of a run: the odometry and the scans, on the bag's clock from its first
    odometry message.

    Attributes
    ----------
    times : ndarray (n,)
        Seconds of each odometry message.
    states : ndarray (n, 3)
        The odometry's poses (x, y, theta), metres and radians.
    velocities : ndarray (n, 2)
        Its twists (v, w) in the robot's frame, m/s and rad/s.
    scan_times : ndarray (m,)
        Seconds of each scan.
    scans : tuple of LaserScan
        The scans, each placed in the world by the odometry's pose at its time (interpolated)
        composed with the sensor's mounting.
    """

    times: Array
    states: Array
    velocities: Array
    scan_times: Array
    scans: tuple[LaserScan, ...]

    def log(self, dt: float) -> dict[str, Any]:
        """The recording at the control period ``dt``, as :func:`linmpc.from_log`'s ``times``,
        ``states``, ``controls`` and ``obstacles``: the poses interpolated at 0, dt, 2 dt, ...
        (to the last odometry message), the twist in effect over each period, and the last scan
        taken by each time (None before the first).

        Parameters
        ----------
        dt : float
            Seconds.
        """
        if not dt > 0:
            raise ConfigError(f"dt must be seconds > 0, got {dt!r}")
        t = np.arange(0.0, self.times[-1] + 1e-9, dt)
        if len(t) < 2:
            raise ConfigError(
                f"the recording lasts {self.times[-1]:g} s, less than one period of {dt:g} s"
            )
        states = _interpolated(self.times, self.states, t)
        # The twist measured at each period's start stands for the input over it.
        at = np.clip(np.searchsorted(self.times, t[:-1], side="right") - 1, 0, len(self.times) - 1)
        last = np.searchsorted(self.scan_times, t + 1e-9, side="right") - 1
        seen = [self.scans[k] if k >= 0 else None for k in last]
        return {"times": t, "states": states, "controls": self.velocities[at], "obstacles": seen}


def read_bag(
    path: str | Path,
    *,
    odometry: str = "/odom",
    scan: str | None = "/scan",
    mount: Sequence[float] = (0.0, 0.0, 0.0),
) -> Recording:
    """The odometry (``nav_msgs/Odometry``) and laser scans (``sensor_msgs/LaserScan``) of a ROS 1
    bag, a ROS 2 bag folder (sqlite3 or MCAP) or an MCAP file, read with ``rosbags``.

    Parameters
    ----------
    path : path
        The bag (a ``.bag`` file, a ROS 2 bag's folder, or an ``.mcap`` file).
    odometry : str
        The odometry's topic.
    scan : str or None
        The scans' topic; None for no scans.
    mount : (x, y, theta)
        The laser's pose on the robot, in the robot's frame (metres, radians).

    Raises
    ------
    MissingDependency
        ``rosbags`` is not installed.
    ConfigError
        No such bag, a topic it does not hold, or no odometry message.
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise MissingDependency(
            "reading a bag needs rosbags: " + install_line("rosbags", "bags")
        ) from exc
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"bag {str(path)!r}: no such file or folder")
    odom: list[tuple[float, Array, Array]] = []
    scans: list[tuple[float, Any]] = []
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            topics = {c.topic for c in reader.connections}
            wanted = [odometry] + ([] if scan is None else [scan])
            missing = [name for name in wanted if name not in topics]
            if missing:
                raise ConfigError(
                    f"bag {str(path)!r} has no topic {missing[0]!r}; it has {sorted(topics)}"
                )
            chosen = [c for c in reader.connections if c.topic in wanted]
            for connection, _, raw in reader.messages(connections=chosen):
                msg: Any = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
                if connection.topic == odometry:
                    odom.append((stamp, *_pose_and_twist(msg)))
                else:
                    scans.append((stamp, msg))
    except ConfigError:
        raise
    except Exception as exc:  # rosbags' own errors: a file that is no bag, a broken one
        raise ConfigError(f"bag {str(path)!r}: {type(exc).__name__}: {exc}") from None
    if not odom:
        raise ConfigError(f"bag {str(path)!r} holds no message on {odometry!r}")
    odom.sort(key=lambda row: row[0])
    start = odom[0][0]
    times = np.array([row[0] for row in odom]) - start
    states = np.array([row[1] for row in odom])
    states[:, 2] = np.unwrap(states[:, 2])
    scan_times = np.array([s - start for s, _ in scans])
    placed = tuple(
        LaserScan(
            np.asarray(msg.ranges, dtype=float),
            float(msg.angle_min),
            float(msg.angle_increment),
            range_min=float(msg.range_min),
            range_max=float(msg.range_max),
            pose=LaserScan.mounted(_interpolated(times, states, np.array([when]))[0], mount),
        )
        for when, (_, msg) in zip(scan_times, scans, strict=True)
    )
    velocities = np.array([row[2] for row in odom])
    return Recording(times, states, velocities, scan_times, placed)


def _pose_and_twist(msg: Any) -> tuple[Array, Array]:
    """An Odometry message's (x, y, yaw) and (v, w)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    yaw = np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    twist = msg.twist.twist
    return np.array([p.x, p.y, yaw]), np.array([twist.linear.x, twist.angular.z])


def _interpolated(times: Array, states: Array, at: Array) -> Array:
    """Poses (x, y, unwrapped theta) interpolated at ``at``, held beyond the ends."""
    return np.column_stack([np.interp(at, times, states[:, i]) for i in range(states.shape[1])])
