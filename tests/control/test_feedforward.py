"""The feedforward line-of-sight rate: the whole rate when the placement is time-correct, the
robot's own part otherwise; the follower hands it to the heading controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.heading import HeadingInput
from rldwa.control.target import PersonTracker, TargetEstimate, feedforward_rate, los_rate
from rldwa.eval.sweep import set_key
from rldwa.types import LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid


def test_sign_and_magnitude_on_a_hand_made_geometry() -> None:
    """Person 2 m ahead walking left at 0.4 m/s, robot sliding left at 0.2 m/s: the bearing
    turns left at (2 * 0.4) / 4 = 0.2 rad/s from the person, -(2 * 0.2) / 4 = -0.1 from the
    robot. The robot faces +y here (its vx is the map's +y)."""
    est = TargetEstimate(0.0, 2.0, -0.4, 0.0, 0.05)  # ahead along +y, walking toward -x: left
    odom = Odometry(0.0, 0.0, math.pi / 2, 0.0, 0.2, 0.0)  # vy (left in the robot) = map -x
    assert feedforward_rate(est, odom, True) == pytest.approx(0.2 - 0.1)
    assert feedforward_rate(est, odom, True) == los_rate(est, odom)
    assert feedforward_rate(est, odom, False) == pytest.approx(-0.1)  # the robot's part only
    # the robot's part ignores the estimate's velocity whatever it is
    fast = est._replace(vx=3.0, vy=-1.0)
    assert feedforward_rate(fast, odom, False) == feedforward_rate(est, odom, False)
    # the mirror image (y -> -y): the rate changes sign
    m_est = TargetEstimate(0.0, -2.0, -0.4, 0.0, 0.05)
    m_odom = Odometry(0.0, 0.0, -math.pi / 2, 0.0, -0.2, 0.0)
    for tc in (True, False):
        assert feedforward_rate(m_est, m_odom, tc) == pytest.approx(-feedforward_rate(est, odom,
                                                                                       tc))
    # too close to tell a direction: 0
    assert feedforward_rate(TargetEstimate(0.05, 0.0, 1.0, 1.0, 0.0), odom, True) == 0.0


def test_the_tracker_says_whether_the_newest_placement_was_time_correct() -> None:
    odom = Odometry(0.0, 0.0, 0.0, stamp=1.0)
    base = PersonMeasurement(2.0, 0.0, 1.0, 1, "base")
    cap, lat = PersonTracker("capture"), PersonTracker("latest")
    for tr in (cap, lat):
        tr.observe(Odometry(0.0, 0.0, 0.0, stamp=0.9), None)
        tr.observe(odom, base)
    assert cap.time_correct and not lat.time_correct
    lat.observe(odom._replace(stamp=1.05), PersonMeasurement(2.0, 0.0, 1.05))  # map frame
    assert lat.time_correct  # placed by its source
    lat.observe(odom._replace(stamp=1.1), base._replace(stamp=1.1))
    assert not lat.time_correct
    lat.reset()
    assert lat.time_correct and lat.placement_yaw == 0.0


W, V, LATENCY, PERSON = 2.0, 0.3, 0.12, (2.0, 1.0)


def _pose(t: float) -> tuple[float, float, float]:
    """Driving along +x, turning at 1.5 sin(W t) rad/s."""
    return (V * t, 0.0, math.remainder(1.5 / W * (1.0 - math.cos(W * t)), 2 * math.pi))


def _rates(sync: str) -> tuple[list[float], list[float], list[float]]:
    """A still person, a robot that drives and turns back and forth (up to 1.5 rad/s): per
    step after 2 s the true line-of-sight rate, the estimate's whole rate and
    :func:`feedforward_rate`. Placed with the latest pose, the estimate is rotated about the
    robot by what it turned during the latency, which changes with the yaw rate: that change
    is in the estimate's velocity."""
    tr = PersonTracker(sync)
    true, whole, ff = [], [], []
    for k in range(200):
        t = 0.05 * k
        x, y, th = _pose(t)
        z = None
        if t >= LATENCY:
            px, py, pth = _pose(t - LATENCY)
            dx, dy = PERSON[0] - px, PERSON[1] - py
            c, s = math.cos(pth), math.sin(pth)
            z = PersonMeasurement(c * dx + s * dy, -s * dx + c * dy, t - LATENCY, 1, "base")
        c, s = math.cos(th), math.sin(th)
        odom = Odometry(x, y, th, V * c, -V * s, 1.5 * math.sin(W * t), t)  # map v (V, 0)
        tr.observe(odom, z)
        est = tr.estimate(t)
        if est is not None and t > 2.0:
            true.append(los_rate(TargetEstimate(*PERSON, 0.0, 0.0, 0.0), odom))
            whole.append(los_rate(est, odom))
            ff.append(feedforward_rate(est, odom, tr.time_correct))
    return true, whole, ff


def test_the_robot_only_rate_is_immune_to_the_latest_pose_placement() -> None:
    true, whole, ff = (np.array(a) for a in _rates("latest"))
    # placed with the latest pose, the estimate circles with the robot: its velocity is wrong
    assert np.mean(np.abs(whole - true)) > 0.1
    assert np.mean(np.abs(ff - true)) < 0.2 * np.mean(np.abs(whole - true))
    true, whole, ff = (np.array(a) for a in _rates("capture"))
    np.testing.assert_array_equal(ff, whole)  # time-correct: the whole rate, and it is right
    assert np.mean(np.abs(ff - true)) < 0.05


class _Recorder:
    def __init__(self) -> None:
        self.inputs: list[HeadingInput] = []

    def reset(self) -> None:
        pass

    def __call__(self, inp: HeadingInput) -> float:
        self.inputs.append(inp)
        return 0.0


@pytest.mark.parametrize("sync", ["capture", "latest"])
def test_the_follower_feeds_the_rate_as_the_tracker_placed(sync: str) -> None:
    grid = OccupancyGrid.empty((8.0, 6.0), 0.05)
    rec = _Recorder()
    cfg = set_key(Config(), "perception.sync", sync)
    f = PersonFollower(grid, cfg, "omni", heading=rec)
    scan = LaserScan(np.full(360, 3.0), -math.pi, 2 * math.pi / 360, 0.15, 12.0)
    for k in range(30):
        t = 0.05 * k
        x = 2.0 + 0.3 * t
        odom = Odometry(x, 3.0, 0.1 * t, 0.3, 0.1, 0.1, t)
        tc = t - 0.1
        person = None
        if tc >= 0:  # a person walking along +y, seen from the pose at the capture stamp
            px, py, pth = 2.0 + 0.3 * tc, 3.0, 0.1 * tc
            dx, dy = 5.0 - px, 2.0 + 0.5 * tc - py
            c, s = math.cos(pth), math.sin(pth)
            person = PersonMeasurement(c * dx + s * dy, -s * dx + c * dy, tc, 1, "base")
        f.step(FollowerInput(t, odom, scan._replace(stamp=t), person))
    seen = [i for i in rec.inputs if i.los_rate != 0.0]
    assert len(seen) > 20
    if sync == "capture":
        assert all(i.ff_rate == i.los_rate for i in seen)
    else:
        # once the estimate has a velocity, it is not fed forward
        assert seen[-1].ff_rate != pytest.approx(seen[-1].los_rate, abs=1e-3)
        est = f.tracker.estimate(0.05 * 29)
        odom = Odometry(2.0 + 0.3 * 1.45, 3.0, 0.145, 0.3, 0.1, 0.1, 1.45)
        assert seen[-1].ff_rate == pytest.approx(feedforward_rate(est, odom, False))
