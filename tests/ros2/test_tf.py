"""The planar TF buffer, scans re-centred on the base, REP 117 ranges through the follower."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rldwa.geometry import Pose2D
from rldwa.ros2.core import FollowerCore, FrameNames
from rldwa.ros2.frames import scan_to_base
from rldwa.ros2.node import extent_grid, make_follower
from rldwa.ros2.tf import StampedTransform, TfBuffer, TransformError
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement

finite = st.floats(-5.0, 5.0, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)


def _tf(parent: str, child: str, t: float, x: float, y: float, th: float) -> StampedTransform:
    return StampedTransform(parent, child, t, Pose2D(x, y, th))


def test_lookup_composes_the_chain_and_inverts() -> None:
    buf = TfBuffer()
    buf.set_transform(_tf("map", "odom", 0.0, 1.0, 0.0, math.pi / 2), static=True)
    buf.set_transform(_tf("odom", "base_link", 0.0, 2.0, 0.0, 0.0))
    buf.set_transform(_tf("/base_link", "/laser", 0.0, -0.1, 0.0, math.pi), static=True)
    p = buf.lookup("map", "laser", 0.0)
    # laser at (1.9, 0) in odom, facing -x; odom rotated +90 deg at (1, 0) in map
    assert (p.x, p.y) == pytest.approx((1.0, 1.9)) and p.theta == pytest.approx(-math.pi / 2)
    q = buf.lookup("laser", "map", 0.0)
    ident = p.compose(q)
    assert (ident.x, ident.y, ident.theta) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    with pytest.raises(TransformError, match="no transform from camera to map"):
        buf.lookup("map", "camera", 0.0)


def test_interpolation_and_extrapolation() -> None:
    buf = TfBuffer()
    buf.set_transform(_tf("odom", "base", 1.0, 0.0, 0.0, math.pi - 0.1))
    buf.set_transform(_tf("odom", "base", 2.0, 1.0, 2.0, -math.pi + 0.1))  # across +-pi
    p = buf.lookup("odom", "base", 1.25)
    assert (p.x, p.y) == pytest.approx((0.25, 0.5))
    assert abs(abs(p.theta) - (math.pi - 0.05)) < 1e-9  # the short arc, not through 0
    with pytest.raises(TransformError, match="future"):
        buf.lookup("odom", "base", 2.5)
    with pytest.raises(TransformError, match="past"):
        buf.lookup("odom", "base", 0.5)
    buf.tolerance = 0.6
    assert buf.lookup("odom", "base", 2.5).x == 1.0


def test_history_is_bounded_by_cache_time() -> None:
    buf = TfBuffer(cache_time=1.0)
    for k in range(1000):
        buf.set_transform(_tf("odom", "base", k * 0.01, k * 0.01, 0.0, 0.0))
    with pytest.raises(TransformError, match="past"):
        buf.lookup("odom", "base", 8.0)
    assert buf.lookup("odom", "base", 9.5).x == pytest.approx(9.5)


@settings(max_examples=40, deadline=None)
@given(x=finite, y=finite, th=angle, n=st.integers(8, 400))
def test_scan_to_base_puts_points_where_the_transform_says(x, y, th, n) -> None:
    assume(max(abs(x), abs(y), abs(th)) > 1e-6)  # the identity returns the scan itself
    rng = np.random.default_rng(n)
    r = rng.uniform(0.2, 6.0, n)
    scan = LaserScan(r, -math.pi, 2 * math.pi / n, 0.1, 8.0, 3.0)
    laser = Pose2D(x, y, th)
    out = scan_to_base(scan, laser)
    want = laser.transform_points(scan.points())
    got = out.points()
    assert out.stamp == 3.0 and len(got) <= len(want)
    # every true point has a virtual beam within half a bin of its bearing, no farther away
    half = 0.5 * out.angle_increment
    for px, py in want:
        d = math.hypot(px, py)
        b = math.atan2(py, px)
        dist = np.hypot(got[:, 0] - px, got[:, 1] - py)
        assert dist.min() <= d * 2 * math.sin(half) + 1e-9 or np.any(
            np.hypot(got[:, 0], got[:, 1]) < d - 1e-9)
        k = int(np.floor((b + math.pi) / out.angle_increment)) % len(out.ranges)
        assert out.ranges[k] <= d + 1e-9


def test_scan_to_base_identity_is_the_same_scan() -> None:
    scan = LaserScan(np.array([1.0, np.inf, -np.inf, np.nan]), 0.0, 0.1, 0.1, 5.0, 1.0)
    assert scan_to_base(scan, Pose2D(0.0, 0.0, 0.0)) is scan


def test_scan_to_base_rep117() -> None:
    r = np.full(360, np.inf)
    r[:10] = -np.inf      # too close, near bearing -pi (behind)
    r[180:190] = np.nan   # invalid, ahead
    scan = LaserScan(r, -math.pi, 2 * math.pi / 360, 0.2, 10.0, 0.0)
    out = scan_to_base(scan, Pose2D(-0.1, 0.0, 0.0))
    pts = out.points()
    # the -inf beams became obstacles 0.2 m behind the scanner, 0.3 m behind the base
    assert len(pts) >= 1 and np.all(pts[:, 0] < -0.25)
    # at 0.2 m from the scanner, within half a bin of bearing from the base
    assert np.hypot(pts[:, 0] + 0.1, pts[:, 1]).max() == pytest.approx(0.2, abs=0.3 * math.pi
                                                                       / len(out.ranges))
    ahead = (out.angles > math.radians(0.5)) & (out.angles < math.radians(8.5))  # beams 180-189
    assert ahead.sum() > 20 and np.isnan(out.ranges[ahead]).all()  # no information there
    assert np.isposinf(out.ranges).sum() > 300       # the rest is clear


# ---------------------------------------------------------------------- REP 117, follower
def _core() -> FollowerCore:
    return FollowerCore(make_follower(extent_grid(np.zeros((1, 2)), margin=6.0), "omni-p"))


def _run(ranges: np.ndarray, person=(3.0, 0.0), ticks: int = 20):
    core = _core()
    out = None
    for k in range(ticks):
        t = 0.05 * k
        o = out.command if out is not None else STOP
        core.on_odom(Odometry(0.0, 0.0, 0.0, o.vx, o.vy, o.omega, stamp=t))
        core.on_scan(LaserScan(ranges, -math.pi, 2 * math.pi / len(ranges), 0.15, 12.0, t))
        core.on_person(PersonMeasurement(*person, t))
        out = core.tick(t)
    return out


def test_all_plus_inf_scan_is_clear_and_the_robot_drives() -> None:
    out = _run(np.full(360, np.inf))
    assert out.mode == "follow" and out.reason == ""
    assert out.command.vx > 0.2


def test_minus_inf_ahead_is_an_obstacle_at_range_min() -> None:
    clear = _run(np.full(360, np.inf)).command
    r = np.full(360, np.inf)
    r[170:191] = -np.inf  # the front beams: something closer than 0.15 m
    blocked = _run(r).command
    assert clear.vx > 0.2 and blocked.vx <= 0.0 + 1e-9


def test_nan_scan_stops_with_a_reason() -> None:
    out = _run(np.full(360, np.nan), ticks=3)
    assert out.command == STOP and out.mode == "stop" and "no usable beam" in out.reason


def test_core_places_a_base_link_person_with_the_pose_at_its_stamp() -> None:
    core = FollowerCore(make_follower(extent_grid(np.zeros((1, 2)), margin=6.0), "omni-p"),
                        frames=FrameNames("odom", "", ""))
    scan = LaserScan(np.full(360, np.inf), -math.pi, 2 * math.pi / 360, 0.15, 12.0, 0.0)
    for k in range(5):  # the robot turns +90 deg over 0.2 s
        core.on_odom(Odometry(0.0, 0.0, k * math.pi / 8, stamp=0.05 * k), "odom", "base_link")
    core.on_scan(scan._replace(stamp=0.2), "base_link")
    core.on_person(PersonMeasurement(2.0, 0.0, 0.1), "base_link")  # seen at 45 deg
    out = core.tick(0.2)
    assert out.target is not None
    assert (out.target.x, out.target.y) == pytest.approx((math.sqrt(2), math.sqrt(2)), abs=0.05)
    core.on_person(PersonMeasurement(1.0, 0.0, 0.2), "camera")  # a frame TF does not know
    for k in range(10):
        core.on_odom(Odometry(0.0, 0.0, math.pi / 2, stamp=0.25 + 0.05 * k), "odom", "base_link")
        core.on_scan(scan._replace(stamp=0.25 + 0.05 * k), "base_link")
        core.tick(0.25 + 0.05 * k)
    assert core.dropped["person: no transform camera -> odom"] == 1
