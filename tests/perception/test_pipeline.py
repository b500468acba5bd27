"""PersonLocalizer on synthetic frames: accuracy, lock, distractors, depth validity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import CameraConfig
from rldwa.geometry import Pose2D
from rldwa.perception.keypoints import Keypoints
from rldwa.perception.pipeline import START_WAIT, PersonLocalizer
from rldwa.sim.camera import Camera

CAM = Camera(CameraConfig())


def _frame(pose, people, rng, grid=None):
    """Keypoints of every person and the depth source of the scene."""
    kps = [CAM.synthetic_keypoints(grid, pose, p, rng) for p in people]
    return kps, CAM.depth_lookup(grid, pose, np.array(people), rng)


@pytest.mark.parametrize("dist", [2.0, 3.0, 4.0, 5.0])
@pytest.mark.parametrize("facing", [0.0, math.pi])  # toward / away from the robot
def test_localises_within_a_few_cm(rng, dist, facing):
    pose = Pose2D(1.0, -2.0, 0.7)
    bearing = pose.theta - 0.3
    target = (pose.x + dist * math.cos(bearing), pose.y + dist * math.sin(bearing),
              bearing + math.pi + facing)
    loc = PersonLocalizer(CAM.config, start_wait=0.0)  # a lone person off the centre
    errs = []
    for k in range(20):
        m = loc.update(*_frame(pose, [target], rng), pose, 0.05 * k)
        if m is not None:
            assert m.stamp == pytest.approx(0.05 * k) and m.track_id == 1
            errs.append(math.hypot(m.x - target[0], m.y - target[1]))
    assert len(errs) >= 15
    assert np.mean(errs) < 0.04 and max(errs) < 0.08


def test_side_view_error_stays_small(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    target = (3.0, 0.2, math.pi / 2)
    loc = PersonLocalizer(CAM.config)
    ms = [loc.update(*_frame(pose, [target], rng), pose, 0.05 * k) for k in range(10)]
    errs = [math.hypot(m.x - 3.0, m.y - 0.2) for m in ms if m is not None]
    assert len(errs) >= 8 and max(errs) < 0.1


def test_walking_person_is_tracked_with_one_id(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)
    ids, errs = set(), []
    for k in range(60):
        target = (3.0 + 0.025 * k, 0.5 - 0.01 * k, 0.0)  # 0.5 m/s away, drifting sideways
        m = loc.update(*_frame(pose, [target], rng), pose, 0.05 * k)
        if m is not None:
            ids.add(m.track_id)
            errs.append(math.hypot(m.x - target[0], m.y - target[1]))
    assert ids == {1} and len(errs) >= 55 and np.mean(errs) < 0.04


def test_depth_image_input_with_holes(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    target = (3.5, -0.3, math.pi)
    img = CAM.render_depth(None, pose, np.array([target]), rng)
    img[rng.random(img.shape) < 0.3] = 0.0  # 30 % holes
    loc = PersonLocalizer(CAM.config)
    for k in range(3):
        kp = CAM.synthetic_keypoints(None, pose, target, rng)
        m = loc.update([kp], img, pose, 0.05 * k)
        assert m is not None and math.hypot(m.x - 3.5, m.y + 0.3) < 0.05


def test_depth_outside_camera_range_is_rejected(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    kp = CAM.synthetic_keypoints(None, pose, (3.0, 0.0, math.pi), rng)
    for bad in (9.0, 0.1, 0.0, np.nan):
        loc = PersonLocalizer(CAM.config)
        img = np.full((CAM.config.height, CAM.config.width), bad)
        assert all(loc.update([kp], img, pose, 0.05 * k) is None for k in range(3))
    loc = PersonLocalizer(CAM.config)
    assert loc.update([kp], np.full((480, 640), 3.0), pose, 0.0) is not None


def test_no_centre_no_measurement(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    kp = CAM.synthetic_keypoints(None, pose, (3.0, 0.0, math.pi), rng)
    score = kp.score.copy()
    score[[5, 11, 7]] = 0.0  # one shoulder, one hip and one elbow missing
    depth = CAM.depth_lookup(None, pose, np.array([(3.0, 0.0, math.pi)]), None)
    loc = PersonLocalizer(CAM.config)
    assert loc.update([Keypoints(kp.xy, score)], depth, pose, 0.0) is None
    assert loc.update([], None, pose, 0.05) is None


def test_distractor_does_not_steal_the_lock(rng):
    """A closer, off-centre second person walks beside the target: the lock stays."""
    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)
    ids = set()
    for k in range(60):
        target = (3.5 + 0.02 * k, 0.0, 0.0)
        other = (2.5 + 0.01 * k, 1.0 - 0.01 * k, -0.3)  # closer, drifting toward the centre
        m = loc.update(*_frame(pose, [other, target], rng), pose, 0.05 * k)
        if m is not None:
            ids.add(m.track_id)
            assert math.hypot(m.x - target[0], m.y - target[1]) < 0.1
    assert len(ids) == 1 and loc.locked_id in ids


def test_reacquires_the_target_not_the_distractor(rng):
    """The target disappears for 0.5 s (its track dies); the distractor stays in view."""
    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config, start_wait=0.0)  # a lone person off the centre
    other = (3.0, 1.1, math.pi)
    first_id = None
    got_after = 0
    for k in range(50):
        target = (3.0, -0.9 + 0.01 * k, math.pi)
        people = [other] if 10 <= k < 20 else [target, other]
        m = loc.update(*_frame(pose, people, rng), pose, 0.05 * k)
        if k < 10 and m is not None:
            first_id = m.track_id
        if 10 <= k < 20:
            assert m is None  # nothing but the distractor: no measurement
        if m is not None:
            assert math.hypot(m.x - target[0], m.y - target[1]) < 0.1
            got_after += k >= 20
    assert first_id is not None and got_after >= 25
    assert loc.locked_id is not None and loc.locked_id != first_id  # a new track, re-acquired


def test_the_first_lock_waits_for_the_person_in_front_when_they_were_missed_at_first(rng):
    """random-42: the target, in front of the robot, was missed in the first frames, and a
    walker 18 deg to the side took the first lock. Within START_WAIT of the first detection
    only a track near the image centre may take the first lock: the walker is never measured,
    and from the target's appearance on only the target is."""
    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)
    target, other = (1.3, 0.0, math.pi), (3.9, 1.25, math.pi)
    ms = [loc.update(*_frame(pose, [other] if k < 3 else [target, other], rng), pose, 0.033 * k)
          for k in range(15)]
    assert all(m is None for m in ms[:3])  # the walker, the only one seen: no lock yet
    got = [m for m in ms if m is not None]
    assert len(got) >= 8 and all(abs(m.y) < 0.1 and abs(m.x - 1.3) < 0.1 for m in got)
    # nobody near the centre within START_WAIT: the walker to the side takes the lock then,
    # and keeps it when someone appears in front later
    loc = PersonLocalizer(CAM.config)
    ms = [loc.update(*_frame(pose, [other] if k < 40 else [target, other], rng), pose, 0.033 * k)
          for k in range(50)]
    first = next(k for k, m in enumerate(ms) if m is not None)
    assert 0.033 * first >= START_WAIT - 0.04
    assert all(abs(m.y - 1.25) < 0.1 for m in ms if m is not None)


def test_reset_forgets_the_lock(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)
    for k in range(5):
        loc.update(*_frame(pose, [(3.0, 0.0, math.pi)], rng), pose, 0.05 * k)
    assert loc.locked_id == 1
    loc.reset()
    assert loc.locked_id is None and len(loc.tracker) == 0


def test_rotating_robot_keeps_the_track(rng):
    """A robot turning at its top rate (1.5 rad/s) past a person 6 m away keeps one track.

    Each frame shifts the person's box by ~46 px, more than its width: without the
    yaw-stabilised columns SORT's IoU association fails (measured: 2 of 12 frames measured).
    """
    target = (6.0, 0.0, math.pi)
    loc = PersonLocalizer(CAM.config, start_wait=0.0)  # a lone person off the centre
    hfov = CAM.config.hfov
    frames, measured, ids = 0, 0, set()
    for k in range(40):
        yaw = -0.45 * hfov + 1.5 * 0.05 * k  # sweeps the person across the whole image
        if yaw > 0.45 * hfov:
            break
        pose = Pose2D(0.0, 0.0, yaw)
        m = loc.update(*_frame(pose, [target], rng), pose, 0.05 * k)
        frames += 1
        if m is not None:
            measured += 1
            ids.add(m.track_id)
            assert math.hypot(m.x - 6.0, m.y) < 0.3
    assert frames >= 10
    assert measured >= frames - 1
    assert ids == {1}


def test_cost_and_velocity_in_scalars_equal_the_array_forms(rng) -> None:
    """_cost and _emit's velocity (scalar code) equal the array expressions they replaced."""
    from rldwa.perception.pipeline import PREDICT_FOR
    loc = PersonLocalizer(CAM.config)
    t = 0.0
    p = np.array([1.0, 2.0])
    loc._emit(p, 1, t, (0.0, 0.0, 0.0))
    for k in range(300):
        t += float(rng.choice([0.03, 0.1, 0.5, 1.2]))
        step = rng.normal(0, 0.3 if k % 7 else 5.0, 2)
        if k % 50 == 3:
            step[0] = np.nan
        p = loc._last_xy + step if np.isfinite(loc._last_xy).all() else np.array([1.0, 2.0])
        elapsed = max(t - loc._last_stamp, 0.0)
        gate = loc.reacquire_gate + loc.max_person_speed * elapsed
        predicted = loc._last_xy + loc._velocity * min(elapsed, PREDICT_FOR)
        want = float(np.hypot(*(p - predicted))) / gate
        got = loc._cost(p, None, t)
        assert got == want or (want > 1.0 and got == math.inf) or (
            math.isnan(want) and math.isnan(got))
        dt = t - loc._last_stamp
        v = 0.7 * loc._velocity + 0.3 * (p - loc._last_xy) / dt
        speed = float(np.hypot(*v))
        want_v = v if speed <= loc.max_person_speed else v * (loc.max_person_speed / speed)
        loc._emit(p, 1, t, (0.0, 0.0, 0.0))
        if 0.0 < dt <= 1.0:
            assert np.array_equal(loc._velocity, want_v, equal_nan=True)
        else:
            assert np.array_equal(loc._velocity, np.zeros(2))


def _turns_back_close(loc: PersonLocalizer, rng, stranger: bool = False) -> list:
    """A person 0.9 m ahead walks across and turns back at frame 20 (30 Hz); SORT's box
    prediction misses them and a new track starts. ``stranger``: someone else steps into view
    2 m away at the same time. Returns (frame, measurement) pairs."""
    pose, out = Pose2D(0.0, 0.0, 0.0), []
    pos, v = np.array([0.9, 0.0]), np.array([-0.3, 0.5])
    for k in range(45):
        if k == 20:
            v = -v
        pos = pos + v / 30.0
        people = [(pos[0], pos[1], math.atan2(v[1], v[0]))]
        if stranger and k >= 20:
            people.append((2.2, -0.6, math.pi))
        out.append((k, loc.update(*_frame(pose, people, rng), pose, k / 30.0)))
    return out


def test_a_new_track_of_the_person_takes_over_a_coasting_lock(rng):
    """random-147: the lock waited 0.4 s for the coasting track of a person who turned back at
    close range, though the new track was them; the estimate ran off and the robot lost them."""
    from rldwa.config import load_config

    tracking = load_config({}, profile="real").tracking
    first = {}
    for take_over in (True, False):
        loc = PersonLocalizer(CAM.config, tracking=tracking, start_wait=0.0)
        if not take_over:
            loc._take_over = lambda *a, **k: None  # type: ignore[method-assign]
        meas = _turns_back_close(loc, np.random.default_rng(0))
        assert meas[5][1] is not None and meas[5][1].track_id == 1
        after = [(k, m) for k, m in meas if k >= 20 and m is not None and m.track_id != 1]
        first[take_over] = after[0][0]
        assert all(math.hypot(m.x - 0.9, m.y) < 1.0 for _, m in after)  # the person, ~0.9 m
    assert first[True] + 6 <= first[False]
    # a stranger appearing at the same time, 1.3 m from where the person is predicted: not them
    loc = PersonLocalizer(CAM.config, tracking=tracking, start_wait=0.0)
    meas = _turns_back_close(loc, np.random.default_rng(0), stranger=True)
    assert all(m is None or math.hypot(m.x - 2.2, m.y + 0.6) > 0.5 for _, m in meas)
