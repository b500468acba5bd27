"""Conversions between ROS 2 messages and the rldwa records of :mod:`rldwa.types`.

Every function is duck-typed on the message's attribute names, so the same code reads rclpy
message objects (``sensor_msgs.msg.LaserScan`` ...) and the dataclasses that ``rosbags``
deserialises from a bag. Nothing here imports ROS.

Frames (REP 103 / REP 105): ``nav_msgs/Odometry`` gives the pose of ``child_frame_id`` (the robot
base) in ``header.frame_id`` (odom) and the twist in the *child* frame, i.e. the body frame that
:class:`rldwa.types.Odometry` and :class:`rldwa.types.Command` use. The person point is expected in
the odom frame (DESIGN.md section 5); the follower treats that frame as its map frame.

Bad values are passed through, not repaired: a NaN quaternion gives a NaN yaw, a NaN range stays
NaN, and the follower's watchdog turns them into a stop with a reason.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rldwa.types import Command, LaserScan, Odometry, PersonMeasurement

NANOSECONDS = 1_000_000_000


def stamp_to_seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` (``sec``, ``nanosec``) as seconds (float).

    Parameters
    ----------
    stamp : object
        Anything with integer attributes ``sec`` and ``nanosec``.

    Returns
    -------
    float
        ``sec + nanosec * 1e-9``, s.
    """
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def seconds_to_stamp(t: float) -> tuple[int, int]:
    """Split a time in seconds into ``(sec, nanosec)`` with ``0 <= nanosec < 1e9``.

    The inverse of :func:`stamp_to_seconds` up to 1 ns (floor on the seconds, so negative times
    keep a non-negative ``nanosec`` as ``builtin_interfaces/Time`` requires).
    """
    ns = round(float(t) * NANOSECONDS)
    sec, nanosec = divmod(ns, NANOSECONDS)
    return int(sec), int(nanosec)


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rotation about +z) of the quaternion ``(x, y, z, w)``, rad in ``(-pi, pi]``.

    The z-y-x Euler yaw of the rotation matrix ``R(q)``::

        yaw = atan2(R[1, 0], R[0, 0])
            = atan2(2 (w z + x y), w^2 + x^2 - y^2 - z^2)

    Written with the squared terms (not ``1 - 2 (y^2 + z^2)``) it is invariant to the scale of
    ``q``, so a slightly non-unit quaternion from a filter gives the right angle. A zero or
    non-finite quaternion has no rotation: the result is NaN (the follower's watchdog then stops).
    """
    x, y, z, w = float(x), float(y), float(z), float(w)
    n2 = x * x + y * y + z * z + w * w
    if not (math.isfinite(n2) and n2 > 0.0):
        return math.nan
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w) = (0, 0, sin(yaw / 2), cos(yaw / 2))`` of a planar yaw."""
    half = 0.5 * float(yaw)
    return 0.0, 0.0, math.sin(half), math.cos(half)


def laserscan_to_scan(msg: Any) -> LaserScan:
    """A ``sensor_msgs/LaserScan`` as :class:`rldwa.types.LaserScan`.

    Parameters
    ----------
    msg : object
        With ``header.stamp``, ``angle_min``, ``angle_increment`` (rad), ``range_min``,
        ``range_max`` (m) and ``ranges`` (sequence of N floats, m; any of list, ``array.array`` or
        ndarray).

    Returns
    -------
    LaserScan
        ``ranges`` as a float64 array of shape (N,) (a copy: the message buffer may be reused);
        ``stamp`` from the header, s. Beams are in the laser frame, assumed to coincide with the
        robot base frame.
    """
    ranges = np.array(msg.ranges, dtype=float).reshape(-1)
    return LaserScan(
        ranges,
        float(msg.angle_min),
        float(msg.angle_increment),
        float(msg.range_min),
        float(msg.range_max),
        stamp_to_seconds(msg.header.stamp),
    )


def odometry_to_odom(msg: Any) -> Odometry:
    """A ``nav_msgs/Odometry`` as :class:`rldwa.types.Odometry`.

    Position ``pose.pose.position.(x, y)`` (m), yaw from ``pose.pose.orientation`` by
    :func:`quaternion_to_yaw`, body-frame twist ``twist.twist.linear.(x, y)`` (m/s) and
    ``twist.twist.angular.z`` (rad/s), ``stamp`` from the header (s).
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    lin = msg.twist.twist.linear
    ang = msg.twist.twist.angular
    return Odometry(
        float(p.x),
        float(p.y),
        quaternion_to_yaw(q.x, q.y, q.z, q.w),
        float(lin.x),
        float(lin.y),
        float(ang.z),
        stamp_to_seconds(msg.header.stamp),
    )


def point_to_person(msg: Any, track_id: int = -1) -> PersonMeasurement:
    """A ``geometry_msgs/PointStamped`` (odom frame) as :class:`rldwa.types.PersonMeasurement`."""
    return PersonMeasurement(
        float(msg.point.x), float(msg.point.y), stamp_to_seconds(msg.header.stamp), int(track_id)
    )


def command_to_twist_fields(cmd: Command) -> dict[str, float]:
    """The ``geometry_msgs/Twist`` fields of a command, keyed by dotted field name.

    Returns ``{"linear.x": vx, "linear.y": vy, "linear.z": 0, "angular.x": 0, "angular.y": 0,
    "angular.z": omega}`` (m/s, rad/s). A command with any non-finite component becomes all
    zeros: a robot must never receive NaN.
    """
    vals = (float(cmd[0]), float(cmd[1]), float(cmd[2]))
    if not all(math.isfinite(v) for v in vals):
        vals = (0.0, 0.0, 0.0)
    vx, vy, omega = vals
    return {
        "linear.x": vx,
        "linear.y": vy,
        "linear.z": 0.0,
        "angular.x": 0.0,
        "angular.y": 0.0,
        "angular.z": omega,
    }


def fill_twist(msg: Any, cmd: Command) -> Any:
    """Write :func:`command_to_twist_fields` into a Twist-like ``msg`` in place and return it."""
    for name, value in command_to_twist_fields(cmd).items():
        part, axis = name.split(".")
        setattr(getattr(msg, part), axis, value)
    return msg
