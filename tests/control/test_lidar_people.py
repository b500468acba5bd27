"""LidarPeopleTracker: moving people in the scan, and the follower giving way to them."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config, LidarConfig
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.lidar_people import LidarPeopleTracker, scan_segments
from rldwa.sim.lidar import Lidar
from rldwa.types import LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

LIDAR = Lidar(LidarConfig())
PERSON_R = Config().person.radius


def _room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 6.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 6)), ((8, 6), (0, 6)), ((0, 6), (0, 0))]:
        g.add_wall(a, b, 0.1)
    return g


def _scan(grid, pose, t, discs=(), rng=None) -> LaserScan:
    d = np.array([[x, y, PERSON_R] for x, y in discs]).reshape(-1, 3)
    return LIDAR.scan(grid, pose, rng, d, stamp=t)


def test_segments_split_at_gaps_and_close_the_ring() -> None:
    pts = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 0.0], [1.1, 0.0], [0.05, 0.05]])
    segs = scan_segments(pts, 0.2)
    assert sorted(sorted(s.tolist()) for s in segs) == [[0, 1, 4], [2, 3]]


def test_a_walker_is_tracked_with_its_velocity_and_walls_and_a_chair_are_not(rng) -> None:
    grid = _room()
    grid.add_circle(5.0, 4.5, 0.25)  # a chair
    tr = LidarPeopleTracker()
    pose = np.array([2.0, 3.0, 0.3])
    drift = np.array([0.3, -0.2, 0.08])  # the odometry's error: walls off the map by 0.2-0.6 m
    for k in range(15):  # 1.5 s of 10 Hz scans, the robot driving, a person crossing at 1 m/s
        t = 0.1 * k
        pose[0] += 0.03
        drift[2] += 0.004  # and growing
        walker = (3.5, 1.5 + 1.0 * t)
        tr.update(_scan(grid, tuple(pose), t, [walker], rng), Odometry(*(pose + drift), stamp=t))
    rows = tr.states(1.4)
    assert rows.shape == (1, 4)  # the walker only: the chair and the walls never moved
    # where the drifting odometry places them (the robot's own frame is what matters)
    c, s_ = math.cos(drift[2]), math.sin(drift[2])
    rel = np.array([3.5, 2.9]) - pose[:2]
    want = pose[:2] + drift[:2] + np.array([c * rel[0] - s_ * rel[1], s_ * rel[0] + c * rel[1]])
    np.testing.assert_allclose(rows[0, :2], want, atol=0.15)
    assert abs(float(np.hypot(*rows[0, 2:])) - 1.0) < 0.2


def _localised_drive(rng, use_local: bool) -> tuple[np.ndarray, np.ndarray]:
    """2 s of 10 Hz scans: the robot drives along x, a person crosses at 1 m/s; the map-frame
    pose comes from a localiser that corrects it by 5 cm / 0.02 rad (redrawn every 0.3 s), the
    local pose is the smooth odometry 0.4 m and 0.5 rad off the map. Furniture edges: where a
    beam grazes an edge, a shifted scan puts returns where the earlier beams passed. Returns the
    tracker's rows at the end and the person's true position then."""
    grid = _room()
    for x, y in [(5.5, 4.5), (6.5, 1.5), (1.0, 5.0), (6.0, 3.0), (4.5, 0.8), (1.2, 1.0)]:
        grid.add_circle(x, y, 0.2)  # chairs, table legs
    grid.add_rect(7.0, 4.0, 7.6, 5.5)  # a cupboard
    tr = LidarPeopleTracker()
    pose = np.array([2.0, 3.0, 0.3])
    local0 = np.array([-0.3, 0.1, 0.5])  # the odom frame's origin in the map
    err = np.zeros(3)
    for k in range(21):
        t = 0.1 * k
        pose[0] += 0.03
        if k % 3 == 0:
            err = rng.normal(0.0, [0.05, 0.05, 0.02])
        walker = (3.5, 1.5 + 1.0 * t)
        c, s_ = math.cos(-local0[2]), math.sin(-local0[2])
        d = pose[:2] - local0[:2]
        local = Odometry(c * d[0] - s_ * d[1], s_ * d[0] + c * d[1], pose[2] - local0[2],
                         0.3, 0.0, 0.0, t)
        tr.update(_scan(grid, tuple(pose), t, [walker], rng),
                  Odometry(*(pose + err), 0.3, 0.0, 0.0, t), local if use_local else None)
    return tr.states(2.0), np.array([3.5, 3.5])


def test_map_localiser_steps_are_not_taken_for_walkers_given_the_local_pose(rng) -> None:
    jumpy, _ = _localised_drive(rng, use_local=False)
    assert len(jumpy) > 1  # the corrections move the walls: phantom walkers
    rows, person = _localised_drive(rng, use_local=True)
    assert rows.shape == (1, 4)  # the walker only
    np.testing.assert_allclose(rows[0, :2], person, atol=0.2)  # returned in the map frame
    np.testing.assert_allclose(rows[0, 2:], [0.0, 1.0], atol=0.25)


def test_someone_walking_straight_away_is_not_reported(rng) -> None:
    grid = _room()
    tr = LidarPeopleTracker()
    for k in range(15):
        t = 0.1 * k
        tr.update(_scan(grid, (2.0, 3.0, 0.0), t, [(3.0 + 0.8 * t, 3.0)], rng),
                  Odometry(2.0, 3.0, 0.0, stamp=t))
    assert tr.states(1.4).shape == (0, 4)


def test_someone_walking_slowly_at_the_sensor_is_reported(rng) -> None:
    """0.5 m/s straight at a 5.5 Hz scanner: 0.18 m between the scans 0.36 s apart, under the
    short baseline's margin; the 1 s baseline sees it (random-2)."""
    grid = _room()
    short, both = LidarPeopleTracker(long_lag=0.0), LidarPeopleTracker()
    dt = 1.0 / 5.5
    for k in range(12):
        t = dt * k
        scan = _scan(grid, (2.0, 3.0, 0.0), t, [(5.0 - 0.5 * t, 3.0)], rng)
        for tr in (short, both):
            tr.update(scan, Odometry(2.0, 3.0, 0.0, stamp=t))
    assert short.states(t).shape == (0, 4)
    rows = both.states(t)
    assert rows.shape == (1, 4)
    assert rows[0, 2] < -0.3 and abs(rows[0, 0] - (5.0 - 0.5 * t)) < 0.15


@settings(max_examples=25, deadline=None)
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.just(math.inf), st.just(-math.inf)), min_size=0, max_size=400))
def test_any_ranges_from_the_sensor_are_handled(ranges: list[float]) -> None:
    tr = LidarPeopleTracker()
    n = max(len(ranges), 1)
    scan = LaserScan(np.array(ranges, dtype=float), -math.pi, 2 * math.pi / n, 0.15, 12.0, 1.0)
    tr.update(scan, Odometry(2.0, 3.0, 0.0, stamp=1.0))
    assert np.isfinite(tr.states(1.0)).all()


def _walk_at_the_robot_from_behind(follower: PersonFollower) -> float:
    """The robot searches (person never seen by the camera), turned away from a person who walks
    at it from behind at 1 m/s and on through where it stands; returns the closest distance."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 4.0, 3.0, 0.0
    v = (0.0, 0.0, 0.0)  # the base executes each command (body frame)
    closest = math.inf
    for k in range(80):
        t = dt * k
        p = (1.5 + 1.0 * t, 3.0)
        closest = min(closest, math.hypot(p[0] - x, p[1] - y))
        scan = _scan(grid, (x, y, th), t, [p])
        out = follower.step(FollowerInput(t, Odometry(x, y, th, *v, stamp=t), scan, None))
        c = out.command
        v = (c.vx, c.vy, c.omega)
        x += (c.vx * math.cos(th) - c.vy * math.sin(th)) * dt
        y += (c.vx * math.sin(th) + c.vy * math.cos(th)) * dt
        th += c.omega * dt
    return closest


def test_the_robot_gives_way_to_a_person_walking_at_it_from_behind() -> None:
    f = PersonFollower(_room(), Config(), "omni")
    gave_way = _walk_at_the_robot_from_behind(f)
    f = PersonFollower(_room(), Config(), "omni")
    f.lidar_people.min_points = 10**6  # blind to people in the scan: it only turns in place
    blind = _walk_at_the_robot_from_behind(f)
    contact = Config().robot.radius + PERSON_R
    assert blind < contact
    assert gave_way > contact + 0.1


def _turns_out_of_view(follower: PersonFollower) -> tuple[float, float]:
    """The camera measures a person walking ahead of the robot at 0.8 m/s, 1.2 m away; they turn
    to the robot's right and the camera gives nothing more. Returns the distance of the
    follower's estimate from the person 2 s after the turn, and the closest approach, m."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 3.0, 3.0, 0.0
    err, closest = math.nan, math.inf
    for k in range(int(3.5 / dt) + 1):
        t = dt * k
        turn = max(0.0, t - 1.5)
        p = (4.2 + 0.8 * min(t, 1.5), 3.0 - 0.8 * turn)
        closest = min(closest, math.hypot(p[0] - x, p[1] - y))
        seen = PersonMeasurement(*p, stamp=t) if t < 1.5 else None
        out = follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                          _scan(grid, (x, y, th), t, [p]), seen))
        if out.target is not None:
            err = math.hypot(out.target.x - p[0], out.target.y - p[1])
        c = out.command
        x += (c.vx * math.cos(th) - c.vy * math.sin(th)) * dt
        y += (c.vx * math.sin(th) + c.vy * math.cos(th)) * dt
        th += c.omega * dt
    return err, closest


def test_the_target_is_handed_over_to_its_lidar_track_when_the_camera_loses_them() -> None:
    f = PersonFollower(_room(), Config(), "omni")
    err, closest = _turns_out_of_view(f)
    assert err < 0.4  # the estimate followed the scan around the turn
    assert closest > Config().robot.radius + PERSON_R
    blind = PersonFollower(_room(), Config(), "omni")
    blind.lidar_people.min_points = 10**6  # no scan tracks: the estimate extrapolates
    assert _turns_out_of_view(blind)[0] > 1.0


def _lost_with_a_walker(follower: PersonFollower, start: tuple[float, float], person,
                        walker, seen_until: float, duration: float,
                        camera_sees_walker: bool | tuple[float, float],
                        unseen=None) -> tuple[float, float]:
    """The robot starts at ``start`` facing +x and executes the follower's commands; the scan
    sees the person ``person(t)``, the walker ``walker(t)`` and ``unseen(t)`` (a walker the
    camera never sees); the camera measures the person until ``seen_until`` s, and the walker
    throughout when ``camera_sees_walker`` is True, or in its ``(from, to)`` s. Returns the
    estimate's distance from the person and from the walker (``unseen`` if given) at
    ``duration`` s, m."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    (x, y), th = start, 0.0
    for k in range(int(duration / dt) + 1):
        t = dt * k
        p, w = person(t), walker(t)
        seen = PersonMeasurement(*p, stamp=t) if t < seen_until else None
        view = camera_sees_walker
        sees = view if isinstance(view, bool) else view[0] <= t < view[1]
        others = (PersonMeasurement(*w, stamp=t),) if sees else ()
        discs = [p, w] if unseen is None else [p, w, unseen(t)]
        if unseen is not None:
            w = unseen(t)
        out = follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                          _scan(grid, (x, y, th), t, discs), seen, others))
        c = out.command
        x += (c.vx * math.cos(th) - c.vy * math.sin(th)) * dt
        y += (c.vx * math.sin(th) + c.vy * math.cos(th)) * dt
        th += c.omega * dt
    e = out.target
    return math.hypot(e.x - p[0], e.y - p[1]), math.hypot(e.x - w[0], e.y - w[1])


def _crossed_while_unseen(follower: PersonFollower) -> tuple[float, float]:
    """The camera measures a person walking away ahead of the robot, then loses them; a walker
    the camera sees (another person), standing until then, walks across where the person was
    last measured. Returns the estimate's distance from the person and from the walker at the
    end, m."""
    return _lost_with_a_walker(follower, (3.0, 3.0), lambda t: (4.2 + 0.6 * t, 3.0),
                               lambda t: (5.4, 4.8 - 1.0 * max(0.0, t - 1.2)), 1.2, 3.4, True)


def test_a_walker_the_camera_sees_is_not_taken_for_the_lost_target(monkeypatch) -> None:
    import rldwa.control.follower as follower

    to_target, to_walker = _crossed_while_unseen(PersonFollower(_room(), Config(), "omni"))
    assert to_target < to_walker
    monkeypatch.setattr(follower, "OTHER_SEEN", -1.0)  # the camera's other people ignored
    to_target, to_walker = _crossed_while_unseen(PersonFollower(_room(), Config(), "omni"))
    assert to_walker < to_target


def _walker_from_behind(follower: PersonFollower) -> tuple[float, float]:
    """The camera measures a person walking straight away from the robot (no moving scan track)
    until 1.2 s; a walker the camera never sees starts at 1.3 s, to the side and behind, within
    reach of where the person was last measured but not of where they were heading. Returns
    the estimate's distance from the person and from the walker at 3 s, m."""
    return _lost_with_a_walker(follower, (2.0, 3.0), lambda t: (3.5 + 0.6 * t, 3.0),
                               lambda t: (2.2, 5.4 - 0.6 * max(0.0, t - 1.3)), 1.2, 3.0, False)


def test_a_new_track_behind_the_lost_target_s_way_is_not_adopted(monkeypatch) -> None:
    import rldwa.control.follower as follower

    to_target, to_walker = _walker_from_behind(PersonFollower(_room(), Config(), "omni"))
    assert to_target < 0.5 < 2.0 < to_walker
    monkeypatch.setattr(follower, "ADOPT_SLACK", 100.0)  # the prediction's gate off
    to_target, to_walker = _walker_from_behind(PersonFollower(_room(), Config(), "omni"))
    assert to_walker < 0.5 < 2.0 < to_target  # the walker's track is adopted: a switch


def _walker_seen_briefly(follower: PersonFollower) -> tuple[float, float]:
    """The camera measures a person walking straight away from the robot (no moving scan
    track) until 1.2 s; a walker standing ahead to the left starts at 1.3 s toward the robot,
    seen by the camera until 1.7 s only (they leave its view), their scan track within reach
    of the lost person's way. Returns the estimate's distance from the person and from the
    walker at 2.6 s, m."""
    return _lost_with_a_walker(follower, (2.0, 3.0), lambda t: (3.5 + 0.6 * t, 3.0),
                               lambda t: (5.6 - 0.8 * max(0.0, t - 1.3), 4.0), 1.2, 2.6,
                               (1.3, 1.7))


def test_a_track_the_camera_saw_as_someone_else_stays_someone_else(monkeypatch) -> None:
    """random-80: the walker's track was adopted once the camera's view of them was 0.5 s
    old (``OTHER_SEEN``); the track keeps the identity the camera gave it."""
    to_target, to_walker = _walker_seen_briefly(PersonFollower(_room(), Config(), "omni"))
    assert to_target < 0.5 < 1.0 < to_walker
    monkeypatch.setattr(PersonFollower, "_tag_others", lambda self, others: None)  # no memory
    to_target, to_walker = _walker_seen_briefly(PersonFollower(_room(), Config(), "omni"))
    assert to_walker < 0.5 < 1.0 < to_target  # the walker's track is adopted: a switch


def _lost_behind_a_walker(follower: PersonFollower) -> tuple[float, float]:
    """The camera measures a person walking straight away from the robot until 1.2 s, then
    a walker it sees steps in between (walking the same way, 1 m in front of the robot); a
    walker the camera never sees starts at 1.3 s beside the robot, within reach of the lost
    person's way. Returns the estimate's distance from the person and from the unseen walker
    at 2.6 s, m."""
    return _lost_with_a_walker(
        follower, (2.0, 3.0), lambda t: (3.5 + 0.6 * t, 3.0),
        lambda t: (3.2 + 0.6 * t, 3.05) if t >= 1.2 else (3.9, 4.6), 1.2, 2.6, (1.2, 9.0),
        unseen=lambda t: (3.9 - 0.8 * max(0.0, t - 1.3), 1.8))


def test_no_track_elsewhere_is_adopted_while_someone_in_view_hides_the_target(
        monkeypatch) -> None:
    """random-477: the camera lost the target behind a walker it saw, and a track 1.4 m away
    outside its view, of another walker, was adopted as the target."""
    to_target, to_unseen = _lost_behind_a_walker(PersonFollower(_room(), Config(), "omni"))
    assert to_target < 0.6 < 1.0 < to_unseen
    monkeypatch.setattr(PersonFollower, "_hidden_by_other", lambda self, inp, others: False)
    to_target, to_unseen = _lost_behind_a_walker(PersonFollower(_room(), Config(), "omni"))
    assert to_unseen < 0.5 < 1.0 < to_target  # the unseen walker's track is adopted


def _walk_across(follower: PersonFollower, duration: float, camera) -> Iterator[tuple]:
    """A robot standing at (2, 3) facing +x; a person walks across in front of it,
    ``p(t) = (4.0, 2.2 + 0.6 t)``, seen by the scan; ``camera(t, p)`` gives the camera's
    measurement (map frame) or None. Yields ``(t, p, output)`` every 50 ms for ``duration`` s."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 2.0, 3.0, 0.0
    for k in range(int(duration / dt)):
        t = dt * k
        p = (4.0, 2.2 + 0.6 * t)
        yield t, p, follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                                _scan(grid, (x, y, th), t, [p]), camera(t, p)))


def _one_wrong_depth_frame(follower: PersonFollower, bad_from: float, bad_to: float) -> float:
    """A person walks across in front of the robot (:func:`_walk_across`), seen by camera and
    scan; the camera frames stamped in [bad_from, bad_to) have the depth of someone 1.4 m behind
    them. Returns the largest distance of the estimate from the person after the first bad
    frame, m."""

    def camera(t: float, p: tuple) -> PersonMeasurement:
        z = p
        if bad_from <= t < bad_to:
            u = np.array(p) - (2.0, 3.0)
            z = tuple(np.array(p) + 1.4 * u / np.hypot(*u))
        return PersonMeasurement(*z, stamp=t)

    worst = 0.0
    for t, p, out in _walk_across(follower, 3.0, camera):
        if t >= bad_from and out.target is not None:
            worst = max(worst, math.hypot(out.target.x - p[0], out.target.y - p[1]))
    return worst


def test_a_wrong_depth_frame_that_disagrees_with_the_scan_track_is_not_fused(monkeypatch) -> None:
    from dataclasses import replace

    import rldwa.control.follower as follower

    # the fixed 1.5 m gate of before (no motion gate): the scan cross-check alone
    fixed = replace(Config(), target=replace(Config().target, gate_floor=1.5))
    assert _one_wrong_depth_frame(PersonFollower(_room(), fixed, "omni"), 1.5, 1.55) < 0.3
    # a camera that insists (1 s of it) wins over the track: its measurements are fused again
    assert _one_wrong_depth_frame(PersonFollower(_room(), fixed, "omni"), 1.5, 2.5) > 0.5
    assert _one_wrong_depth_frame(PersonFollower(_room(), Config(), "omni"), 1.5, 2.5) > 0.5
    monkeypatch.setattr(follower, "DISAGREE", math.inf)  # no cross-check with the scan
    assert _one_wrong_depth_frame(PersonFollower(_room(), fixed, "omni"), 1.5, 1.55) > 0.5
    # the motion gate alone also refuses a one-frame step of a metre
    assert _one_wrong_depth_frame(PersonFollower(_room(), Config(), "omni"), 1.5, 1.55) < 0.3


def _searching_while_someone_walks_past(follower: PersonFollower) -> float:
    """The camera saw the person once, far ahead (+x) long ago; the robot searches, looking
    that way, while someone walks past its left side toward -x (unseen by the camera: they are
    out of its field of view). Returns the robot's final heading, rad."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 4.0, 2.0, 0.0
    follower.step(FollowerInput(0.0, Odometry(x, y, th, stamp=0.0), _scan(grid, (x, y, th), 0.0),
                                PersonMeasurement(7.5, 2.0, 0.0)))
    t0 = Config().follow.detection_timeout + 0.5
    for k in range(60):
        t = t0 + dt * k
        p = (5.5 - 0.8 * dt * k, 3.6)
        out = follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                          _scan(grid, (x, y, th), t, [p]), None))
        assert out.mode == "search"
        c = out.command
        x += (c.vx * math.cos(th) - c.vy * math.sin(th)) * dt
        y += (c.vx * math.sin(th) + c.vy * math.cos(th)) * dt
        th += c.omega * dt
    return th


def test_a_searching_robot_looks_at_someone_moving_past_it() -> None:
    """The walker ends at (~3.1, 3.6), up and to the left of the robot: the camera turns to them
    (it may be the person); blind to people in the scan it keeps looking where the person was
    last seen (straight ahead)."""
    looked = _searching_while_someone_walks_past(PersonFollower(_room(), Config(), "omni"))
    blind = PersonFollower(_room(), Config(), "omni")
    blind.lidar_people.min_points = 10**6
    ahead = _searching_while_someone_walks_past(blind)
    assert looked > math.radians(60)
    assert abs(ahead) < math.radians(10)


def _hand_over_velocity_error(follower: PersonFollower) -> float:
    """A person walks across in front of the robot (:func:`_walk_across`), seen by the scan and
    by a camera whose measurements lie 0.2 m nearer the robot (the depth of the front surface);
    the camera loses them at 1.5 s. Returns the largest error of the estimate's velocity after
    that, m/s."""

    def camera(t: float, p: tuple) -> PersonMeasurement | None:
        return PersonMeasurement(p[0] - 0.2, p[1], stamp=t) if t < 1.5 else None

    worst = 0.0
    for t, _, out in _walk_across(follower, 2.6, camera):
        if t >= 1.5:
            worst = max(worst, math.hypot(out.target.vx, out.target.vy - 0.6))
    return worst


def test_the_hand_over_to_the_scan_track_keeps_the_camera_s_offset(monkeypatch) -> None:
    """Fed to the estimate as they are, the scan's positions step it by the two sensors'
    offset, and the step becomes a velocity (h4-door-and-back seed 6: the walking person's
    velocity flipped and the search went the wrong way)."""
    f = PersonFollower(_room(), Config(), "omni")
    assert _hand_over_velocity_error(f) < 0.12
    assert f.target_track is not None and abs(f._scan_offset[0] + 0.2) < 0.05
    monkeypatch.setattr(PersonFollower, "_learn_offset", lambda self, at: None)
    assert _hand_over_velocity_error(PersonFollower(_room(), Config(), "omni")) > 0.2


def _along_the_wall(tracker: LidarPeopleTracker, rng) -> float | None:
    """The robot stands 0.75 m from a wall; a person 0.03 m off it walks along it at the robot
    at 0.7 m/s from 2.5 m ahead. Seen this nearly along the wall, their returns and the wall's
    join into one segment wider than a person. Returns when they were first reported, s."""
    y = 6.0 - 0.05 - PERSON_R - 0.03  # the wall's face is at 5.95
    first = None
    for k in range(17):
        t = 0.1 * k
        tracker.update(_scan(_room(), (3.0, 5.2, 0.0), t, [(5.5 - 0.7 * t, y)], rng),
                       Odometry(3.0, 5.2, 0.0, stamp=t))
        if first is None and len(tracker.states(t)):
            first = t
    return first


def test_someone_walking_along_a_wall_is_reported_though_their_segment_joins_it(rng) -> None:
    """Only the segment's block of moving returns tells the person from the wall (``real``
    random-760: the lost target walked along a wall at the searching robot)."""
    tr = LidarPeopleTracker()
    first = _along_the_wall(tr, rng)
    rows = tr.states(1.6)
    assert first is not None and rows.shape == (1, 4)
    np.testing.assert_allclose(rows[0, :2], (5.5 - 0.7 * 1.6, 5.67), atol=0.2)
    assert rows[0, 2] < -0.4
    plain = LidarPeopleTracker()  # without the moving blocks nobody is reported
    plain._with_moving_blocks = lambda pts, mv, st, ln, c, w, runs: (st, ln, w, runs)  # type: ignore[method-assign]
    assert _along_the_wall(plain, rng) is None


def test_a_track_someone_else_stands_on_is_not_linked_to_the_target(rng) -> None:
    """The camera measures the target 0.45 m from a walker's scan track while it sees the
    walker on that track: the track is the walker's, and stays tagged as theirs; without
    the walker in the frame it is linked to the target, and the tag is cleared."""
    f = PersonFollower(_room(), Config(), "omni")
    grid = f.navigator.costmap.grid
    for k in range(12):  # a walker crossing 2 m ahead of a standing robot
        t = 0.1 * k
        f.lidar_people.update(_scan(grid, (2.0, 3.0, 0.0), t, [(4.0, 2.2 + 0.6 * t)], rng),
                              Odometry(2.0, 3.0, 0.0, stamp=t))
    (row,) = f.lidar_people.states(t)
    track = f.lidar_people.nearest(row[:2], t, 0.1)
    walker = np.array([[row[0], row[1]]])
    target = row[:2] + np.array([0.45, 0.0])
    f._tag_others(walker)
    assert f._link(target, t, walker) is None and track in f._not_target
    assert f._link(target, t, np.empty((0, 2))) == track and track not in f._not_target


def _walker_steps_out_in_front(follower: PersonFollower) -> tuple[float, float]:
    """random-34 and -214: a robot standing at (2, 3) facing +x; the camera measures a person
    walking across in front of it, ``p(t) = (4, 2.2 + 0.6 t)``, until 1 s (then the hand-over
    feeds their scan track); at 1.5 s a walker steps out from behind a door frame 0.55 m in
    front of them on the line of sight, hiding them from the scan, and keeps there; the camera
    reports the walker from 1.7 s (its latency). Returns the estimate's distance from the
    person and from the walker at 2.6 s, m."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 2.0, 3.0, 0.0
    for k in range(int(2.6 / dt) + 1):
        t = dt * k
        p = (4.0, 2.2 + 0.6 * t)
        u = np.array(p) - (x, y)
        w = tuple(np.array(p) - 0.55 * u / np.hypot(*u))
        seen = PersonMeasurement(*p, stamp=t) if t < 1.0 else None
        others = (PersonMeasurement(*w, stamp=t),) if t >= 1.7 else ()
        discs = [p, w] if t >= 1.5 else [p]
        out = follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                          _scan(grid, (x, y, th), t, discs), seen, others))
    e = out.target
    return math.hypot(e.x - p[0], e.y - p[1]), math.hypot(e.x - w[0], e.y - w[1])


@pytest.mark.parametrize("off", ["none", "span", "rollback"])
def test_a_walker_stepping_out_in_front_does_not_take_the_target_s_scan_track(
        monkeypatch, off: str) -> None:
    """The walker's segment takes the target's scan track; a jump only that track shows waits
    for scans spanning ``SCAN_JUMP_SPAN`` (the camera meanwhile shows the walker), and what the
    track fed is taken back once the camera shows someone else on it (``ROLLBACK_FOR``). Either
    rule alone keeps the target; without both, the estimate ends on the walker."""
    import rldwa.control.follower as follower

    if off == "span":
        monkeypatch.setattr(follower, "SCAN_JUMP_SPAN", 0.0)
    if off == "rollback":
        monkeypatch.setattr(follower, "ROLLBACK_FOR", -1.0)
    to_target, to_walker = _walker_steps_out_in_front(PersonFollower(_room(), Config(), "omni"))
    assert to_target < 0.3 < to_walker


def test_without_the_span_and_the_rollback_the_walker_takes_the_target(monkeypatch) -> None:
    import rldwa.control.follower as follower

    monkeypatch.setattr(follower, "SCAN_JUMP_SPAN", 0.0)
    monkeypatch.setattr(follower, "ROLLBACK_FOR", -1.0)
    to_target, to_walker = _walker_steps_out_in_front(PersonFollower(_room(), Config(), "omni"))
    assert to_walker < to_target and to_target > 0.5  # the estimate stayed with the walker


def _walker_in_the_open_while_the_target_is_behind_a_wall(follower: PersonFollower
                                                          ) -> tuple[float, float]:
    """random-371: a robot standing at (2, 3) facing +x; a wall comes down from the north to
    (5, 3.3); the person walks +x at 0.6 m/s along y = 4.5 and goes behind it at 1.33 s (the
    camera measures them while it sees them); from 2.2 s a walker walks south in the open at
    x = 5.9, the only new moving track. Returns the estimate's distance from the person and
    from the walker at 3.2 s, m."""
    grid, dt = follower.navigator.costmap.grid, 0.05
    x, y, th = 2.0, 3.0, 0.0
    for k in range(int(3.2 / dt) + 1):
        t = dt * k
        p = (4.2 + 0.6 * t, 4.5)
        w = (5.9, 3.1 - 0.5 * (t - 2.2))
        in_sight = bool(grid.line_of_sight(np.array([x, y]), np.array(p)))
        seen = PersonMeasurement(*p, stamp=t) if in_sight else None
        discs = [p, w] if t >= 2.2 else [p]
        out = follower.step(FollowerInput(t, Odometry(x, y, th, stamp=t),
                                          _scan(grid, (x, y, th), t, discs), seen))
    e = out.target
    return math.hypot(e.x - p[0], e.y - p[1]), math.hypot(e.x - w[0], e.y - w[1])


def test_a_new_track_in_the_open_is_not_adopted_while_the_target_is_behind_a_wall(
        monkeypatch) -> None:
    def room() -> OccupancyGrid:
        g = _room()
        g.add_wall((5.0, 6.0), (5.0, 3.3), 0.1)
        return g

    to_target, to_walker = _walker_in_the_open_while_the_target_is_behind_a_wall(
        PersonFollower(room(), Config(), "omni"))
    assert to_target < 0.3 < 1.0 < to_walker
    monkeypatch.setattr(PersonFollower, "_behind_the_map", lambda self, inp: None)
    to_target, to_walker = _walker_in_the_open_while_the_target_is_behind_a_wall(
        PersonFollower(room(), Config(), "omni"))
    assert to_walker < 0.3 < 1.0 < to_target  # the walker's track is adopted: a switch
