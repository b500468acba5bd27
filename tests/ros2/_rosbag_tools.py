"""Synthetic rosbag2 bags for the ROS 2 tests: a short simulator run written with rosbags."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.heading import ProportionalHeading
from rldwa.ros2.convert import seconds_to_stamp, yaw_to_quaternion
from rldwa.sim.simulator import Simulator
from rldwa.types import LaserScan, Odometry, PersonMeasurement
from rldwa.world.registry import load_scenario

LATENCY = 0.002  # recording time - stamp, s


class Recording(NamedTuple):
    """A closed-loop run: what the robot sensed (stamped) and the ground truth per step."""

    times: np.ndarray           # (T,) s
    scans: list[LaserScan]
    odoms: list[Odometry]
    persons: list[PersonMeasurement | None]
    person_true: np.ndarray     # (T, 2) m
    commands: np.ndarray        # (T, 3) the live follower's commands


def record_run(scenario: str = "s1-u-path", seconds: float = 10.0, seed: int = 0) -> Recording:
    """Run the omni-p follower in the simulator (ideal perception) for ``seconds``."""
    sc = load_scenario(scenario)
    config = Config()
    follower = PersonFollower(sc.grid, config, "omni", ProportionalHeading())
    sim = Simulator(sc, config, "omni", rng=np.random.default_rng(seed))
    obs = sim.reset()
    times, scans, odoms, persons, truth, cmds = [], [], [], [], [], []
    while obs.time < seconds - 1e-9:
        out = follower.step(FollowerInput(obs.time, obs.odom, obs.scan, obs.person))
        times.append(obs.time)
        scans.append(obs.scan)
        odoms.append(obs.odom)
        persons.append(obs.person)
        truth.append(sim.person_state[:2])
        cmds.append(out.command)
        obs = sim.step(out.command)
    return Recording(np.array(times), scans, odoms, persons, np.array(truth, dtype=float),
                     np.array(cmds, dtype=float))


def _header(ts, t: float, frame: str):
    sec, nsec = seconds_to_stamp(t)
    return ts.types["std_msgs/msg/Header"](
        stamp=ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id=frame
    )


def scan_msg(ts, s: LaserScan):
    n = len(s.ranges)
    return ts.types["sensor_msgs/msg/LaserScan"](
        header=_header(ts, s.stamp, "base_laser"), angle_min=s.angle_min,
        angle_max=s.angle_min + (n - 1) * s.angle_increment, angle_increment=s.angle_increment,
        time_increment=0.0, scan_time=0.1, range_min=s.range_min, range_max=s.range_max,
        ranges=np.asarray(s.ranges, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def odom_msg(ts, o: Odometry, quaternion: tuple | None = None):
    T = ts.types
    qx, qy, qz, qw = yaw_to_quaternion(o.theta) if quaternion is None else quaternion
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=o.x, y=o.y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=o.vx, y=o.vy, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=o.omega),
    )
    return T["nav_msgs/msg/Odometry"](
        header=_header(ts, o.stamp, "odom"), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def person_msg(ts, p: PersonMeasurement):
    T = ts.types
    return T["geometry_msgs/msg/PointStamped"](
        header=_header(ts, p.stamp, "odom"), point=T["geometry_msgs/msg/Point"](x=p.x, y=p.y, z=0.0)
    )


def write_bag(
    path: Path,
    rec: Recording,
    storage: str = "sqlite3",
    odom_gap: tuple[float, float] | None = None,
    scan_every: int = 2,
    topics: tuple[str, ...] = ("/scan", "/odom", "/person"),
    t_offset: float = 0.0,
    clock_offset: float = 0.0,
) -> Path:
    """Write ``rec`` as a rosbag2: scans every ``scan_every`` steps (10 Hz), odometry at 20 Hz
    except inside ``odom_gap`` (s), person points when seen; recording time = stamp + 2 ms.
    ``t_offset`` shifts stamps and recording times (s), e.g. to epoch-like times;
    ``clock_offset`` shifts the recording times only (headers on another clock)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    types = {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
             "/person": "geometry_msgs/msg/PointStamped"}
    with Writer(path, version=8, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, types[t], typestore=ts) for t in topics}

        def put(topic: str, stamp: float, msg) -> None:
            if topic in conns:
                t_ns = round((stamp + clock_offset + LATENCY) * 1e9)
                w.write(conns[topic], t_ns, ts.serialize_cdr(msg, types[topic]))

        for k, t in enumerate(rec.times):
            sh = t_offset
            if k % scan_every == 0:
                s = rec.scans[k]
                put("/scan", t + sh, scan_msg(ts, s._replace(stamp=s.stamp + sh)))
            if odom_gap is None or not (odom_gap[0] <= t < odom_gap[1]):
                o = rec.odoms[k]
                put("/odom", t + sh, odom_msg(ts, o._replace(stamp=o.stamp + sh)))
            p = rec.persons[k]
            if p is not None:
                put("/person", t + sh, person_msg(ts, p._replace(stamp=p.stamp + sh)))
    return path
