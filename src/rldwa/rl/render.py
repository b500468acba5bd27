"""A small top-view RGB image of the yaw task, drawn with NumPy only (``render_mode="rgb_array"``).

Map cells: free white, obstacle black, unknown grey; the person's route light blue; the person a
red disc; the robot a blue disc with its heading (dark blue) and the camera's horizontal field of
view (green rays). North (map +y) is up.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from rldwa.config import Config
from rldwa.geometry import Pose2D
from rldwa.world.grid import OccupancyGrid
from rldwa.world.scenario import Scenario

_FREE = np.array([255, 255, 255], np.uint8)
_OCC = np.array([30, 30, 30], np.uint8)
_UNK = np.array([160, 160, 160], np.uint8)


def _pixels(grid: OccupancyGrid, xy: np.ndarray, scale: int) -> tuple[np.ndarray, np.ndarray]:
    """Image (row, col) of world points (N, 2): row 0 at the top (map +y up)."""
    h = grid.shape[0] * scale
    col = np.floor((xy[:, 0] - grid.origin[0]) / grid.resolution * scale).astype(int)
    row = h - 1 - np.floor((xy[:, 1] - grid.origin[1]) / grid.resolution * scale).astype(int)
    return row, col


def _plot(img: np.ndarray, rows: np.ndarray, cols: np.ndarray, color: tuple[int, int, int]) -> None:
    ok = (rows >= 0) & (rows < img.shape[0]) & (cols >= 0) & (cols < img.shape[1])
    img[rows[ok], cols[ok]] = color


def _segment(p0: np.ndarray, p1: np.ndarray, step: float) -> np.ndarray:
    n = max(2, math.ceil(float(np.hypot(*(p1 - p0))) / step) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return p0 + t * (p1 - p0)


def _disc(centre: tuple[float, float], r: float, step: float) -> np.ndarray:
    g = np.arange(-r, r + step, step)
    xx, yy = np.meshgrid(g, g)
    keep = xx**2 + yy**2 <= r * r
    return np.column_stack((centre[0] + xx[keep], centre[1] + yy[keep]))


def top_view(
    grid: OccupancyGrid,
    robot: Pose2D,
    person: tuple[float, ...],
    scenario: Scenario | None = None,
    config: Config | None = None,
    max_size: int = 400,
) -> np.ndarray:
    """Draw the scene.

    Parameters
    ----------
    grid : OccupancyGrid
        The map.
    robot : Pose2D
        Robot pose, m and rad.
    person : tuple
        Person state; ``person[0], person[1]`` is its position, m.
    scenario : Scenario, optional
        For the route.
    config : Config, optional
        Robot/person radii and camera FOV.
    max_size : int
        The longer image side is at most about this many pixels.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
    """
    cfg = config or Config()
    h, w = grid.shape
    scale = max(1, round(max_size / max(h, w)))
    data = grid.data[::-1]
    img = np.where((data < 0)[..., None], _UNK, np.where(grid.obstacle_mask[::-1][..., None],
                                                         _OCC, _FREE))
    img = np.repeat(np.repeat(img, scale, axis=0), scale, axis=1).astype(np.uint8)
    step = grid.resolution / scale
    if scenario is not None:
        wp = np.asarray(scenario.person.waypoints, float)
        for a, b in itertools.pairwise(wp):
            _plot(img, *_pixels(grid, _segment(a, b, step), scale), (150, 190, 255))
    _plot(img, *_pixels(grid, _disc((person[0], person[1]), cfg.person.radius, step), scale),
          (220, 40, 40))
    _plot(img, *_pixels(grid, _disc((robot[0], robot[1]), cfg.robot.radius, step), scale),
          (60, 110, 230))
    o = np.array([robot[0], robot[1]])
    half = 0.5 * cfg.camera.hfov
    for da, length, color in ((0.0, 0.5, (10, 30, 120)), (-half, 2.0, (30, 160, 60)),
                              (half, 2.0, (30, 160, 60))):
        a = robot[2] + da
        tip = o + length * np.array([math.cos(a), math.sin(a)])
        _plot(img, *_pixels(grid, _segment(o, tip, step), scale), color)
    return img
