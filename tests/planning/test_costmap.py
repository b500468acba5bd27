"""Costmap: Nav2 inflation-layer values and the scan's obstacle points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.config import CostmapConfig, RobotConfig
from rldwa.planning.costmap import (
    INSCRIBED,
    LETHAL,
    Costmap,
    inflation_cost,
    scan_points,
)
from rldwa.types import LaserScan
from rldwa.world.grid import OccupancyGrid


def test_inflation_levels_follow_nav2() -> None:
    r, R, k = 0.22, 0.55, 3.0
    d = np.array([0.0, 0.1, 0.22, 0.2201, 0.3, 0.55, 0.5501, 2.0])
    c = inflation_cost(d, r, R, k)
    assert c.dtype == np.uint8
    assert c[:3].tolist() == [INSCRIBED] * 3
    assert c[3] == math.floor(252 * math.exp(-k * (0.2201 - r)))
    assert c[4] == math.floor(252 * math.exp(-k * (0.3 - r)))
    assert c[5] == math.floor(252 * math.exp(-k * (0.55 - r)))
    assert c[6] == 0 and c[7] == 0
    assert np.all(np.diff(c.astype(int)) <= 0)  # non-increasing with distance


def test_costmap_cells(box_world: OccupancyGrid) -> None:
    cm = Costmap.from_grid(box_world, RobotConfig(radius=0.22), CostmapConfig(0.55, 3.0))
    assert cm.cost.shape == box_world.shape
    assert np.all(cm.cost[box_world.obstacle_mask] == LETHAL)
    d = box_world.distance_field()
    free = ~box_world.obstacle_mask
    assert np.all(cm.cost[free & (d <= 0.22)] == INSCRIBED)
    assert np.all(cm.cost[free & (d > 0.55)] == 0)
    mid = free & (d > 0.22) & (d <= 0.55)
    assert mid.any()
    assert np.all((cm.cost[mid] > 0) & (cm.cost[mid] < INSCRIBED))
    # The block's centre is lethal; the room centre-left is free.
    assert cm.cost_at(np.array([3.0, 2.0])) == LETHAL
    assert cm.cost_at(np.array([1.2, 2.0])) == 0
    assert cm.cost_at(np.array([-1.0, 2.0])) == LETHAL  # off the map, unknown blocks
    assert cm.free_mask[box_world.world_to_cell(np.array([1.2, 2.0]))]
    pts = cm.local_obstacles(_scan(np.full(8, 1.0)), (1.2, 2.0, 0.0))
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 1.2, pts[:, 1] - 2.0), 1.0)


def test_nearest_free_cell(box_world: OccupancyGrid) -> None:
    cm = Costmap.from_grid(box_world, RobotConfig())
    row, col = (int(v) for v in box_world.world_to_cell(np.array([3.0, 2.0])))  # block centre
    r2, c2 = cm.nearest_free_cell(row, col)
    assert cm.cost[r2, c2] < INSCRIBED
    xy = box_world.cell_to_world(r2, c2)
    assert 0.7 <= np.hypot(*(xy - [3.0, 2.0])) <= 0.85  # 0.5 to the block edge + 0.22 + a cell
    free = box_world.world_to_cell(np.array([1.2, 2.0]))
    assert cm.nearest_free_cell(int(free[0]), int(free[1])) == (int(free[0]), int(free[1]))


def _scan(ranges: np.ndarray) -> LaserScan:
    n = len(ranges)
    return LaserScan(np.asarray(ranges, float), -math.pi, 2 * math.pi / max(n, 1), 0.15, 12.0)


def test_scan_points_transform_and_filter() -> None:
    r = np.full(4, 2.0)
    r[1] = np.nan
    r[2] = 0.1  # below range_min
    pts = scan_points(_scan(r), (1.0, 2.0, math.pi / 2))
    # beams at -pi and +pi/2 (angle_min + 3 * pi/2), rotated by +pi/2
    expect = np.array([[1.0 + 2.0 * math.cos(-math.pi / 2), 2.0 + 2.0 * math.sin(-math.pi / 2)],
                       [1.0 + 2.0 * math.cos(math.pi), 2.0 + 2.0 * math.sin(math.pi)]])
    np.testing.assert_allclose(pts, expect, atol=1e-12)
    assert scan_points(_scan(r), (np.nan, 0.0, 0.0)).shape == (0, 2)
    assert scan_points(_scan(np.empty(0)), (0.0, 0.0, 0.0)).shape == (0, 2)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                          st.sampled_from([0.0, -1.0, 0.149, 0.15, 12.0, 12.01])),
                min_size=0, max_size=50))
def test_scan_points_only_valid_finite(values: list[float]) -> None:
    r = np.array(values, dtype=float)
    pts = scan_points(_scan(r), (0.5, -0.5, 0.3))
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= 0.15) & (r <= 12.0)
    close = np.isneginf(r)  # REP 117: an object closer than range_min, kept at range_min
    assert pts.shape == (int(valid.sum() + close.sum()), 2)
    assert np.isfinite(pts).all()
    if len(pts):
        dist = np.hypot(pts[:, 0] - 0.5, pts[:, 1] + 0.5)
        want = np.concatenate((r[valid], np.full(int(close.sum()), 0.15)))
        np.testing.assert_allclose(np.sort(dist), np.sort(want), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("radius", [0.1, 0.3])
def test_inscribed_radius_is_robot_radius(box_world: OccupancyGrid, radius: float) -> None:
    cm = Costmap.from_grid(box_world, RobotConfig(radius=radius))
    d = box_world.distance_field()
    free = ~box_world.obstacle_mask
    assert np.all((cm.cost[free] == INSCRIBED) == (d[free] <= radius))
