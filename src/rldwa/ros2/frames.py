"""Sensor data into the follower's frames: a scan re-centred on the robot base, REP 117 ranges.

The follower reads a :class:`rldwa.types.LaserScan` as beams from the robot centre. A scanner
mounted elsewhere (the TurtleBot3's is 0.064 m behind the centre; a side-mounted 270 deg scanner
is off-centre and rotated) is re-projected: each return becomes a point in the base frame
(``T_base_laser`` from TF) and the points are binned by their bearing from the base origin into
a virtual scan of ``bins`` beams over 360 deg, each bin keeping its nearest point (the
conservative choice). A point then lies within half a bin (``pi / bins`` rad) of its true
bearing at its true distance from the base.

REP 117 (ROS ranges): ``+inf`` = nothing within ``range_max`` (the beam is clear: a free
reading), ``-inf`` = an object closer than ``range_min`` (an obstacle at ``range_min``), NaN =
an invalid reading (no information). In the virtual scan a bin crossed by a clear beam and hit
by no point is ``+inf``, a bin no usable beam reaches is NaN; a ``-inf`` beam becomes a point at
``range_min`` from the scanner, so the planner sees the obstacle instead of dropping it.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.geometry import Pose2D
from rldwa.types import LaserScan

IDENTITY_TOL = 1e-9
MIN_BINS = 720


def is_identity(pose: Pose2D, tol: float = IDENTITY_TOL) -> bool:
    """Whether ``pose`` is the identity transform (within ``tol`` m / rad)."""
    return abs(pose.x) <= tol and abs(pose.y) <= tol and abs(pose.theta) <= tol


def rep117_points(scan: LaserScan) -> tuple[np.ndarray, np.ndarray]:
    """The returns of ``scan`` in its own frame and the bearings of its clear beams.

    Returns
    -------
    points : ndarray, shape (M, 2)
        Finite ranges inside ``[range_min, range_max]`` and ``-inf`` beams (placed at
        ``range_min``), m, sensor frame.
    clear : ndarray, shape (K,)
        Bearings of the ``+inf`` beams, rad, sensor frame.
    """
    r = np.asarray(scan.ranges, dtype=float).reshape(-1)
    a = scan.angle_min + scan.angle_increment * np.arange(r.size)
    rmin = float(scan.range_min) if math.isfinite(scan.range_min) and scan.range_min > 0 else 0.0
    rmax = float(scan.range_max) if not math.isnan(scan.range_max) else math.inf
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= rmin) & (r <= rmax) & (r > 0.0)
    close = np.isneginf(r)
    rr = np.where(close, rmin, r)
    use = valid | close
    pts = np.column_stack((rr[use] * np.cos(a[use]), rr[use] * np.sin(a[use])))
    keep = np.isfinite(pts).all(axis=1)
    return pts[keep], a[np.isposinf(r)]


def scan_to_base(scan: LaserScan, laser_in_base: Pose2D, bins: int | None = None) -> LaserScan:
    """Re-project ``scan`` (taken from ``laser_in_base``) into a scan centred on the base.

    Parameters
    ----------
    scan : LaserScan
        Ranges in the laser frame (REP 117 infinities allowed).
    laser_in_base : Pose2D
        The pose of the laser frame in the base frame (``lookup(base, laser, stamp)``).
    bins : int, optional
        Beams of the virtual scan over 360 deg; default ``max(720, 4 N)``.

    Returns
    -------
    LaserScan
        ``scan`` itself when the transform is the identity; otherwise the virtual scan
        (module docstring) with ``angle_min = -pi``, ``range_min = 0`` and ``range_max`` the
        scanner's plus its distance from the base, same stamp.
    """
    if is_identity(laser_in_base):
        return scan
    n = int(bins) if bins is not None else max(MIN_BINS, 4 * len(scan.ranges))
    inc = 2.0 * math.pi / n
    pts, clear = rep117_points(scan)
    out = np.full(n, np.nan)
    offset = math.hypot(laser_in_base.x, laser_in_base.y)
    if clear.size:  # a clear beam seen from the base: the bearing it has far away
        k = np.floor((np.mod(clear + laser_in_base.theta + math.pi, 2 * math.pi)) / inc)
        out[np.clip(k.astype(int), 0, n - 1)] = np.inf
    if len(pts):
        p = laser_in_base.transform_points(pts)
        rng = np.hypot(p[:, 0], p[:, 1])
        k = np.floor(np.mod(np.arctan2(p[:, 1], p[:, 0]) + math.pi, 2 * math.pi) / inc)
        k = np.clip(k.astype(int), 0, n - 1)
        near = np.full(n, np.inf)
        np.minimum.at(near, k, rng)
        hit = np.isfinite(near)
        out[hit] = near[hit]
    rmax = float(scan.range_max) + offset if math.isfinite(scan.range_max) else math.inf
    # bin centres: the first bin spans [-pi, -pi + inc), its beam points at its middle
    return LaserScan(out, -math.pi + 0.5 * inc, inc, 0.0, rmax, scan.stamp)
