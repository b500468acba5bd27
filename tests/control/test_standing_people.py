"""Standing people: person-wide scan segments off the static map join the personal space."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import Config
from rldwa.control import follower as follower_module
from rldwa.control.follower import FollowerInput, PersonFollower
from rldwa.control.standing_people import (
    CLEAR_OF_MAP,
    standing_people,
    standing_people_reference,
)
from rldwa.geometry import integrate_twist
from rldwa.planning.costmap import Costmap
from rldwa.types import LaserScan, Odometry, PersonMeasurement
from rldwa.world.grid import OccupancyGrid

N_BEAMS = 360
BODY = 0.25  # m, the simulated person's radius


def _room() -> OccupancyGrid:
    g = OccupancyGrid.empty((8.0, 4.0), 0.05)
    for a, b in [((0, 0), (8, 0)), ((8, 0), (8, 4)), ((8, 4), (0, 4)), ((0, 4), (0, 0))]:
        g.add_wall(a, b, 0.1)
    g.add_circle(2.0, 0.9, 0.15)  # a mapped post
    return g


def _costmap(grid: OccupancyGrid) -> Costmap:
    return Costmap.from_grid(grid, Config().robot)


def _scan(world: OccupancyGrid, pose, t: float) -> LaserScan:
    inc = 2 * math.pi / N_BEAMS
    rel = -math.pi + inc * np.arange(N_BEAMS)
    r = world.cast_rays(pose[0], pose[1], rel + pose[2], 12.0)
    return LaserScan(np.asarray(r, dtype=float), -math.pi, inc, 0.15, 12.0, t)


def test_a_person_off_the_map_is_reported_and_a_mapped_post_is_not():
    room = _room()
    world = room.copy()
    world.add_circle(2.0, 2.6, BODY)  # someone standing, not in the map
    pose = (1.0, 2.0, 0.3)
    found = standing_people(_scan(world, pose, 0.0), pose, _costmap(room))
    assert len(found) == 1
    assert math.hypot(found[0, 0] - 2.0, found[0, 1] - 2.6) < 0.1
    # the post alone (in the map) and the walls give nothing
    assert len(standing_people(_scan(room, pose, 0.0), pose, _costmap(room))) == 0


@pytest.mark.parametrize("offset", [0.0, 0.04, 0.08])
def test_a_localisation_error_of_a_few_cm_does_not_turn_the_map_into_people(offset):
    """The scan placed with a map pose ``offset`` m off: walls and the post stay furniture."""
    room = _room()
    true_pose = (1.0, 2.0, 0.3)
    believed = (1.0 + offset, 2.0 - offset, 0.3 + offset / 4)
    assert len(standing_people(_scan(room, true_pose, 0.0), believed, _costmap(room))) == 0
    assert CLEAR_OF_MAP > 2 * offset


def _pass_a_standing_person(monkeypatch, detect: bool) -> tuple[float, float]:
    """The robot follows a person standing at (6, 2); a bystander stands at (3.5, 2.45) beside
    the straight way, outside the camera's knowledge (no measurement of them): the closest
    robot-bystander distance and the robot's final distance to the target, m."""
    if not detect:
        monkeypatch.setattr(follower_module, "standing_people",
                            lambda *a, **k: np.empty((0, 2)))
    room = _room()
    world = room.copy()
    bystander = (3.5, 2.45)
    world.add_circle(*bystander, BODY)
    target = (6.0, 2.0)
    world.add_circle(*target, BODY)
    f = PersonFollower(room, Config(), "omni")
    x, y, th = 1.0, 2.0, 0.0
    closest = math.inf
    dt = 0.05
    cmd = (0.0, 0.0, 0.0)
    for k in range(200):
        t = k * dt
        odom = Odometry(x, y, th, *cmd, stamp=t)
        scan = _scan(world, (x, y, th), t)
        out = f.step(FollowerInput(t, odom, scan, PersonMeasurement(*target, t)))
        cmd = (out.command.vx, out.command.vy, out.command.omega)
        nx, ny, nth = integrate_twist(x, y, th, *cmd, dt)
        x, y, th = float(nx), float(ny), float(nth)
        closest = min(closest, math.hypot(x - bystander[0], y - bystander[1]))
    return closest, math.hypot(x - target[0], y - target[1])


def test_the_robot_keeps_its_distance_from_a_person_standing_beside_its_way(monkeypatch):
    """random-460 / random-135 (``real``, sixteenth session): a walker standing or milling
    beside the path, outside the camera's view, was passed at 0.45 m between centres. Seen in
    the scan, the plan goes round them at the personal-space distance (0.8 m)."""
    closest, final = _pass_a_standing_person(monkeypatch, detect=True)
    assert closest >= 0.75
    assert final < 1.5


def test_without_the_standing_people_the_robot_grazes_them(monkeypatch):
    closest, final = _pass_a_standing_person(monkeypatch, detect=False)
    assert closest < 0.6
    assert final < 1.5


def test_a_ring_of_returns_round_the_sensor_is_no_person():
    """REP 117: every beam ``-inf`` (something closer than ``range_min``) is a ring round the
    robot, one segment of width 0: not a person standing where the robot is."""
    room = _room()
    pose = (1.0, 2.0, 0.0)
    scan = LaserScan(np.full(N_BEAMS, -np.inf), -math.pi, 2 * math.pi / N_BEAMS, 0.15, 12.0, 0.0)
    assert len(standing_people(scan, pose, _costmap(room))) == 0


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), bad=st.floats(0.0, 0.3))
def test_the_compiled_filter_equals_the_numpy_reference(seed, bad):
    """Random rooms with people and posts, random poses, beams NaN / +-inf at random."""
    rng = np.random.default_rng(seed)
    room = _room()
    world = room.copy()
    for _ in range(rng.integers(0, 5)):
        world.add_circle(*rng.uniform((0.5, 0.5), (7.5, 3.5)), rng.uniform(0.05, 0.35))
    pose = (*rng.uniform((0.4, 0.4), (7.6, 3.6)), rng.uniform(-math.pi, math.pi))
    scan = _scan(world, pose, 0.0)
    r = scan.ranges.copy()
    hit = rng.random(len(r)) < bad
    r[hit] = rng.choice([np.nan, np.inf, -np.inf], int(hit.sum()))
    scan = scan._replace(ranges=r)
    fast = standing_people(scan, pose, _costmap(room))
    slow = standing_people_reference(scan, pose, _costmap(room))
    assert fast.shape == slow.shape
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
