"""Camera visibility: field of view, range and line of sight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rldwa.config import CameraConfig
from rldwa.errors import ScenarioError
from rldwa.geometry import Pose2D
from rldwa.sim.camera import Camera
from rldwa.sim.person import WalkingPerson
from rldwa.world.grid import OccupancyGrid

CAM = Camera(CameraConfig())


def test_hfov_is_about_55_degrees():
    assert math.degrees(2 * CAM.half_fov) == pytest.approx(55.0, abs=1.0)


def test_in_front_visible_behind_not(box_world):
    pose = Pose2D(1.0, 3.0, 0.0)
    assert CAM.sees(box_world, pose, (2.0, 3.0))
    assert not CAM.sees(box_world, pose, (0.5, 3.0))  # behind the robot
    turned = Pose2D(1.0, 3.0, math.pi)
    assert CAM.sees(box_world, turned, (0.5, 3.0))
    assert not CAM.sees(box_world, turned, (2.0, 3.0))


def test_field_of_view_edge(box_world):
    pose = Pose2D(1.0, 2.0, 0.3)
    for frac, want in ((0.95, True), (-0.95, True), (1.05, False), (-1.05, False)):
        b = 0.3 + frac * CAM.half_fov
        target = (1.0 + 1.0 * math.cos(b), 2.0 + 1.0 * math.sin(b))
        assert CAM.sees(box_world, pose, target) is want, frac
        bearing, rng = CAM.bearing_and_range(pose, target)
        assert bearing == pytest.approx(frac * CAM.half_fov)
        assert rng == pytest.approx(1.0)


def test_range_limits():
    g = OccupancyGrid.empty((20.0, 4.0), 0.05)
    pose = Pose2D(1.0, 2.0, 0.0)
    assert CAM.sees(g, pose, (1.0 + 7.9, 2.0))
    assert not CAM.sees(g, pose, (1.0 + 8.1, 2.0))  # beyond range_max
    assert not CAM.sees(g, pose, (1.0 + 0.2, 2.0))  # closer than range_min


def test_behind_wall_not_visible(box_world):
    pose = Pose2D(1.0, 2.0, 0.0)
    assert CAM.in_frustum(pose, (4.5, 2.0))
    assert not CAM.sees(box_world, pose, (4.5, 2.0))  # the 1 m block is in the way
    assert CAM.sees(box_world, pose, (2.2, 2.0))


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    poses=st.lists(st.tuples(st.floats(0.2, 5.8), st.floats(0.2, 3.8), st.floats(-4, 4)),
                   min_size=1, max_size=20),
    seed=st.integers(0, 1000),
)
def test_sees_many_equals_sees(box_world, poses, seed):
    g = box_world  # read only, so sharing it across examples is safe
    p = np.array(poses)
    t = np.random.default_rng(seed).uniform([0.2, 0.2], [5.8, 3.8], size=(len(p), 2))
    many = CAM.sees_many(g, p, t)
    one = [CAM.sees(g, Pose2D(*pi), tuple(ti)) for pi, ti in zip(p, t, strict=True)]
    np.testing.assert_array_equal(many, one)


def test_s4_wall_hides_the_person_for_part_of_the_route():
    scenario_mod = pytest.importorskip("rldwa.world.scenario")
    if not hasattr(scenario_mod, "load_scenario"):
        pytest.skip("load_scenario not available yet")
    try:
        sc = scenario_mod.load_scenario("s4-wall")
    except ScenarioError as exc:
        if "unknown scenario" not in str(exc):
            raise
        pytest.skip("scenario s4-wall not available yet")
    person = WalkingPerson(sc.person, 0.25)
    start = sc.robot_start
    assert CAM.sees(sc.grid, start, person.state(0.0)[:2])  # visible at the start
    ts = np.arange(0.0, person.finish_time, 0.25)
    xy = person.positions(ts)
    los = sc.grid.line_of_sight(np.broadcast_to([start.x, start.y], xy.shape), xy)
    assert not los.all()  # hidden behind the wall for some part of the route
    assert los.any()
