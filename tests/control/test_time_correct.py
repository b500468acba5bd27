"""Time-correct placement: a detection is placed with the pose at its capture stamp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rldwa.control.pose_history import PoseHistory, place
from rldwa.control.target import PersonTracker, los_rate
from rldwa.types import Odometry, PersonMeasurement

OMEGA = 1.5      # rad/s: the robot spins in place
LATENCY = 0.12   # s
PERSON = (2.0, 1.0)


def _pose(t: float) -> tuple[float, float, float]:
    return (0.3 * t, 0.0, math.remainder(OMEGA * t, 2 * math.pi))


def _seen_from(pose, p=PERSON) -> tuple[float, float]:
    dx, dy = p[0] - pose[0], p[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return c * dx + s * dy, -s * dx + c * dy


def _run(sync: str) -> list[float]:
    tr = PersonTracker(sync)
    errs = []
    for k in range(200):
        t = 0.05 * k
        x, y, th = _pose(t)
        z = None
        if t >= LATENCY:
            tc = t - LATENCY
            bx, by = _seen_from(_pose(tc))
            z = PersonMeasurement(bx, by, tc, 1, "base")
        tr.observe(Odometry(x, y, th, 0.3, 0.0, OMEGA, t), z)
        est = tr.estimate(t)
        if est is not None and t > 2.0:
            errs.append(math.hypot(est.x - PERSON[0], est.y - PERSON[1]))
    return errs


def test_capture_time_placement_holds_a_still_person_while_the_robot_turns():
    capture, latest = _run("capture"), _run("latest")
    assert max(capture) < 0.01          # interpolated odometry: a few mm
    # with the latest pose the point is rotated by omega * latency (0.18 rad at 1-2 m)
    assert np.mean(latest) > 0.1


def test_pose_history_interpolates_across_the_angle_wrap():
    h = PoseHistory()
    h.add(Odometry(0.0, 0.0, math.pi - 0.05, stamp=0.0))
    h.add(Odometry(1.0, 2.0, -math.pi + 0.05, stamp=0.1))
    x, y, th = h.lookup(0.05)
    assert (x, y) == pytest.approx((0.5, 1.0))
    assert abs(math.remainder(th - math.pi, 2 * math.pi)) < 1e-9
    assert h.lookup(-1.0)[0] == 0.0 and h.lookup(5.0)[0] == 1.0   # clamped at the ends
    assert PoseHistory().lookup(0.0) is None


def test_pose_history_forgets_old_poses_and_ignores_bad_ones():
    h = PoseHistory(horizon=1.0)
    for k in range(100):
        h.add(Odometry(float(k), 0.0, 0.0, stamp=0.05 * k))
    h.add(Odometry(float("nan"), 0.0, 0.0, stamp=10.0))
    h.add(Odometry(0.0, 0.0, 0.0, stamp=0.0))  # older than the newest: ignored
    assert len(h) <= 22
    assert h.lookup(4.95)[0] == 99.0


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-math.pi, math.pi),
       st.floats(-5, 5), st.floats(-5, 5))
def test_place_inverts_the_robot_frame(x, y, th, bx, by):
    z = place(PersonMeasurement(bx, by, 0.0, 3, "base"), (x, y, th))
    assert z.frame == "map" and z.track_id == 3
    assert _seen_from((x, y, th), (z.x, z.y)) == pytest.approx((bx, by), abs=1e-9)
    m = PersonMeasurement(1.0, 2.0, 0.0)
    assert place(m, (x, y, th)) is m


def test_los_rate_of_a_person_crossing_in_front():
    from rldwa.control.target import TargetEstimate

    est = TargetEstimate(2.0, 0.0, 0.0, 0.5, 0.0)   # 2 m ahead, walking left at 0.5 m/s
    assert los_rate(est, Odometry(0.0, 0.0, 0.0)) == pytest.approx(0.25)
    assert los_rate(est, Odometry(0.0, 0.0, 0.0, vy=0.5)) == pytest.approx(0.0)


def test_estimator_ignores_an_isolated_jump_and_follows_a_confirmed_one():
    from rldwa.control.target import TargetEstimator

    est = TargetEstimator()
    for k in range(10):
        est.update(PersonMeasurement(1.0, 0.0, 0.05 * k))
    est.update(PersonMeasurement(4.0, 3.0, 0.5))        # a false detection far away
    assert est.estimate(0.5).x == pytest.approx(1.0)
    est.update(PersonMeasurement(1.0, 0.0, 0.55))
    est.update(PersonMeasurement(4.0, 3.0, 0.6))        # the person really is there now...
    est.update(PersonMeasurement(4.05, 3.0, 0.65))      # ...and the next frame agrees
    assert est.estimate(0.65).x == pytest.approx(4.05)


def test_placement_yaw_is_the_rotation_the_latest_pose_placement_missed():
    """Spinning at 1.5 rad/s with 0.12 s latency: latest-pose placement misses 0.18 rad of
    rotation, and the bearing it gives is off by just that; capture placement misses none."""
    from rldwa.geometry import bearing_error

    trackers = {s: PersonTracker(s) for s in ("capture", "latest")}
    diffs, yaws = [], []
    for k in range(120):
        t = 0.05 * k
        pose = _pose(t)
        z = None
        if t >= LATENCY:
            bx, by = _seen_from(_pose(t - LATENCY))
            z = PersonMeasurement(bx, by, t - LATENCY, 1, "base")
        for tr in trackers.values():
            tr.observe(Odometry(*pose, 0.3, 0.0, OMEGA, t), z)
        if t > 2.0:
            seen = {s: bearing_error(pose, tr.estimate(t)[:2]) for s, tr in trackers.items()}
            diffs.append(math.remainder(seen["latest"] - seen["capture"], 2 * math.pi))
            yaws.append(trackers["latest"].placement_yaw)
            assert trackers["capture"].placement_yaw == 0.0
    assert np.mean(yaws) == pytest.approx(OMEGA * LATENCY, abs=1e-6)
    # the filter mixes measurements placed with the same error: the bearing is off by it too
    assert np.mean(diffs) == pytest.approx(OMEGA * LATENCY, abs=0.03)
    trackers["latest"].reset()
    assert trackers["latest"].placement_yaw == 0.0


def _corrected_run(use_local: bool, jumps: list[tuple[float, float, float]]):
    """A robot driving sideways at 0.6 m/s past a still person, its map pose corrected in
    steps by a localiser (``jumps``: (time s, dy m, dtheta rad)); the odometry is exact."""
    tr = PersonTracker("capture")
    person = (3.0, 1.0)
    speeds = []
    for k in range(120):  # 30 Hz, 4 s
        t = k / 30.0
        local = (0.0, -0.6 * t, 0.0)
        dy = sum(j[1] for j in jumps if j[0] <= t)
        dth = sum(j[2] for j in jumps if j[0] <= t)
        c, s = math.cos(dth), math.sin(dth)
        m = (c * local[0] - s * local[1], s * local[0] + c * local[1] + dy, dth)
        z = PersonMeasurement(*_seen_from(local, person), t, 1, "base")
        odom = Odometry(*m, 0.0, -0.6, 0.0, t)
        tr.observe(odom, z, local=Odometry(*local, 0.0, -0.6, 0.0, t) if use_local else None)
        est = tr.estimate(t)
        if t > 1.0:
            speeds.append(math.hypot(est.vx, est.vy))
            # the robot -> person geometry is what was measured, in either frame
            assert abs(bearing_of(est, m) - bearing_of(person, local)) < 0.02
    return speeds


def bearing_of(p, pose) -> float:
    x, y = (p.x, p.y) if hasattr(p, "x") else p
    return math.remainder(math.atan2(y - pose[1], x - pose[0]) - pose[2], 2 * math.pi)


@pytest.mark.parametrize("jumps", [[(1.5, -0.034, 0.0), (2.5, 0.03, 0.0)],
                                   [(1.5, 0.0, 0.02), (2.0, 0.05, -0.03)]])
def test_a_localiser_correction_is_not_taken_for_the_persons_motion(jumps):
    """h1-corridor-turn-back seed 19 (``real``): a 3.4 cm correction of the map pose while the
    robot stepped aside became 0.15 m/s of person velocity when filtered in the map frame.
    Filtered in the continuous odometry frame, a still person stays still."""
    assert max(_corrected_run(True, jumps)) < 0.01
    assert max(_corrected_run(False, jumps)) > 0.05  # what the map frame made of it
