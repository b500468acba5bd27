"""Camera visibility: is the person "in view" (DESIGN.md section 3)?

The camera sits at the robot centre facing the robot's +x. A target at ``(x_t, y_t)`` is in view
when all three hold:

1. inside the horizontal field of view: ``|wrap(atan2(y_t - y, x_t - x) - theta)| <= hfov / 2``
   (``hfov = 2 atan(width / (2 fx))``, ~55 deg for the D435i at 640x480);
2. inside the depth range: ``range_min <= |target - robot| <= range_max``;
3. a clear line of sight on the grid from the robot centre to the target centre (no obstacle cell
   on the segment, :meth:`rldwa.world.grid.OccupancyGrid.line_of_sight`).

The checks run cheapest first; the line of sight (a single compiled ray) only when 1 and 2 pass.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rldwa.config import CameraConfig
from rldwa.geometry import Pose2D, wrap_angle
from rldwa.sim.lidar import grid_arrays
from rldwa.world.grid import OccupancyGrid
from rldwa.world.raycast import cast_ray_cells


@njit(cache=True)
def _clear_segment(
    blocked: np.ndarray,
    edt: np.ndarray,
    origin_x: float,
    origin_y: float,
    resolution: float,
    outside_blocks: bool,
    x0: float,
    y0: float,
    x1: float,
    y1: float,
) -> bool:
    """Whether the segment (x0, y0) -> (x1, y1) (m) crosses no obstacle cell."""
    gx = (x0 - origin_x) / resolution
    gy = (y0 - origin_y) / resolution
    h, w = blocked.shape
    i = math.floor(gx)
    j = math.floor(gy)
    if i < 0 or j < 0 or i >= w or j >= h:
        if outside_blocks:
            return False
    elif blocked[j, i]:
        return False
    dx = (x1 - x0) / resolution
    dy = (y1 - y0) / resolution
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return True
    t = cast_ray_cells(blocked, edt, gx, gy, dx / length, dy / length, length, outside_blocks)
    return t >= length - 1e-9


class Camera:
    """Field-of-view, range and line-of-sight test for the robot's camera.

    Parameters
    ----------
    config : CameraConfig
        Intrinsics (for ``hfov``) and the depth range ``[range_min, range_max]``, m.
    """

    def __init__(self, config: CameraConfig) -> None:
        self.config = config
        self.half_fov = 0.5 * config.hfov

    @staticmethod
    def bearing_and_range(pose: Pose2D, target_xy: tuple[float, float]) -> tuple[float, float]:
        """Target bearing in the camera frame (rad, [-pi, pi), left positive) and range (m)."""
        dx = float(target_xy[0]) - pose[0]
        dy = float(target_xy[1]) - pose[1]
        b = (math.atan2(dy, dx) - pose[2] + math.pi) % (2.0 * math.pi) - math.pi
        return b, math.hypot(dx, dy)

    def in_frustum(self, pose: Pose2D, target_xy: tuple[float, float]) -> bool:
        """Conditions 1 and 2 only (field of view and range; no line of sight)."""
        b, d = self.bearing_and_range(pose, target_xy)
        return abs(b) <= self.half_fov and self.config.range_min <= d <= self.config.range_max

    def sees(self, grid: OccupancyGrid, pose: Pose2D, target_xy: tuple[float, float]) -> bool:
        """Whether ``target_xy`` (m, map frame) is in view from ``pose`` (m, rad) on ``grid``."""
        if not self.in_frustum(pose, target_xy):
            return False
        blocked, edt = grid_arrays(grid)
        return bool(_clear_segment(
            blocked, edt, grid.origin[0], grid.origin[1], grid.resolution,
            grid.unknown_is_obstacle, float(pose[0]), float(pose[1]),
            float(target_xy[0]), float(target_xy[1]),
        ))

    def sees_many(self, grid: OccupancyGrid, poses: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`sees`: poses (N, 3) and targets (N, 2) (broadcast) -> (N,) bool."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        targets = np.asarray(targets, dtype=float).reshape(-1, 2)
        n = np.broadcast_shapes((len(poses),), (len(targets),))[0]
        poses = np.broadcast_to(poses, (n, 3))
        targets = np.broadcast_to(targets, (n, 2))
        d = targets - poses[:, :2]
        rng = np.hypot(d[:, 0], d[:, 1])
        b = wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - poses[:, 2])
        ok = (np.abs(b) <= self.half_fov) & (rng >= self.config.range_min) & (
            rng <= self.config.range_max
        )
        if ok.any():
            idx = np.flatnonzero(ok)
            ok[idx] = grid.line_of_sight(poses[idx, :2], targets[idx])
        return ok
