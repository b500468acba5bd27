"""Clearance of trajectory poses to the static map and the scan points (the obstacle critic's core).

For a pose ``q`` the clearance is

    c(q) = min(cap, max(d_map(q) - res / 2, 0), min_k |q - p_k|)

with ``d_map`` the distance from ``q``'s cell centre to the nearest obstacle cell centre (the
costmap's Euclidean distance transform, in cells times ``res``), 0 inside an obstacle or off a
map whose unknown space blocks, and ``p_k`` the scan points in the map frame. The compiled
kernel takes the map term first, then scans the points; with the points sorted by x it scans
only the window ``|p_x - q_x| <= c`` (a point farther in x cannot lower ``c``), which gives the
same result in far fewer distance evaluations. :func:`clearances_reference` is the plain-Python
statement of the formula that the tests hold the kernel to.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached
from rldwa.planning.costmap import Costmap

__all__ = ["clearances_kernel", "clearances_reference", "pose_clearances", "sorted_points"]

#: Above this many scan points the points are sorted by x and scanned in a window.
SORT_ABOVE = 16


@njit_cached(fastmath=True)
def clearances_kernel(
    xs: np.ndarray,
    ys: np.ndarray,
    edt_cells: np.ndarray,
    ox: float,
    oy: float,
    res: float,
    outside_blocks: bool,
    px: np.ndarray,
    py: np.ndarray,
    cap: float,
    sorted_x: bool,
) -> np.ndarray:
    """Clearance (N, T) of the poses ``(xs, ys)`` (N, T), m, at most ``cap``.

    ``edt_cells`` (H, W) is the distance transform in cells (empty: no map term), ``(ox, oy)``
    and ``res`` the map origin and resolution, m. ``px, py`` (M,) are the scan points; with
    ``sorted_x`` they must be sorted by x (ascending) and each pose scans only its window.
    """
    n, t_len = xs.shape
    h, w = edt_cells.shape
    m = px.shape[0]
    out = np.empty((n, t_len))
    for i in range(n):
        for t in range(t_len):
            x = xs[i, t]
            y = ys[i, t]
            c = cap
            if h > 0:
                col = math.floor((x - ox) / res)
                row = math.floor((y - oy) / res)
                if 0 <= row < h and 0 <= col < w:
                    e = edt_cells[row, col]
                    c = max(e * res - 0.5 * res, 0.0) if e > 0.0 else 0.0
                    c = min(c, cap)
                elif outside_blocks:
                    c = 0.0
            c2 = c * c
            half = c * 1.000001 + 1e-9  # |dx| beyond this gives dx^2 > c2
            lo = np.searchsorted(px, x - half) if sorted_x else 0
            for k in range(lo, m):
                dx = px[k] - x
                if sorted_x and dx > half:
                    break
                dy = py[k] - y
                d2 = dx * dx + dy * dy
                if d2 < c2:
                    c2 = d2
            out[i, t] = math.sqrt(c2)
    return out


def clearances_reference(
    poses: np.ndarray, costmap: Costmap | None, points: np.ndarray, cap: float
) -> np.ndarray:
    """Plain-Python reference of :func:`pose_clearances` (slow; for the tests)."""
    n, t_len = poses.shape[:2]
    out = np.empty((n, t_len))
    for i in range(n):
        for t in range(t_len):
            x, y = float(poses[i, t, 0]), float(poses[i, t, 1])
            c = cap
            if costmap is not None:
                c = min(float(costmap.clearance_at(np.array([x, y]))), cap)
            for px, py in np.asarray(points, dtype=float).reshape(-1, 2):
                c = min(c, math.hypot(px - x, py - y))
            out[i, t] = c
    return out


def sorted_points(points: np.ndarray) -> np.ndarray:
    """Points (M, 2) in the order the clearance kernel scans them: by x (stable) when there
    are more than :data:`SORT_ABOVE`, else as given."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) > SORT_ABOVE:
        return pts[np.argsort(pts[:, 0], kind="stable")]
    return pts


def pose_clearances(
    poses: np.ndarray, costmap: Costmap | None, points: np.ndarray, cap: float,
    presorted: bool = False,
) -> np.ndarray:
    """Clearance of each pose (N, T) to the map's obstacles and the scan points, m, at most ``cap``.

    Parameters
    ----------
    poses : ndarray, shape (N, T, >=2)
        Trajectory poses in the map frame (x, y first), m.
    costmap : Costmap or None
        The static map (None: scan points only).
    points : ndarray, shape (M, 2)
        Scan points in the map frame, m.
    cap : float
        Largest clearance of interest, m.
    presorted : bool
        ``points`` are already :func:`sorted_points` (sorting is skipped; the result is the
        same).
    """
    poses = np.asarray(poses, dtype=float)
    xs = np.ascontiguousarray(poses[..., 0])
    ys = np.ascontiguousarray(poses[..., 1])
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if costmap is None:
        edt, ox, oy, res, ob = np.zeros((0, 0)), 0.0, 0.0, 1.0, False
    else:
        edt, (ox, oy), res, ob = (costmap.distance_cells, costmap.origin, costmap.resolution,
                                  costmap.outside_blocks)
    sort = len(pts) > SORT_ABOVE
    if sort and not presorted:
        pts = sorted_points(pts)
    return clearances_kernel(
        xs, ys, edt, float(ox), float(oy), float(res), bool(ob),
        np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), float(cap), sort,
    )
