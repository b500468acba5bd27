"""The free-square table behind the ray caster, and the traversal's exactness it buys."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from rldwa.world.grid import FREE, OccupancyGrid
from rldwa.world.raycast import QUADRANTS, cast_rays, cast_rays_reference, free_squares


def _brute_square(blocked: np.ndarray, i: int, j: int, sx: int, sy: int) -> int:
    """Largest s: cells (i + a sx, j + b sy), 0 <= a, b < s, all in the map and free."""
    h, w = blocked.shape
    s = 0
    while True:
        n = s + 1
        cols = [i + a * sx for a in range(n)]
        rows = [j + b * sy for b in range(n)]
        if min(cols) < 0 or max(cols) >= w or min(rows) < 0 or max(rows) >= h:
            return s
        if blocked[np.ix_(rows, cols)].any():
            return s
        s = n


@settings(max_examples=40, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 9), st.integers(1, 9)),
              elements=st.booleans()))
def test_free_squares_match_brute_force(blocked: np.ndarray) -> None:
    sq = free_squares(blocked)
    assert sq.shape == (4, *blocked.shape) and sq.dtype == np.uint8
    h, w = blocked.shape
    for q, (sx, sy) in enumerate(QUADRANTS):
        for j in range(h):
            for i in range(w):
                assert sq[q, j, i] == _brute_square(blocked, i, j, sx, sy), (q, i, j)


def test_free_squares_cap_at_255() -> None:
    sq = free_squares(np.zeros((300, 300), bool))
    assert sq.max() == 255 and sq[0, 0, 0] == 255 and sq[0, 299, 299] == 1


def test_traversal_is_bitwise_the_reference_on_the_small_house(
    small_house: OccupancyGrid, rng: np.random.Generator
) -> None:
    # Every step ends on a grid line computed from the origin, as the reference's crossings are:
    # off grid vertices the two agree to the bit (the distance-field march agreed on ~27 %).
    g = small_house
    free = np.argwhere(g.data == FREE)
    angles = rng.uniform(-math.pi, math.pi, 360)
    equal = total = 0
    for idx in rng.integers(0, len(free), 8):
        x, y = g.cell_to_world(*free[idx]) + rng.uniform(-0.02, 0.02, 2)
        fast = g.cast_rays(x, y, angles, 12.0)
        ref = cast_rays_reference(g.obstacle_mask, g.origin, g.resolution, x, y, angles, 12.0)
        equal += int((fast == ref).sum())
        total += len(angles)
    assert equal == total


def test_a_diagonal_wall_of_touching_cells_is_closed() -> None:
    # Cells (5, 4) and (4, 5) touch only at the vertex (5, 5); a ray along the diagonal from the
    # centre of (2, 2) meets that vertex exactly and must stop there (both implementations).
    g = _grid_with_cells((4, 5), (5, 4))
    x = y = 0.25
    a = np.array([math.pi / 4])
    squares = g.raycast_arrays()[1]
    fast = cast_rays(squares, g.origin, g.resolution, x, y, a, 5.0)
    ref = cast_rays_reference(g.obstacle_mask, g.origin, g.resolution, x, y, a, 5.0)
    np.testing.assert_allclose(fast, math.hypot(0.25, 0.25), atol=1e-12)
    assert fast[0] == ref[0]
    # with one of the two cells free, the ray passes the vertex and goes on to the map's edge
    g = _grid_with_cells((4, 5))
    fast = cast_rays(g.raycast_arrays()[1], g.origin, g.resolution, x, y, a, 5.0)
    assert fast[0] > 1.0


def _grid_with_cells(*cells: tuple[int, int]) -> OccupancyGrid:
    """A free 1 m x 1 m grid at 0.1 m with the given (row, col) cells occupied."""
    data = np.zeros((10, 10), np.int8)
    for row, col in cells:
        data[row, col] = 100
    return OccupancyGrid(data, 0.1, (0.0, 0.0))


def test_a_ray_from_a_grid_line_starts_in_the_cell_it_enters() -> None:
    # Found by hypothesis: from (1.0, 4.0) on the top edge of a 6 m x 4 m map, a ray pointing
    # into the map (a = 4 rad) is free for 1 m; the kernel used to take the cell above the edge
    # (outside: range 0). The same holds on interior grid lines and at a block's face.
    g = OccupancyGrid.empty((6.0, 4.0), 0.05)
    g.add_rect(2.5, 1.5, 3.5, 2.5)
    cases = [(1.0, 4.0, 4.0), (6.0, 1.0, 4.0), (0.0, 1.0, 4.0), (1.0, 0.0, -1.0),
             (2.5, 2.0, math.pi), (2.5, 2.0, 0.0), (1.0, 1.0, 2.5), (1.0, 1.0, -2.5)]
    squares = g.raycast_arrays()[1]
    for x, y, a in cases:
        fast = cast_rays(squares, g.origin, g.resolution, x, y, np.array([a]), 1.0)
        ref = cast_rays_reference(g.obstacle_mask, g.origin, g.resolution, x, y,
                                  np.array([a]), 1.0)
        assert fast[0] == ref[0], (x, y, a, fast[0], ref[0])
    assert cast_rays(squares, g.origin, g.resolution, 1.0, 4.0, np.array([4.0]), 1.0)[0] == 1.0
