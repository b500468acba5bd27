"""PersonFollower: safety watchdog, search behaviour, closed-loop following."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.target import TargetEstimator
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid


def _scan(t: float, r: float = 3.0) -> LaserScan:
    n = 360
    return LaserScan(np.full(n, r), -math.pi, 2 * math.pi / n, 0.15, 12.0, t)


@pytest.fixture
def room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0))]:
        g.add_wall(a, b, 0.1)
    return g


def _inp(t: float, person: tuple[float, float] | None, pose=(2.0, 3.0, 0.0)) -> FollowerInput:
    odom = Odometry(*pose, stamp=t)
    meas = None if person is None else PersonMeasurement(person[0], person[1], t)
    return FollowerInput(t, odom, _scan(t), meas)


def test_follows_a_visible_person_and_turns_toward_them(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    out = f.step(_inp(0.0, (5.0, 4.0)))
    assert out.mode == "follow"
    assert out.command.vx > 0.0  # toward the person, who is ahead and to the left
    assert out.command.omega > 0.0


def test_stale_missing_or_nan_inputs_stop(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    stale = Config().follow.stale_timeout
    cases = [
        FollowerInput(1.0, None, _scan(1.0), None),
        FollowerInput(1.0, Odometry(2.0, 3.0, 0.0, stamp=1.0), None, None),
        FollowerInput(5.0, Odometry(2.0, 3.0, 0.0, stamp=5.0 - 2 * stale), _scan(5.0), None),
        FollowerInput(5.0, Odometry(2.0, 3.0, 0.0, stamp=5.0), _scan(5.0 - 2 * stale), None),
        FollowerInput(1.0, Odometry(float("nan"), 3.0, 0.0, stamp=1.0), _scan(1.0), None),
        FollowerInput(float("nan"), Odometry(2.0, 3.0, 0.0), _scan(0.0), None),
    ]
    for inp in cases:
        f.step(_inp(inp.time if math.isfinite(inp.time) else 0.0, (5.0, 3.0)))
        out = f.step(inp)
        assert out.command == STOP and out.mode == "stop" and out.reason


def test_search_at_the_last_seen_place_rotates_toward_last_side(room: OccupancyGrid) -> None:
    cfg = Config()
    f = PersonFollower(room, cfg, "omni")
    f.step(_inp(0.0, (2.3, 3.8)))  # seen to the left, within the truncate distance
    t = cfg.follow.detection_timeout + 0.1
    out = f.step(_inp(t, None))
    assert out.mode == "search"
    assert out.command.vx == 0.0 and out.command.vy == 0.0
    assert out.command.omega == pytest.approx(cfg.follow.search_omega)
    f.reset()
    f.step(_inp(0.0, (2.3, 2.2)))  # seen to the right
    assert f.step(_inp(t, None)).command.omega == pytest.approx(-cfg.follow.search_omega)


def test_lost_person_far_away_is_searched_where_last_seen(room: OccupancyGrid) -> None:
    cfg = Config()
    f = PersonFollower(room, cfg, "diff")
    f.step(_inp(0.0, (6.5, 3.0)))  # 4.5 m ahead, then gone
    out = f.step(_inp(cfg.follow.detection_timeout + 0.5, None))
    assert out.mode == "search" and "last seen" in out.reason
    assert out.command.vx > 0.0


def test_briefly_unseen_person_is_still_followed(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "omni")
    f.step(_inp(0.0, (6.0, 3.0)))
    out = f.step(_inp(0.5, None))
    assert out.mode == "follow" and out.command.vx > 0.0


@pytest.mark.parametrize("drive", ["omni", "diff"])
def test_never_seen_waits_facing_the_start_then_searches(room: OccupancyGrid, drive: str) -> None:
    # the robot starts facing the person: for detection_timeout s it stands (a person too close
    # for the camera walks into view), then it turns to look for them
    f, timeout = PersonFollower(room, Config(), drive), Config().follow.detection_timeout
    for t in np.arange(0.0, timeout - 0.05, 0.1):
        out = f.step(_inp(10.0 + t, None))
        assert out.mode == "search" and out.reason == "person never seen"
        assert out.command == STOP
    out = f.step(_inp(10.0 + timeout, None))
    assert out.mode == "search" and out.command.vx == 0.0 and out.command.omega != 0.0
    # a new run starts the wait again
    f.reset()
    assert f.step(_inp(0.0, None)).command == STOP


def test_diff_drive_never_commands_vy(room: OccupancyGrid) -> None:
    f = PersonFollower(room, Config(), "diff")
    for k in range(10):
        out = f.step(_inp(0.05 * k, (5.0, 1.0)))
        assert out.command.vy == 0.0


@settings(max_examples=40, deadline=None)
@given(
    ranges=st.lists(
        st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.just(0.0),
                  st.floats(-1, 0.2)),
        min_size=0, max_size=360,
    ),
    px=st.one_of(st.floats(-20, 20), st.just(float("nan"))),
    py=st.one_of(st.floats(-20, 20), st.just(float("inf"))),
)
def test_command_always_finite_and_within_limits(ranges, px, py) -> None:
    cfg = Config()
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    f = PersonFollower(g, cfg, "omni")
    n = len(ranges)
    scan = LaserScan(np.asarray(ranges, float), -math.pi, 2 * math.pi / max(n, 1), 0.15, 12.0, 0.0)
    out = f.step(FollowerInput(0.0, Odometry(4.0, 3.0, 0.0), scan,
                               PersonMeasurement(px, py, 0.0)))
    c = out.command
    assert all(math.isfinite(v) for v in c)
    assert abs(c.vx) <= cfg.robot.max_vx and abs(c.vy) <= cfg.robot.max_vy
    assert abs(c.omega) <= cfg.robot.max_omega


def test_target_estimator_predicts_then_holds() -> None:
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(20):
        est.update(PersonMeasurement(0.5 * 0.1 * k, 0.0, 0.1 * k))  # 0.5 m/s along x
    e = est.estimate(1.9)
    assert e is not None and e.vx == pytest.approx(0.5, abs=0.05)
    far = est.estimate(1.9 + 5.0)
    assert far.x == pytest.approx(0.95 + 0.5 * 1.0, abs=0.1)  # extrapolated 1 s, then held
    assert far.age == pytest.approx(5.0)
    est.update(PersonMeasurement(float("nan"), 0.0, 8.0))  # ignored
    assert est.estimate(8.0).age == pytest.approx(6.1)


def test_a_single_false_detection_after_a_loss_is_not_taken_for_the_person() -> None:
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(10):
        est.update(PersonMeasurement(0.1 * k, 0.0, 0.1 * k))
    est.update(PersonMeasurement(4.0, 3.0, 6.0))  # a phantom 5 s after the last sighting
    assert est.estimate(6.0).x < 2.0
    est.update(PersonMeasurement(0.0, 3.0, 20.0))  # a stale phantom does not confirm another
    est.update(PersonMeasurement(4.0, 3.0, 25.0))
    assert est.estimate(25.0).x < 2.0
    est.update(PersonMeasurement(4.1, 3.0, 25.1))  # the person, seen twice: found again
    e = est.estimate(25.1)
    assert e.x == pytest.approx(4.1) and e.age == 0.0


def test_after_a_long_loss_one_detection_near_the_held_estimate_is_not_enough() -> None:
    """random-11: the estimate held 9 s; one false detection 1.1 m from it (inside the
    widened gate) restarted the track and the robot followed a phantom until it gave up."""
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(10):
        est.update(PersonMeasurement(0.1 * k, 0.0, 0.1 * k))
    est.update(PersonMeasurement(1.9, 0.6, 9.0))
    assert est.estimate(9.0).x == pytest.approx(0.9 + 1.0 * 1.0, abs=0.15)  # held, not moved
    assert est.estimate(9.0).age > 8.0
    est.update(PersonMeasurement(1.95, 0.6, 9.05))  # confirmed by the next frame
    assert est.estimate(9.05).age == 0.0


def test_after_a_silence_one_detection_inside_the_gate_waits_for_a_second() -> None:
    """random-160: the person hidden behind a walker for 2 s; one false detection 0.3 m from
    the estimate, inside the gate that had grown with the silence, refreshed it beside the
    walker. After ``SILENCE`` s a measurement waits for a second one that confirms it; the
    person seen again costs one frame, and both frames are fused."""
    from rldwa.control.target import CONFIRM_GAP, SILENCE

    est = TargetEstimator()
    for k in range(10):
        est.update(PersonMeasurement(2.0, 1.0, 0.1 * k))  # standing at (2, 1)
    est.update(PersonMeasurement(2.3, 1.1, 2.9))  # one frame, 2 s later, 0.32 m off
    e = est.estimate(2.9)
    assert (e.x, e.y) == (pytest.approx(2.0), pytest.approx(1.0)) and e.age == pytest.approx(2.0)
    est.update(PersonMeasurement(2.3, 1.1, 2.9 + CONFIRM_GAP + 0.1))  # too late to confirm it
    assert est.estimate(3.4).age > 2.0
    est.update(PersonMeasurement(2.31, 1.1, 3.4 + 1.0 / 30.0))  # the next frame: confirmed
    e = est.estimate(3.45)
    assert e.age < 0.05 and e.x > 2.1
    # within the silence every frame is fused at once, as before
    est2 = TargetEstimator()
    for k in range(10):
        est2.update(PersonMeasurement(2.0, 1.0, 0.1 * k))
    est2.update(PersonMeasurement(2.1, 1.0, 0.9 + SILENCE - 0.05))
    assert est2.estimate(0.9 + SILENCE - 0.05).age == pytest.approx(0.0)


def test_two_detections_out_of_walking_reach_of_each_other_do_not_confirm_a_jump() -> None:
    est = TargetEstimator(predict_horizon=1.0)
    for k in range(10):
        est.update(PersonMeasurement(0.1 * k, 0.0, 0.1 * k))
    est.update(PersonMeasurement(4.0, 3.0, 6.0))
    est.update(PersonMeasurement(4.8, 2.2, 6.1))  # 1.1 m from the first in 0.1 s: no one walks so
    assert est.estimate(6.1).x < 2.0
    est.update(PersonMeasurement(4.85, 2.2, 6.15))  # in walking reach of the one before: found
    assert est.estimate(6.15).x == pytest.approx(4.85)


def _walk(est: TargetEstimator, n: int, dt: float, v: float = 1.0) -> float:
    for k in range(n):
        est.update(PersonMeasurement(v * k * dt, 0.0, k * dt))
    return (n - 1) * dt


def test_a_one_frame_depth_step_to_a_walker_in_front_is_not_taken() -> None:
    """At 30 Hz a person moves ~5 cm a frame: a reading 0.6 m short along the line of sight
    (depth on someone in front, random-11) is a jump, and the next frame ends it."""
    dt = 1.0 / 30.0
    est = TargetEstimator()
    t = _walk(est, 30, dt)
    x = est.estimate(t).x
    est.update(PersonMeasurement(x + dt - 0.6, 0.0, t + dt))  # 0.6 m short
    assert est.estimate(t + dt).x == pytest.approx(x + dt, abs=0.02)  # predicted, not pulled
    est.update(PersonMeasurement(x + 2 * dt, 0.0, t + 2 * dt))  # the target again
    e = est.estimate(t + 2 * dt)
    assert e.x == pytest.approx(x + 2 * dt, abs=0.02) and e.vx == pytest.approx(1.0, abs=0.05)
    # the fixed gate of before took the step and was pulled 0.3 m toward the walker
    old = TargetEstimator(gate_floor=None)
    _walk(old, 30, dt)
    old.update(PersonMeasurement(x + dt - 0.6, 0.0, t + dt))
    assert old.estimate(t + dt).x < x - 0.2


def test_the_motion_gate_widens_with_the_time_unseen() -> None:
    est = TargetEstimator(gate_floor=0.35, max_speed=1.5, gate=1.5)
    assert est.motion_gate(0.0) == pytest.approx(0.35)
    assert est.motion_gate(0.1) == pytest.approx(0.5)
    assert est.motion_gate(10.0) == pytest.approx(1.5)
    t = _walk(est, 10, 0.1, v=0.0)  # standing at the origin
    est.update(PersonMeasurement(0.8, 0.0, t + 0.5))  # stepped 0.8 m while unseen for 0.5 s:
    assert est.estimate(t + 0.5).x == 0.0  # plausible, but more than one frame explains
    est.update(PersonMeasurement(0.82, 0.0, t + 0.55))  # the next frame agrees: fused
    assert est.estimate(t + 0.55).x > 0.3


def test_a_measurement_a_few_ms_after_the_last_does_not_flip_the_velocity() -> None:
    """Another source's measurement 17 ms after a camera frame, 0.1 m behind the walking
    person (its offset from the camera, not motion): ``beta / dt`` made that 0.6 m/s of
    velocity the other way; the velocity correction divides by at least ``min_dt``."""
    dt = 1.0 / 30.0
    for min_dt, ok in ((0.03, True), (0.0, False)):
        est = TargetEstimator(min_dt=min_dt)
        t = _walk(est, 30, dt, v=-0.45)
        e = est.estimate(t + 0.017)
        est.update(PersonMeasurement(e.x + 0.1, e.y, t + 0.017))
        assert (est.estimate(t + 0.017).vx < -0.05) is ok


def test_two_false_detections_a_second_apart_do_not_confirm_a_jump() -> None:
    """random-40: 3 s after the person was lost, two false detections 1 s and 0.6 m apart
    confirmed each other (within the motion gate of a second) and moved the estimate onto a
    walker. A person seen again is seen in the next frames: that still confirms at once."""
    dt = 1.0 / 30.0
    est = TargetEstimator()
    t = _walk(est, 30, dt, v=0.3)
    held = est.estimate(t + 4.0)
    est.update(PersonMeasurement(-1.0, 2.0, t + 3.0))
    est.update(PersonMeasurement(-1.4, 2.45, t + 4.0))  # 0.6 m from the first, 1 s later
    e = est.estimate(t + 4.0)
    assert (e.x, e.y) == (held.x, held.y)  # not taken
    est.update(PersonMeasurement(3.0, 1.0, t + 5.0))  # the person, then the next frame
    est.update(PersonMeasurement(3.01, 1.0, t + 5.0 + dt))
    e = est.estimate(t + 5.0 + dt)
    assert math.hypot(e.x - 3.01, e.y - 1.0) < 0.05


def test_a_confirmed_jump_restarts_the_track_instead_of_becoming_a_velocity() -> None:
    """random-421: the person walking +x at 0.5 m/s turns back unseen and is measured again
    0.8-0.9 m behind the extrapolated estimate (two frames, inside the 1.5 m gate). Blended in
    (``alpha``, then ``beta r / dt``), the wrong prediction and its velocity lived on: here
    0.85 m off 1 s later, still walking on at 0.43 m/s; in random-421, with more frames, the
    residual became -1.4 m/s and the estimate, unseen again, ran onto a walker behind the
    person. Restarted, it stays where the person was measured."""
    dt = 1.0 / 30.0
    est = TargetEstimator()
    t = _walk(est, 60, dt, v=0.5)  # 2 s, seen every frame
    t_back = t + 1.2  # unseen 1.2 s: on for 0.4 s, then back for 0.8 s
    x_back = 0.5 * t + 0.5 * 0.4 - 0.5 * 0.8
    pred = est.estimate(t_back)
    assert pred.x - x_back > 0.6  # the extrapolation ran on
    est.update(PersonMeasurement(x_back, 0.0, t_back))
    est.update(PersonMeasurement(x_back - 0.01, 0.0, t_back + dt))  # confirmed
    e = est.estimate(t_back + dt + 1.0)  # unseen again for 1 s
    assert abs(e.x - (x_back - 0.01)) < 0.1 and abs(e.vx) < 0.1


def test_a_jump_one_lidar_track_shows_waits_for_scans_spanning_the_jump_span() -> None:
    """Two scans of one track 0.18 s apart agree with each other whatever they measure; with
    ``jump_span`` 0.35 s the jump needs a third scan (the camera meanwhile can show who it is),
    and without it the second confirms, as two camera frames do."""
    dt = 1.0 / 30.0

    def jumped(span: float, scans: int) -> bool:
        est = TargetEstimator()
        t = _walk(est, 30, dt, v=0.0)  # standing at x = 0, seen 1 s
        for k in range(scans):  # 0.6 m off: beyond the gate of one frame
            est.update(PersonMeasurement(0.6, 0.0, t + 0.1 + 0.18 * k), jump_span=span)
        return abs(est.estimate(t + 0.1 + 0.18 * scans).x - 0.6) < 0.05

    assert jumped(0.0, 2)
    assert not jumped(0.35, 2)
    assert jumped(0.35, 3)


def test_an_estimator_snapshot_restores_the_state_before_later_measurements() -> None:
    dt = 1.0 / 30.0
    est = TargetEstimator()
    t = _walk(est, 30, dt, v=0.5)
    before = est.estimate(t + 0.5)
    snap = est.snapshot()
    for k in range(5):
        est.update(PersonMeasurement(3.0, 1.0, t + 0.05 * (k + 1)))
    assert est.estimate(t + 0.5) != before
    est.restore(snap)
    assert est.estimate(t + 0.5) == before
    snap.x[0] = 99.0  # the snapshot is a copy
    assert est.estimate(t + 0.5) == before


def test_the_same_reading_fed_twice_does_not_confirm_a_jump() -> None:
    """random-371: the follower feeds its scan track's newest row at every control step until
    it is fused; an unconfirmed jump's row came again and again, and the repeats confirmed it."""
    dt = 1.0 / 30.0
    est = TargetEstimator()
    t = _walk(est, 30, dt, v=0.0)
    z = PersonMeasurement(0.8, 0.0, t + 0.1)
    for _ in range(4):
        est.update(z)
    assert abs(est.estimate(t + 0.2).x) < 0.05  # still where the person was
    est.update(PersonMeasurement(0.8, 0.0, t + 0.15))  # a second reading confirms
    assert abs(est.estimate(t + 0.2).x - 0.8) < 0.05
