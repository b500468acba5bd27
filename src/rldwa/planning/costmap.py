"""The inflated static costmap (Nav2 inflation layer semantics) and the scan's obstacle points.

Cost values follow ``nav2_costmap_2d``::

    254  LETHAL     the cell is an obstacle
    253  INSCRIBED  d <= r_ins             (the robot's centre here means the footprint touches)
    252 exp(-k (d - r_ins))                for r_ins < d <= inflation_radius
    0                                      beyond inflation_radius

with ``d`` the distance from the cell centre to the nearest obstacle cell centre (the grid's
Euclidean distance field, m), ``r_ins`` the robot radius and ``k`` ``cost_scaling_factor`` (1/m).
As in Nav2 the decayed cost is truncated to an integer.

The person is not on the static map: it shows up in the current :class:`~rldwa.types.LaserScan`,
whose returns, transformed to the map frame by :func:`scan_points`, are the local planner's dynamic
obstacles (Nav2's obstacle layer).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from rldwa.config import CostmapConfig, RobotConfig
from rldwa.planning import path_kernels
from rldwa.types import LaserScan
from rldwa.world.grid import OccupancyGrid

LETHAL = 254
INSCRIBED = 253
MAX_NON_OBSTACLE = 252
FREE_SPACE = 0


def inflation_cost(
    distance: np.ndarray | float,
    inscribed_radius: float,
    inflation_radius: float,
    cost_scaling_factor: float,
) -> np.ndarray:
    """Nav2's inflation cost of a distance to the nearest obstacle (no lethal level).

    ``253`` for ``d <= r_ins``; ``floor(252 exp(-k (d - r_ins)))`` for ``r_ins < d <=
    inflation_radius``; ``0`` beyond. Vectorised over ``distance`` (m); returns uint8.
    """
    d = np.asarray(distance, dtype=float)
    decay = np.floor(MAX_NON_OBSTACLE * np.exp(-cost_scaling_factor * (d - inscribed_radius)))
    cost = np.where(d <= inscribed_radius, INSCRIBED, np.where(d <= inflation_radius, decay, 0.0))
    return cost.astype(np.uint8)


class Costmap:
    """The static map inflated for a circular robot.

    Build with :meth:`from_grid`.

    Attributes
    ----------
    grid : OccupancyGrid
        The source map.
    cost : ndarray of uint8, shape (H, W)
        Nav2 cost per cell (see the module docstring).
    distance : ndarray, shape (H, W)
        Distance from each cell centre to the nearest obstacle cell centre, m.
    distance_cells : ndarray of float64, shape (H, W)
        The same in cells (contiguous; the compiled kernels read it).
    inscribed_radius, inflation_radius, cost_scaling_factor : float
        The inflation parameters, m, m and 1/m.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        inscribed_radius: float,
        inflation_radius: float,
        cost_scaling_factor: float,
    ) -> None:
        self.grid = grid
        self.inscribed_radius = float(inscribed_radius)
        self.inflation_radius = float(max(inflation_radius, inscribed_radius))
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.resolution = grid.resolution
        self.origin = grid.origin
        self.outside_blocks = grid.unknown_is_obstacle
        self.distance = grid.distance_field()
        self.distance_cells = np.ascontiguousarray(
            np.minimum(self.distance / grid.resolution, 1e6), dtype=np.float64
        )
        cost = inflation_cost(
            self.distance, self.inscribed_radius, self.inflation_radius, self.cost_scaling_factor
        )
        cost[grid.obstacle_mask] = LETHAL
        self.cost = cost
        self._escape: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_grid(
        cls, grid: OccupancyGrid, robot: RobotConfig, costmap: CostmapConfig | None = None
    ) -> Costmap:
        """Inflate ``grid`` for ``robot`` (inscribed radius = ``robot.radius``)."""
        costmap = costmap or CostmapConfig()
        return cls(grid, robot.radius, costmap.inflation_radius, costmap.cost_scaling_factor)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) cells."""
        return self.cost.shape  # type: ignore[return-value]

    @property
    def free_mask(self) -> np.ndarray:
        """Boolean (H, W): cells where the robot's centre may be (cost below INSCRIBED)."""
        return self.cost < INSCRIBED

    def cost_at(self, xy: np.ndarray) -> np.ndarray:
        """Cost of the cells under world points (..., 2); off the map LETHAL if unknown blocks."""
        rows, cols = self.grid.world_to_cell(xy)
        inside = self.grid.in_bounds(rows, cols)
        out = np.full(rows.shape, LETHAL if self.outside_blocks else FREE_SPACE, dtype=np.uint8)
        out[inside] = self.cost[rows[inside], cols[inside]]
        return out

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Distance from world points (..., 2) to the nearest obstacle cell edge, m.

        ``max(d_centre - res / 2, 0)`` looked up at the point's cell (as
        :meth:`OccupancyGrid.clearance`); outside the map 0 if unknown blocks, else inf.
        """
        return self.grid.clearance(xy)

    def local_obstacles(self, scan: LaserScan, pose: tuple[float, float, float]) -> np.ndarray:
        """The scan's valid returns as map-frame obstacle points (M, 2); see :func:`scan_points`."""
        return scan_points(scan, pose)

    def nearest_free_cell(self, row: int, col: int) -> tuple[int, int]:
        """The free (cost < INSCRIBED) cell nearest to cell ``(row, col)`` (itself if free).

        Uses a cached Euclidean distance transform with indices over the non-free cells. When the
        map has no free cell at all, returns the input.
        """
        if self._escape is None:
            blocked = ~self.free_mask
            if blocked.all():
                r, c = np.indices(self.shape)
                self._escape = (r, c)
            else:
                _, idx = ndimage.distance_transform_edt(blocked, return_indices=True)
                self._escape = (idx[0], idx[1])
        return int(self._escape[0][row, col]), int(self._escape[1][row, col])


def _scan_inputs(scan: LaserScan, pose: tuple[float, float, float]
                 ) -> tuple[np.ndarray, float, float, float, float, float] | None:
    """``(ranges, range_min, range_max, x, y, theta)`` of :func:`scan_points`, the bounds made
    usable (a non-finite ``range_min`` reads 0, a NaN ``range_max`` infinity), or None for a
    non-finite pose or an empty scan (no points)."""
    x, y, th = (float(v) for v in pose)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
        return None
    r = np.asarray(scan.ranges, dtype=float).reshape(-1)
    if r.size == 0:
        return None
    rmin, rmax = float(scan.range_min), float(scan.range_max)
    if not math.isfinite(rmin):
        rmin = 0.0
    if math.isnan(rmax):
        rmax = math.inf
    return r, max(rmin, 0.0), rmax, x, y, th


#: The last :func:`scan_points` call ``(scan, pose, points)``: the navigator, the LiDAR people
#: tracker and the standing-people finder each place the same scan, most often with the same
#: pose (every scan of the ``ideal`` profile), and get the one read-only array.
_LAST_SCAN_POINTS: tuple[LaserScan, tuple[float, ...], np.ndarray] | None = None


def scan_points(scan: LaserScan, pose: tuple[float, float, float]) -> np.ndarray:
    """Valid returns of ``scan`` as map-frame points (M, 2), the sensor at ``pose``.

    REP 117: a beam is kept if its range is finite and inside ``[range_min, range_max]``; a
    ``-inf`` beam (an object closer than ``range_min``) is kept as a point at ``range_min``;
    ``+inf`` (nothing in range: clear), NaN, negative and finite too-short readings are dropped,
    as is any non-finite point. An empty or malformed scan, or a non-finite pose, gives an empty
    (0, 2) array.

    The result is read-only: the same scan object (a NamedTuple, its ranges not changed in
    place: a scan is a message) placed with the same pose again returns the same array.
    """
    global _LAST_SCAN_POINTS
    key = tuple(float(v) for v in pose)
    last = _LAST_SCAN_POINTS
    if last is not None and last[0] is scan and last[1] == key:
        return last[2]
    inputs = _scan_inputs(scan, pose)
    if inputs is None:
        return np.empty((0, 2))
    r, rmin, rmax, x, y, th = inputs
    pts = path_kernels.scan_points(r, rmin, rmax, float(scan.angle_min),
                                   float(scan.angle_increment), x, y, th)
    pts.setflags(write=False)
    _LAST_SCAN_POINTS = (scan, key, pts)
    return pts


def scan_points_reference(scan: LaserScan, pose: tuple[float, float, float]) -> np.ndarray:
    """The NumPy :func:`scan_points` (the compiled kernel equals it bit for bit)."""
    inputs = _scan_inputs(scan, pose)
    if inputs is None:
        return np.empty((0, 2))
    r, rmin, rmax, x, y, th = inputs
    with np.errstate(invalid="ignore"):
        mask = np.isfinite(r) & (r >= rmin) & (r <= rmax) & (r > 0.0)
    if rmin > 0.0 and math.isfinite(rmin):
        close = np.isneginf(r)
        mask |= close
        r = np.where(close, rmin, r)
    a = float(scan.angle_min) + float(scan.angle_increment) * np.flatnonzero(mask) + th
    rr = r[mask]
    pts = np.column_stack((x + rr * np.cos(a), y + rr * np.sin(a)))
    return pts[np.isfinite(pts).all(axis=1)]
