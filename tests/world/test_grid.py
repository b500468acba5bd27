"""OccupancyGrid: rasterised shapes, distance field, ray casting, line of sight."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rldwa.errors import MapError
from rldwa.world.grid import FREE, UNKNOWN, OccupancyGrid
from rldwa.world.raycast import cast_rays_reference


def test_small_house_counts(small_house: OccupancyGrid) -> None:
    g = small_house
    assert g.shape == (500, 500)
    assert g.resolution == pytest.approx(0.05)
    assert g.origin == (-12.5, -12.5)
    assert g.counts() == {"occupied": 3442, "free": 63021, "unknown": 183537}


def test_rasterised_shapes() -> None:
    g = OccupancyGrid.empty((4.0, 4.0), 0.05)
    g.add_rect(0.5, 0.5, 1.0, 1.5)
    g.add_circle(3.0, 3.0, 0.4)
    g.add_polygon([[2.0, 0.2], [3.5, 0.2], [2.75, 1.2]])
    g.add_wall((0.2, 3.0), (1.8, 3.0), thickness=0.1)
    occ = g.is_obstacle
    assert occ(np.array([0.75, 1.0])) and not occ(np.array([1.2, 1.0]))
    assert occ(np.array([3.0, 3.35])) and not occ(np.array([3.0, 3.45]))
    assert occ(np.array([2.75, 0.5])) and not occ(np.array([2.1, 1.0]))
    assert occ(np.array([1.0, 3.0])) and not occ(np.array([1.0, 3.15]))
    # areas match the geometry to within the cell quantisation
    cell = g.resolution**2
    assert abs(np.count_nonzero(g.data) * cell - (0.5 + math.pi * 0.16 + 0.75 + 1.6 * 0.1)) < 0.15


def test_thin_wall_is_never_thinner_than_a_cell() -> None:
    g = OccupancyGrid.empty((2.0, 2.0), 0.1)
    g.add_wall((0.0, 1.03), (2.0, 1.03), thickness=0.01)
    assert not g.line_of_sight(np.array([1.0, 0.5]), np.array([1.0, 1.5]))


def test_unknown_is_obstacle_switch() -> None:
    g = OccupancyGrid.empty((2.0, 1.0), 0.1, fill=UNKNOWN)
    assert g.is_obstacle(np.array([1.0, 0.5]))
    g2 = OccupancyGrid(g.data, g.resolution, g.origin, unknown_is_obstacle=False)
    assert not g2.is_obstacle(np.array([1.0, 0.5]))
    assert not g2.is_obstacle(np.array([-5.0, 0.5]))  # outside the map counts as unknown


def test_distance_field_and_clearance(box_world: OccupancyGrid) -> None:
    # point 0.5 m left of the block's left face (x = 2.5): clearance about 0.5 m
    c = box_world.clearance(np.array([[2.0, 2.0], [2.75, 2.0], [-1.0, 0.0]]))
    assert c[0] == pytest.approx(0.5, abs=box_world.resolution)
    assert c[1] == 0.0  # inside the block
    assert c[2] == 0.0  # outside the map, unknown blocks
    empty = OccupancyGrid.empty((1.0, 1.0), 0.1)
    assert np.isinf(empty.distance_field()).all()


def test_cast_rays_geometry(box_world: OccupancyGrid) -> None:
    # From (1, 2): wall inner faces at x = 0.1 and x = 5.9; the block's left face at x = 2.5.
    r = box_world.cast_rays(1.0, 2.0, np.array([0.0, math.pi, math.pi / 2, -math.pi / 2]), 12.0)
    np.testing.assert_allclose(r, [1.5, 0.9, 1.9, 1.9], atol=box_world.resolution)
    assert box_world.cast_rays(1.0, 2.0, np.array([0.0]), 0.7)[0] == pytest.approx(0.7)


def test_cast_rays_matches_reference_beam_for_beam(
    small_house: OccupancyGrid, rng: np.random.Generator
) -> None:
    g = small_house
    free = np.argwhere(g.data == FREE)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    for idx in rng.integers(0, len(free), 6):
        x, y = g.cell_to_world(*free[idx]) + rng.uniform(-0.02, 0.02, 2)
        fast = g.cast_rays(x, y, angles, 12.0)
        ref = cast_rays_reference(g.obstacle_mask, g.origin, g.resolution, x, y, angles, 12.0)
        assert np.all(np.abs(fast - ref) <= g.resolution), np.abs(fast - ref).max()


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-0.5, 6.5),
    y=st.floats(-0.5, 4.5),
    a=st.floats(-4.0, 4.0),
    max_range=st.floats(0.0, 15.0),
)
def test_cast_rays_property_against_reference(
    x: float, y: float, a: float, max_range: float
) -> None:
    g = _BOX
    fast = g.cast_rays(x, y, np.array([a]), max_range)
    ref = cast_rays_reference(
        g.obstacle_mask, g.origin, g.resolution, x, y, np.array([a]), max_range
    )
    assert 0.0 <= fast[0] <= max_range + 1e-9
    assert abs(fast[0] - ref[0]) <= g.resolution


def _make_box() -> OccupancyGrid:
    g = OccupancyGrid.empty((6.0, 4.0), 0.05)
    g.add_rect(2.5, 1.5, 3.5, 2.5)
    g.add_circle(1.0, 1.0, 0.3)
    g.add_wall((4.0, 0.5), (5.5, 3.5), 0.1)
    return g


_BOX = _make_box()


def test_line_of_sight(box_world: OccupancyGrid) -> None:
    p0 = np.array([[1.0, 2.0], [1.0, 1.0], [1.0, 2.0]])
    p1 = np.array([[5.0, 2.0], [5.0, 1.0], [1.0, 2.0]])
    np.testing.assert_array_equal(box_world.line_of_sight(p0, p1), [False, True, True])


def test_empty_rejects_bad_size() -> None:
    with pytest.raises(MapError, match="resolution"):
        OccupancyGrid.empty((1.0, 1.0), 0.0)
    with pytest.raises(MapError, match="size"):
        OccupancyGrid.empty((0.0, 1.0), 0.1)
