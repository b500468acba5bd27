"""ROS message <-> rldwa record conversions (duck-typed: plain objects and rosbags dataclasses)."""

from __future__ import annotations

import array
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.geometry import wrap_angle
from rldwa.ros2.convert import (
    command_to_twist_fields,
    fill_twist,
    laserscan_to_scan,
    odometry_to_odom,
    point_to_person,
    quaternion_to_yaw,
    seconds_to_stamp,
    stamp_to_seconds,
    yaw_to_quaternion,
)
from rldwa.types import Command, LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid

finite = st.floats(-1e3, 1e3, allow_nan=False)
yaws = st.floats(-math.pi, math.pi, allow_nan=False)


def _stamp(t: float) -> NS:
    sec, nsec = seconds_to_stamp(t)
    return NS(sec=sec, nanosec=nsec)


def _odom_msg(x, y, q, vx=0.0, vy=0.0, wz=0.0, t=1.0) -> NS:
    return NS(
        header=NS(stamp=_stamp(t), frame_id="odom"),
        pose=NS(pose=NS(position=NS(x=x, y=y, z=0.0),
                        orientation=NS(x=q[0], y=q[1], z=q[2], w=q[3]))),
        twist=NS(twist=NS(linear=NS(x=vx, y=vy, z=0.0), angular=NS(x=0.0, y=0.0, z=wz))),
    )


@given(yaws, st.floats(1e-3, 1e3), st.sampled_from([1.0, -1.0]))
def test_yaw_round_trip_through_quaternion(yaw: float, scale: float, sign: float) -> None:
    q = yaw_to_quaternion(yaw)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    # any non-zero multiple of q (including -q, the same rotation) gives the same yaw
    back = quaternion_to_yaw(*(sign * scale * c for c in q))
    assert abs(wrap_angle(back - yaw)) < 1e-9


@given(yaws, st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_yaw_of_a_tilted_quaternion_is_the_heading_of_its_x_axis(yaw, roll, pitch) -> None:
    # q = Rz(yaw) Ry(pitch) Rx(roll); yaw of the rotated x axis projected on the floor
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    q = (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)
    assert abs(wrap_angle(quaternion_to_yaw(*q) - yaw)) < 1e-9


@given(st.integers(0, 3), st.sampled_from([math.nan, math.inf, -math.inf]), yaws)
def test_non_finite_quaternion_gives_nan_yaw(i: int, bad: float, yaw: float) -> None:
    q = list(yaw_to_quaternion(yaw))
    q[i] = bad
    assert math.isnan(quaternion_to_yaw(*q))


def test_zero_quaternion_gives_nan_yaw() -> None:
    assert math.isnan(quaternion_to_yaw(0.0, 0.0, 0.0, 0.0))


def test_nan_quaternion_makes_the_follower_stop() -> None:
    odom = odometry_to_odom(_odom_msg(1.0, 1.0, (math.nan, 0.0, 0.0, 1.0), t=1.0))
    assert math.isnan(odom.theta)
    grid = OccupancyGrid.empty((6.0, 6.0), unknown_is_obstacle=False)
    f = PersonFollower(grid, Config(), "omni")
    scan = LaserScan(np.full(360, 5.0), -math.pi, 2 * math.pi / 360, 0.15, 12.0, 1.0)
    out = f.step(FollowerInput(1.0, odom, scan, None))
    assert out.mode == "stop" and out.command == (0.0, 0.0, 0.0)
    assert "not finite" in out.reason


@given(st.floats(0.0, 2e9, allow_nan=False))
def test_stamp_round_trip(t: float) -> None:
    sec, nsec = seconds_to_stamp(t)
    assert 0 <= nsec < 1_000_000_000
    assert abs(stamp_to_seconds(NS(sec=sec, nanosec=nsec)) - t) <= 1e-9 + 1e-15 * t


def test_negative_time_keeps_nanosec_non_negative() -> None:
    assert seconds_to_stamp(-0.25) == (-1, 750_000_000)


@settings(max_examples=50)
@given(st.lists(st.one_of(st.floats(0.0, 20.0), st.just(math.nan), st.just(math.inf)),
                min_size=1, max_size=400),
       st.floats(-math.pi, 0.0), st.floats(1e-3, 0.1), st.floats(0.0, 100.0))
def test_laserscan_fields_and_copy(ranges, angle_min, inc, t) -> None:
    buf = array.array("f", ranges)  # rclpy hands float32 array.array
    msg = NS(header=NS(stamp=_stamp(t), frame_id="laser"), angle_min=angle_min,
             angle_increment=inc, range_min=0.15, range_max=12.0, ranges=buf)
    scan = laserscan_to_scan(msg)
    assert scan.ranges.dtype == np.float64 and scan.ranges.shape == (len(ranges),)
    np.testing.assert_array_equal(scan.ranges, np.array(buf, dtype=np.float32).astype(float))
    assert scan.angle_min == pytest.approx(angle_min) and scan.angle_increment == pytest.approx(inc)
    assert scan.stamp == pytest.approx(t, abs=1e-6)
    expected = [math.isfinite(r) and 0.15 <= float(np.float32(r)) <= 12.0 for r in ranges]
    np.testing.assert_array_equal(scan.valid_mask(), expected)
    buf[0] = 3.0  # the message buffer may be reused by the middleware
    assert scan.ranges[0] != 3.0 or float(np.float32(ranges[0])) == 3.0


@given(finite, finite, yaws, finite, finite, finite)
def test_odometry_fields(x, y, yaw, vx, vy, wz) -> None:
    odom = odometry_to_odom(_odom_msg(x, y, yaw_to_quaternion(yaw), vx, vy, wz, t=12.5))
    assert (odom.x, odom.y, odom.vx, odom.vy, odom.omega) == (x, y, vx, vy, wz)
    assert abs(wrap_angle(odom.theta - yaw)) < 1e-9
    assert odom.stamp == 12.5


def test_point_to_person() -> None:
    p = point_to_person(NS(header=NS(stamp=NS(sec=3, nanosec=500_000_000)),
                           point=NS(x=1.5, y=-2.0, z=0.9)), track_id=4)
    assert p == (1.5, -2.0, 3.5, 4, "map")  # odom-frame point: placed as it is


@given(finite, finite, finite)
def test_twist_fields_and_fill(vx, vy, wz) -> None:
    f = command_to_twist_fields(Command(vx, vy, wz))
    assert f == {"linear.x": vx, "linear.y": vy, "linear.z": 0.0,
                 "angular.x": 0.0, "angular.y": 0.0, "angular.z": wz}
    msg = NS(linear=NS(x=9.0, y=9.0, z=9.0), angular=NS(x=9.0, y=9.0, z=9.0))
    fill_twist(msg, Command(vx, vy, wz))
    assert (msg.linear.x, msg.linear.y, msg.linear.z) == (vx, vy, 0.0)
    assert (msg.angular.x, msg.angular.y, msg.angular.z) == (0.0, 0.0, wz)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_command_becomes_zero_twist(bad: float) -> None:
    assert set(command_to_twist_fields(Command(0.3, bad, 0.2)).values()) == {0.0}


def test_rosbags_dataclasses_convert_after_a_cdr_round_trip() -> None:
    pytest.importorskip("rosbags")
    from _rosbag_tools import odom_msg, scan_msg
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    o = Odometry(1.25, -0.5, 2.5, 0.3, -0.1, 0.7, 42.125)
    raw = ts.serialize_cdr(odom_msg(ts, o), "nav_msgs/msg/Odometry")
    back = odometry_to_odom(ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry"))
    assert back[:2] == o[:2] and back[3:] == o[3:]
    assert abs(wrap_angle(back.theta - o.theta)) < 1e-12
    s = LaserScan(np.linspace(0.2, 11.0, 360), -math.pi, 2 * math.pi / 360, 0.15, 12.0, 7.0)
    raw = ts.serialize_cdr(scan_msg(ts, s), "sensor_msgs/msg/LaserScan")
    sb = laserscan_to_scan(ts.deserialize_cdr(raw, "sensor_msgs/msg/LaserScan"))
    np.testing.assert_allclose(sb.ranges, s.ranges, rtol=1e-6)  # float32 on the wire
    assert sb.stamp == 7.0 and sb.range_max == 12.0
