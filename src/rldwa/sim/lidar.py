"""2D LiDAR: grid ray casting plus analytic discs (the person), with Gaussian range noise.

Beam ``k`` points at ``angle_min + k * angle_increment`` in the robot frame (counter-clockwise).
For a full turn (``fov = 2 pi``) ``angle_min = -pi`` and ``angle_increment = 2 pi / beams``, so
the beams cover [-pi, pi); for a partial ``fov`` the beams span [-fov/2, fov/2] inclusive.

Range of beam k: the smaller of the grid ray cast (:mod:`rldwa.world.raycast`) and the nearest
entry into one of the dynamic discs ``(x_c, y_c, r)``: with the ray ``p + t u`` and
``d = c - p``, ``t_c = d . u`` and ``h^2 = |d|^2 - t_c^2``; the ray meets the disc when
``h^2 <= r^2`` at ``t = t_c - sqrt(r^2 - h^2)`` (0 when the sensor is inside the disc). The
measured range adds ``N(0, noise_std^2)``.

Invalid readings follow ROS REP 117: **no return** (nothing within ``range_max``, or the noisy
reading beyond it) is ``+inf``; a return **closer than** ``range_min`` is ``-inf``. Ranges are
never NaN. :meth:`rldwa.types.LaserScan.valid_mask` rejects both infinities.

The hot path is one numba kernel (:func:`_scan_kernel`); :func:`scan_reference` is a plain NumPy
version of the same definition that the tests compare it with.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.config import LidarConfig
from rldwa.geometry import Pose2D
from rldwa.jit import njit_cached
from rldwa.types import LaserScan
from rldwa.world.grid import OccupancyGrid
from rldwa.world.raycast import cast_ray_cells

_NO_DISCS = np.zeros((0, 3))


@njit_cached()
def _scan_kernel(
    squares: np.ndarray,
    origin_x: float,
    origin_y: float,
    resolution: float,
    outside_blocks: bool,
    x: float,
    y: float,
    theta: float,
    local_angles: np.ndarray,
    range_min: float,
    range_max: float,
    discs: np.ndarray,
    noise: np.ndarray,
) -> np.ndarray:
    """One scan, m: grid ray cast, disc intersection, noise, REP 117 infinities."""
    n = local_angles.shape[0]
    out = np.empty(n)
    gx = (x - origin_x) / resolution
    gy = (y - origin_y) / resolution
    max_t = range_max / resolution
    k_discs = discs.shape[0]
    for k in range(n):
        a = theta + local_angles[k]
        ux = math.cos(a)
        uy = math.sin(a)
        r = cast_ray_cells(squares, gx, gy, ux, uy, max_t, outside_blocks) * resolution
        for m in range(k_discs):
            dx = discs[m, 0] - x
            dy = discs[m, 1] - y
            rad = discs[m, 2]
            tc = dx * ux + dy * uy
            h2 = dx * dx + dy * dy - tc * tc
            rr = rad * rad
            if h2 <= rr:
                half = math.sqrt(rr - h2)
                if tc + half >= 0.0:  # the disc is ahead of (or around) the sensor
                    t = tc - half
                    if t < 0.0:
                        t = 0.0
                    if t < r:
                        r = t
        if r >= range_max:
            out[k] = math.inf
        else:
            z = r + noise[k]
            if z > range_max:
                out[k] = math.inf
            elif z < range_min:
                out[k] = -math.inf
            else:
                out[k] = z
    return out


def beam_layout(config: LidarConfig) -> tuple[float, float]:
    """``(angle_min, angle_increment)`` of the beams, rad (see the module docstring)."""
    full = config.fov >= 2.0 * math.pi - 1e-9
    if full:
        return -math.pi, 2.0 * math.pi / config.beams
    inc = config.fov / (config.beams - 1) if config.beams > 1 else 0.0
    return -0.5 * config.fov, inc


class Lidar:
    """A 2D LiDAR at the robot centre.

    Parameters
    ----------
    config : LidarConfig
        Beams, field of view (rad), range interval (m), noise standard deviation (m).
    """

    def __init__(self, config: LidarConfig) -> None:
        self.config = config
        self.angle_min, self.angle_increment = beam_layout(config)
        self.angles = self.angle_min + self.angle_increment * np.arange(config.beams)
        self.angles.setflags(write=False)
        self._zeros = np.zeros(config.beams)

    def scan(
        self,
        grid: OccupancyGrid,
        pose: Pose2D,
        rng: np.random.Generator | None = None,
        discs: np.ndarray | None = None,
        stamp: float = 0.0,
    ) -> LaserScan:
        """Scan from ``pose`` (m, rad).

        Parameters
        ----------
        grid : OccupancyGrid
            Static map.
        pose : Pose2D
            Sensor pose in the map frame.
        rng : numpy.random.Generator or None
            Source of the range noise (``beams`` standard normal draws); ``None``: noise-free.
        discs : ndarray, shape (K, 3), optional
            Dynamic circular obstacles ``[x, y, r]`` in the map frame, m (e.g. the person).
        stamp : float
            Time stamp, s.

        Returns
        -------
        LaserScan
            ``beams`` ranges, m; ``+inf`` no return, ``-inf`` closer than ``range_min``.
        """
        cfg = self.config
        if rng is None or cfg.noise_std == 0.0:
            noise = self._zeros
        else:
            noise = rng.standard_normal(cfg.beams)
            noise *= cfg.noise_std
        d = _NO_DISCS if discs is None else np.ascontiguousarray(discs, dtype=float).reshape(-1, 3)
        ranges = _scan_kernel(
            grid_arrays(grid)[1], grid.origin[0], grid.origin[1], grid.resolution,
            grid.unknown_is_obstacle, float(pose[0]), float(pose[1]), float(pose[2]),
            self.angles, cfg.range_min, cfg.range_max, d, noise,
        )
        return LaserScan(
            ranges, self.angle_min, self.angle_increment, cfg.range_min, cfg.range_max, stamp
        )


def grid_arrays(grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    """The grid's obstacle mask (H, W) bool and free-square table (4, H, W) uint8.

    Both are the grid's own caches (rebuilt by the grid when it is edited), so the compiled
    kernels read them without copying.
    """
    return grid.raycast_arrays()


def true_ranges_reference(
    grid: OccupancyGrid,
    pose: Pose2D,
    angles: np.ndarray,
    range_max: float,
    discs: np.ndarray | None = None,
) -> np.ndarray:
    """Noise-free ranges (m) in plain NumPy: ``grid.cast_rays`` and vectorised ray-disc tests.

    Returns ``range_max`` where nothing is hit (no infinities).
    """
    world = pose[2] + np.asarray(angles, dtype=float)
    r = grid.cast_rays(pose[0], pose[1], world, range_max)
    if discs is not None and len(discs):
        u = np.stack((np.cos(world), np.sin(world)), axis=-1)  # (N, 2)
        d = np.asarray(discs, dtype=float).reshape(-1, 3)
        rel = d[:, :2] - np.array([pose[0], pose[1]])  # (K, 2)
        tc = u @ rel.T  # (N, K)
        h2 = (rel**2).sum(axis=1)[None, :] - tc**2
        rr = (d[:, 2] ** 2)[None, :]
        half = np.sqrt(np.maximum(rr - h2, 0.0))
        hit = (h2 <= rr) & (tc + half >= 0.0)
        t = np.where(hit, np.maximum(tc - half, 0.0), np.inf).min(axis=1)
        r = np.minimum(r, t)
    return r


def scan_reference(
    config: LidarConfig,
    grid: OccupancyGrid,
    pose: Pose2D,
    noise: np.ndarray,
    discs: np.ndarray | None = None,
) -> np.ndarray:
    """Plain NumPy version of :meth:`Lidar.scan` given the noise draws (m), for the tests."""
    angle_min, inc = beam_layout(config)
    angles = angle_min + inc * np.arange(config.beams)
    r = true_ranges_reference(grid, pose, angles, config.range_max, discs)
    z = r + noise
    out = np.where(z < config.range_min, -np.inf, z)
    return np.where((r >= config.range_max) | (z > config.range_max), np.inf, out)
