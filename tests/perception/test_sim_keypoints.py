"""The simulator's ``keypoints`` perception: synthetic camera, reproducibility, accuracy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rldwa.config import Config, merge_config
from rldwa.errors import ConfigError
from rldwa.geometry import Pose2D
from rldwa.perception.keypoints import bbox_from_keypoints, centre_point
from rldwa.sim.camera import SKELETON, Camera
from rldwa.sim.simulator import Simulator
from rldwa.types import Command
from rldwa.world.scenario import PersonRoute, Scenario

KP_CFG = merge_config(Config(), {"sim": {"perception": "keypoints"}})
CAM = Camera(Config().camera)


def _scenario(grid, duration=6.0):
    route = PersonRoute(np.array([[2.5, 0.8], [5.0, 0.8], [5.0, 3.2], [3.8, 3.2]]), 0.5)
    return Scenario("kp", grid, Pose2D(0.8, 0.8, 0.0), route, duration)


def _follow(sim):
    p, r = sim.person_state, sim.robot_pose
    dx, dy = p.x - r.x, p.y - r.y
    b = (math.atan2(dy, dx) - r.theta + math.pi) % (2 * math.pi) - math.pi
    k = 0.8 * (math.hypot(dx, dy) - 1.2)
    return Command(k * math.cos(b), k * math.sin(b), 1.3 * b)


def _run(grid, seed):
    sim = Simulator(_scenario(grid), KP_CFG, rng=np.random.default_rng(seed))
    obs = [sim.reset()]
    while not sim.done:
        obs.append(sim.step(_follow(sim)))
    return sim, obs


def test_config_accepts_keypoints_and_rejects_others():
    assert KP_CFG.sim.perception == "keypoints"
    assert Config().sim.perception == "keypoints"  # DESIGN.md: the default in simulation
    with pytest.raises(ConfigError, match=r"sim\.perception"):
        merge_config(Config(), {"sim": {"perception": "oracle"}})


def test_keypoints_mode_is_reproducible(box_world):
    a, oa = _run(box_world, 7)
    b, ob = _run(box_world, 7)
    assert [o.person for o in oa] == [o.person for o in ob]
    la, lb = a.log.to_arrays(), b.log.to_arrays()
    for k in la:
        np.testing.assert_array_equal(la[k], lb[k])
    _, oc = _run(box_world, 8)
    assert [o.person for o in oa] != [o.person for o in oc]


def test_keypoints_mode_measures_close_to_truth(box_world):
    sim, obs = _run(box_world, 3)
    log = sim.log.to_arrays()
    errs = []
    for k, o in enumerate(obs):
        if o.person is None:
            continue
        assert o.person_visible and o.person.stamp == o.time and o.person.track_id >= 1
        errs.append(math.hypot(o.person.x - log["person"][k, 0], o.person.y - log["person"][k, 1]))
    visible = sum(o.person_visible for o in obs)
    assert visible > 50 and len(errs) >= 0.85 * visible
    assert np.mean(errs) < 0.05 and np.percentile(errs, 95) < 0.1


def test_synthetic_keypoints_geometry(rng):
    pose = Pose2D(0.0, 0.0, 0.0)
    cfg = CAM.config
    kp = CAM.synthetic_keypoints(None, pose, (3.0, 0.0, math.pi), rng)
    c = centre_point(kp)
    # shoulders at 1.45 m, 3 m away, camera at 1.2 m: C is 0.25 m above the optical axis
    assert c[0] == pytest.approx(cfg.cx, abs=4.0)
    assert c[1] == pytest.approx(cfg.cy - cfg.fy * (SKELETON[5, 2] - cfg.mount_height) / 3.0,
                                 abs=4.0)
    _, y1, _, y2 = bbox_from_keypoints(kp)
    assert (y2 - y1) == pytest.approx(1.2 * cfg.fy * 1.56 / 3.0, rel=0.05)  # ankles-eyes + 2x10 %
    # joints behind the camera, outside the image or beyond range are dropped
    behind = CAM.synthetic_keypoints(None, pose, (-3.0, 0.0, 0.0), rng)
    assert not behind.detected().any() and np.isnan(behind.xy).all()
    near = CAM.synthetic_keypoints(None, pose, (0.6, 0.0, math.pi), rng)
    assert 0 < near.detected().sum() < 17  # head and feet leave the image
    # dropout = 1 drops everything; pixel noise 0 gives the exact projection
    none = Camera(merge_config(Config(), {"camera": {"keypoint_dropout": 1.0}}).camera)
    assert not none.synthetic_keypoints(None, pose, (3.0, 0.0, 0.0), rng).detected().any()


def test_wall_hides_joints_and_depth_reads_the_wall(box_world, rng):
    # box_world has a block over x 2.5-3.5, y 1.5-2.5; the person stands behind it
    pose = Pose2D(1.0, 2.0, 0.0)
    kp = CAM.synthetic_keypoints(box_world, pose, (4.5, 2.0, math.pi), rng)
    assert not kp.detected().any()
    lookup = CAM.depth_lookup(box_world, pose, np.array([(4.5, 2.0, math.pi)]), None)
    d = lookup(np.array([320]), np.array([200]))
    assert d[0] == pytest.approx(1.5, abs=0.06)  # the block's face at x = 2.5


def test_depth_lookup_reads_body_surface_and_floor():
    pose = Pose2D(0.0, 0.0, 0.0)
    cfg = CAM.config
    lookup = CAM.depth_lookup(None, pose, np.array([(3.0, 0.0, math.pi)]), None)
    # straight ahead at 1.2 m height: torso front (forward semi-axis 0.11 m)
    assert lookup(np.array([320]), np.array([240]))[0] == pytest.approx(3.0 - 0.11, abs=0.005)
    # the bottom image row beside the person reads the floor: z = h fy / (v - cy)
    v = cfg.height - 1
    assert lookup(np.array([20]), np.array([v]))[0] == pytest.approx(
        cfg.mount_height * cfg.fy / (v + 0.5 - cfg.cy), rel=1e-9)
    # the sky (above the horizon, no walls) reads invalid
    assert lookup(np.array([20]), np.array([10]))[0] == 0.0
    # noise grows with d^2
    rng = np.random.default_rng(0)
    noisy = CAM.depth_lookup(None, pose, np.array([(6.0, 0.0, math.pi)]), rng)
    d = noisy(np.full(4000, 320), np.full(4000, 240))
    assert np.std(d) == pytest.approx(cfg.depth_noise * 5.89**2, rel=0.1)


@pytest.mark.parametrize("heading", [math.pi, math.pi / 2])
def test_a_followed_person_close_to_the_camera_is_still_located(rng, heading):
    """0.5-0.6 m in front of the camera (1.2 m up, 42 degree vertical view) the shoulders
    (1.45 m) and hips (0.95 m) are out of the image, the elbows (1.13 m) are not: for the
    followed person's track (``close``) C falls back on them and the person is located within
    8 cm of their body axis (facing the robot, or walking across its view: seen from the side
    the torso's surface is 0.18 m from the axis, not the half chest depth the localiser adds).
    With the paper's C alone (shoulders, else hips) they are not located at all there: the
    camera went blind to a person turning 0.75 m in front of the robot (``real``
    h4-door-and-back seed 4)."""
    from rldwa.perception.pipeline import PersonLocalizer

    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)

    def located(d: float, close: bool) -> np.ndarray | None:
        person = (d, 0.0, heading)
        kp = CAM.synthetic_keypoints(None, pose, person, rng)
        depth = CAM.depth_lookup(None, pose, np.array([person]), rng)
        return loc.locate(kp, depth, (0.0, 0.0, 0.0), close=close)

    for d in (0.5, 0.55, 0.6):
        p = located(d, close=True)
        assert p is not None and math.hypot(p[0] - d, p[1]) < 0.08
        assert located(d, close=False) is None


def test_the_elbows_keep_a_locked_person_but_lock_no_one_new(rng):
    """h4-door-and-back seed 4: the followed person, turning 0.75 m in front of the robot, kept
    one shoulder, one hip and both elbows in the image. The locked track goes on being measured
    (within 8 cm); a localiser that has locked no one does not lock on such half a body (a
    walker passing close in front of the robot is not taken for the target)."""
    from rldwa.perception.keypoints import Keypoints
    from rldwa.perception.pipeline import PersonLocalizer

    pose = Pose2D(0.0, 0.0, 0.0)

    def frame(d: float, half: bool, gen: np.random.Generator = rng):
        person = (d, 0.0, math.pi)
        kp = CAM.synthetic_keypoints(None, pose, person, gen)
        score = kp.score.copy()
        if half:
            score[[5, 11]] = 0.0  # the left shoulder and hip out of the image
        score[[7, 8]] = np.maximum(score[[7, 8]], 0.9)  # no drop-out of the elbows here
        return [Keypoints(kp.xy, score)], CAM.depth_lookup(None, pose, np.array([person]), gen)

    loc, fresh = PersonLocalizer(CAM.config), PersonLocalizer(CAM.config)
    other = np.random.default_rng(1)
    for k in range(10):  # locked at 1.0 m, whole body
        loc.update(*frame(1.0 - 0.01 * k, half=False), pose, k / 30.0)
    for k in range(10, 20):
        d = 1.0 - 0.01 * k
        m = loc.update(*frame(d, half=True), pose, k / 30.0)
        assert m is not None and math.hypot(m.x - d, m.y) < 0.08
        # (its own draws: its torso reading of the half body, listed in ``others``, draws depth)
        assert fresh.update(*frame(d, half=True, gen=other), pose, k / 30.0) is None


def test_a_track_is_located_once_per_frame_even_when_its_lock_is_refused(rng):
    """A locked track whose reading fails the gates (here its appearance) is measured again in
    the same frame to pick the best candidate: with the paper's C there, the close-range reading
    is that same reading, not a second depth draw (the fifteenth session's final review)."""
    from rldwa.perception.keypoints import Keypoints
    from rldwa.perception.pipeline import PersonLocalizer

    pose = Pose2D(0.0, 0.0, 0.0)
    loc = PersonLocalizer(CAM.config)
    calls = []
    locate = loc.locate

    def counted(kp, depth, robot_pose, close=False, torso=False):
        calls.append(id(kp))
        return locate(kp, depth, robot_pose, close, torso)

    loc.locate = counted
    person = (1.5, 0.0, math.pi)

    def frame():
        kp = CAM.synthetic_keypoints(None, pose, person, rng)
        score = np.maximum(kp.score, 0.9)  # the whole body: the paper's C
        return ([Keypoints(kp.xy, score)],
                CAM.depth_lookup(None, pose, np.array([person]), rng), pose)

    red, blue = np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0])
    for k in range(10):
        m = loc.update(*frame(), k / 30.0, appearance=[red])
    assert m is not None
    calls.clear()
    assert loc.update(*frame(), 10 / 30.0, appearance=[blue]) is None
    assert loc.rejected_switches == 1
    assert len(calls) == len(set(calls)) == 1
