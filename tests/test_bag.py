"""Recorded data read from a ROS 2 bag (sqlite3 and MCAP): a bag written here with ``rosbags``
itself, from a run whose poses and scans are known in closed form, read back by
:func:`linmpc.sim.bag.read_bag` into scans placed in the world and a log ``from_log`` scores."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import linmpc
from linmpc.errors import ConfigError
from linmpc.sim.bag import read_bag

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
WALL_Y = 3.0  # a wall the scans see, along y = 3 (the robot stays below 1.6)


def _stamp(t: float) -> object:
    sec = int(t)
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=100 + sec, nanosec=round((t - sec) * 1e9)),
        frame_id="odom",
    )


def _odometry(t: float, x: float, y: float, yaw: float, v: float, w: float) -> object:
    vec, point, quat = (
        T["geometry_msgs/msg/Vector3"],
        T["geometry_msgs/msg/Point"],
        T["geometry_msgs/msg/Quaternion"],
    )
    pose = T["geometry_msgs/msg/Pose"](
        position=point(x=x, y=y, z=0.0),
        orientation=quat(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=w)
    )
    return T["nav_msgs/msg/Odometry"](
        header=_stamp(t),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def _scan(
    t: float, pose: np.ndarray, mount: tuple[float, float, float]
) -> tuple[object, np.ndarray]:
    """A 90-beam scan of the wall from the laser mounted on the robot at ``pose``."""
    _, y, theta = linmpc.LaserScan.mounted(pose, mount)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 90)
    with np.errstate(divide="ignore"):
        ranges = (WALL_Y - y) / np.sin(theta + angles)
    ranges = np.where((ranges > 0) & (ranges < 10.0), ranges, np.inf).astype(np.float32)
    msg = T["sensor_msgs/msg/LaserScan"](
        header=_stamp(t),
        angle_min=-math.pi / 2,
        angle_max=math.pi / 2,
        angle_increment=float(angles[1] - angles[0]),
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.05,
        range_max=10.0,
        ranges=ranges,
        intensities=np.zeros(90, dtype=np.float32),
    )
    return msg, ranges


def _write(path: Path, storage: StoragePlugin, mount: tuple[float, float, float]) -> np.ndarray:
    """A robot on an arc (v = 0.5 m/s, w = 0.2 rad/s) for 6 s: odometry at 50 Hz, scans at 10 Hz.
    Returns the poses of the scans."""
    poses = []
    with Writer(path, version=9, storage_plugin=storage) as writer:
        odom = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        scans = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=TS)
        for k in range(301):
            t = 0.02 * k
            yaw = 0.2 * t
            x, y = 2.5 * math.sin(yaw), 2.5 * (1 - math.cos(yaw))
            stamp = int((100 + t) * 1e9)
            msg = _odometry(t, x, y, yaw, 0.5, 0.2)
            writer.write(odom, stamp, TS.serialize_cdr(msg, "nav_msgs/msg/Odometry"))
            if k % 5 == 0:
                scan, _ = _scan(t, np.array([x, y, yaw]), mount)
                data = TS.serialize_cdr(scan, "sensor_msgs/msg/LaserScan")
                writer.write(scans, stamp, data)
                poses.append([x, y, yaw])
    return np.array(poses)


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_bag_s_scans_land_on_the_wall_they_saw_and_its_odometry_is_a_log(tmp_path, storage):
    mount = (0.2, 0.0, 0.1)
    poses = _write(tmp_path / "run", storage, mount)
    rec = read_bag(tmp_path / "run", mount=mount)
    assert len(rec.times) == 301 and len(rec.scans) == len(poses) == 61
    np.testing.assert_allclose(rec.times[-1], 6.0, atol=1e-6)
    np.testing.assert_allclose(
        rec.states[-1], [2.5 * math.sin(1.2), 2.5 * (1 - math.cos(1.2)), 1.2]
    )
    for scan in rec.scans:  # every hit on the wall: the poses and the mounting composed right
        hits = scan.points().xy
        assert len(hits) > 10
        np.testing.assert_allclose(hits[:, 1], WALL_Y, atol=1e-5)  # (float32 ranges)
    log = rec.log(0.1)
    assert len(log["times"]) == 61 and len(log["obstacles"]) == 61
    np.testing.assert_allclose(log["controls"], np.tile([0.5, 0.2], (60, 1)))
    planned = linmpc.plan_path((0, 0, 0), (2.33, 1.59), arena=(-1, -1, 4, 2.9))
    run = linmpc.from_log(planned, **log)
    assert run.collisions == 0 and run.min_clearance_m > 0.8  # the wall seen is 1.4 m off


def test_a_bag_that_is_not_there_or_lacks_the_topic_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        read_bag(tmp_path / "nothing")
    _write(tmp_path / "run", StoragePlugin.SQLITE3, (0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="no topic '/laser'"):
        read_bag(tmp_path / "run", scan="/laser")
