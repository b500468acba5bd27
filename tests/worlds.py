"""Small worlds shared by the tests (importable where fixtures cannot reach, e.g. hypothesis)."""

from __future__ import annotations

from rldwa.world.grid import OccupancyGrid


def box_world() -> OccupancyGrid:
    """A 6 m x 4 m room with 0.1 m walls and a 1 m square block at x 2.5..3.5, y 1.5..2.5."""
    g = OccupancyGrid.empty((6.0, 4.0), 0.05)
    g.add_wall((0.05, 0.05), (5.95, 0.05), 0.1)
    g.add_wall((5.95, 0.05), (5.95, 3.95), 0.1)
    g.add_wall((5.95, 3.95), (0.05, 3.95), 0.1)
    g.add_wall((0.05, 3.95), (0.05, 0.05), 0.1)
    g.add_rect(2.5, 1.5, 3.5, 2.5)
    return g
