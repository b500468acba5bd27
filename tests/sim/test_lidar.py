"""LiDAR: geometric ranges in a known room, the person disc, noise, REP 117 infinities."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import worlds
from rldwa.config import LidarConfig
from rldwa.geometry import Pose2D
from rldwa.sim.lidar import Lidar, scan_reference, true_ranges_reference
from rldwa.world.grid import OccupancyGrid

CFG = LidarConfig()


def _box_world() -> OccupancyGrid:
    # hypothesis tests cannot take function-scoped fixtures
    return worlds.box_world()


BOX = _box_world()


def _ray_box(px, py, ang, x0, y0, x1, y1, inside: bool) -> np.ndarray:
    """Distance along rays from (px, py) to an axis-aligned box boundary (slab method)."""
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx0, tx1 = (x0 - px) / c, (x1 - px) / c
        ty0, ty1 = (y0 - py) / s, (y1 - py) / s
    tmin = np.maximum(np.minimum(tx0, tx1), np.minimum(ty0, ty1))
    tmax = np.minimum(np.maximum(tx0, tx1), np.maximum(ty0, ty1))
    if inside:  # leaving the room's interior
        return tmax
    return np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)


def _geometric(pose: Pose2D, angles: np.ndarray) -> np.ndarray:
    world = pose.theta + angles
    walls = _ray_box(pose.x, pose.y, world, 0.1, 0.1, 5.9, 3.9, inside=True)
    block = _ray_box(pose.x, pose.y, world, 2.5, 1.5, 3.5, 2.5, inside=False)
    return np.minimum(walls, block)


def test_beam_layout_full_turn_ccw():
    lidar = Lidar(CFG)
    assert lidar.angle_min == pytest.approx(-math.pi)
    assert lidar.angle_increment == pytest.approx(2 * math.pi / 360)
    assert lidar.angles[-1] < math.pi
    assert np.all(np.diff(lidar.angles) > 0)
    partial = Lidar(LidarConfig(beams=5, fov=math.pi))
    np.testing.assert_allclose(partial.angles, np.linspace(-math.pi / 2, math.pi / 2, 5))


@pytest.mark.parametrize("pose", [Pose2D(1.0, 1.0, 0.3), Pose2D(4.7, 3.1, -2.0),
                                  Pose2D(1.3, 2.9, 1.0)])
def test_box_world_scan_matches_geometry_within_noise(box_world, pose, rng):
    lidar = Lidar(CFG)
    scan = lidar.scan(box_world, pose, rng)
    want = _geometric(pose, lidar.angles)
    assert np.all(np.isfinite(scan.ranges))  # every wall is within 12 m
    err = scan.ranges - want
    # Noise sigma 0.01 m; the walls and block lie on cell edges, so the grid adds ~no error.
    assert np.max(np.abs(err)) < 5 * CFG.noise_std
    assert abs(np.mean(err)) < 3 * CFG.noise_std / math.sqrt(len(err)) + 1e-3
    assert np.std(err) == pytest.approx(CFG.noise_std, rel=0.2)
    clean = lidar.scan(box_world, pose, None)
    np.testing.assert_allclose(clean.ranges, want, atol=1e-6)
    assert scan.angle_min == lidar.angle_min and scan.range_max == CFG.range_max


def test_person_disc_at_right_bearing_and_range(box_world):
    lidar = Lidar(CFG)
    pose = Pose2D(1.0, 3.0, -0.4)
    person = np.array([[2.2, 3.0, 0.25]])  # 1.2 m ahead in the world, 0.4 rad left of heading
    r = lidar.scan(box_world, pose, None, person).ranges
    without = lidar.scan(box_world, pose, None).ranges
    hit = np.flatnonzero(r < without - 1e-9)
    assert hit.size > 0
    bearings = lidar.angles[hit]
    # The disc subtends +-asin(0.25 / 1.2) around the bearing 0.4 rad.
    half = math.asin(0.25 / 1.2)
    assert np.all(np.abs(bearings - 0.4) <= half + lidar.angle_increment)
    assert bearings.min() < 0.4 - half + 2 * lidar.angle_increment
    assert bearings.max() > 0.4 + half - 2 * lidar.angle_increment
    k = int(np.argmin(np.abs(lidar.angles - 0.4)))
    assert k in hit
    # Closed form for beam k: t = t_c - sqrt(r^2 - h^2).
    a = lidar.angles[k] - 0.4
    tc, h = 1.2 * math.cos(a), 1.2 * math.sin(a)
    assert r[k] == pytest.approx(tc - math.sqrt(0.25**2 - h**2), abs=1e-9)
    assert r[hit].min() == pytest.approx(1.2 - 0.25, abs=0.01)


def test_person_behind_wall_not_seen_and_infinities(box_world):
    lidar = Lidar(CFG)
    pose = Pose2D(1.0, 2.0, 0.0)
    behind_block = np.array([[4.5, 2.0, 0.25]])  # the block (x 2.5-3.5) hides it
    np.testing.assert_array_equal(
        lidar.scan(box_world, pose, None, behind_block).ranges, lidar.scan(box_world, pose).ranges
    )
    short = Lidar(LidarConfig(range_max=0.5))
    r = short.scan(box_world, Pose2D(1.5, 1.0, 0.0), np.random.default_rng(0)).ranges
    assert np.all(r == np.inf)  # nothing within 0.5 m: no return
    inside = lidar.scan(box_world, pose, None, np.array([[1.05, 2.0, 0.25]])).ranges
    assert np.all(inside == -np.inf)  # sensor inside the disc: every return too close


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-1.0, 7.0), y=st.floats(-1.0, 5.0), th=st.floats(-4.0, 4.0),
    discs=st.lists(st.tuples(st.floats(-1, 7), st.floats(-1, 5), st.floats(0.05, 1.0)),
                   max_size=3),
    seed=st.integers(0, 2**32 - 1),
)
def test_compiled_scan_equals_reference_and_is_nan_free(x, y, th, discs, seed):
    lidar = Lidar(CFG)
    d = np.array(discs, dtype=float).reshape(-1, 3)
    pose = Pose2D(x, y, th)
    scan = lidar.scan(BOX, pose, np.random.default_rng(seed), d)
    noise = np.random.default_rng(seed).standard_normal(CFG.beams) * CFG.noise_std
    ref = scan_reference(CFG, BOX, pose, noise, d)
    assert not np.any(np.isnan(scan.ranges))
    np.testing.assert_allclose(scan.ranges, ref, atol=1e-9)
    true = true_ranges_reference(BOX, pose, lidar.angles, CFG.range_max, d)
    assert np.all((true >= 0) & (true <= CFG.range_max))


def test_small_house_scan_sane(small_house, rng):
    lidar = Lidar(CFG)
    free = np.argwhere(small_house.distance_field() > 0.5)
    rows, cols = free[rng.integers(0, len(free), 20)].T
    for x, y in small_house.cell_to_world(rows, cols):
        s = lidar.scan(small_house, Pose2D(x, y, 0.0), rng)
        assert not np.any(np.isnan(s.ranges))
        valid = s.valid_mask()
        assert valid.any()
        assert np.all(s.ranges[valid] >= 0.5 - 5 * CFG.noise_std)  # clearance bounds the ranges
