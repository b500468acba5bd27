"""Ray casting on an occupancy grid.

Two implementations of the same definition: a ray hits at the first point along it that lies in an
obstacle cell, and the range is the distance from the origin to that point (the entry into the
cell).

* :func:`cast_rays` -- compiled (numba) Amanatides-Woo grid traversal that jumps through free space
  using the Euclidean distance field: from a point in cell ``c`` whose centre is ``D`` cells from
  the nearest obstacle centre, no obstacle region is closer than ``D - sqrt(2)`` cells, so the ray
  may advance that far at once. Exact (no cell is skipped) and ~100x faster than a NumPy march.
* :func:`cast_rays_reference` -- a slow, obviously-correct traversal in plain Python that lists
  every grid-line crossing of the ray, used by the tests beam for beam.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached

_SQRT2 = math.sqrt(2.0)


@njit_cached(fastmath=False)
def cast_ray_cells(
    blocked: np.ndarray,
    edt: np.ndarray,
    gx: float,
    gy: float,
    dx: float,
    dy: float,
    max_t: float,
    outside_blocks: bool,
) -> float:
    """Traverse one ray in cell units; return the hit distance in cells (or ``max_t``).

    The compiled kernel, callable from other numba code (the LiDAR, the camera). ``(gx, gy)`` is
    the origin in cell coordinates, ``(dx, dy)`` a unit direction, ``blocked``/``edt`` come from
    :meth:`rldwa.world.grid.OccupancyGrid.raycast_arrays`.
    """
    h, w = blocked.shape
    # Slab method: the ray leaves the map's box [0, w] x [0, h] (cell units) at t_exit.
    t_exit = math.inf
    if dx > 0:
        t_exit = min(t_exit, (w - gx) / dx)
    elif dx < 0:
        t_exit = min(t_exit, -gx / dx)
    if dy > 0:
        t_exit = min(t_exit, (h - gy) / dy)
    elif dy < 0:
        t_exit = min(t_exit, -gy / dy)
    if not (0.0 <= gx < w and 0.0 <= gy < h):
        return 0.0 if outside_blocks else max_t
    if t_exit < max_t:
        if outside_blocks:
            max_t_hit = t_exit
        else:
            max_t_hit = max_t
        limit = t_exit
    else:
        max_t_hit = max_t
        limit = max_t
    t = 0.0
    while True:
        px = gx + t * dx
        py = gy + t * dy
        i = math.floor(px)
        j = math.floor(py)
        if i < 0 or j < 0 or i >= w or j >= h:
            return max_t_hit
        if blocked[j, i]:
            return t
        # Jump through open space using the distance field (safe lower bound on clearance).
        jump = edt[j, i] - _SQRT2 - 0.5
        if jump > 2.0:
            t += jump
            if t >= limit:
                return max_t_hit
            continue
        # Exact DDA over the next few cells.
        step_x = 1 if dx > 0 else -1
        step_y = 1 if dy > 0 else -1
        if dx > 0:
            t_max_x = t + (i + 1 - px) / dx
        elif dx < 0:
            t_max_x = t + (px - i) / -dx
        else:
            t_max_x = math.inf
        if dy > 0:
            t_max_y = t + (j + 1 - py) / dy
        elif dy < 0:
            t_max_y = t + (py - j) / -dy
        else:
            t_max_y = math.inf
        t_dx = abs(1.0 / dx) if dx != 0 else math.inf
        t_dy = abs(1.0 / dy) if dy != 0 else math.inf
        for _ in range(4):
            if t_max_x < t_max_y:
                t = t_max_x
                t_max_x += t_dx
                i += step_x
            else:
                t = t_max_y
                t_max_y += t_dy
                j += step_y
            if t >= limit:
                return max_t_hit
            if blocked[j, i]:
                return t
        # Nudge inside the current cell so the next floor() lands in cell (i, j).
        t += 1e-9


@njit_cached()
def _cast_many(
    blocked: np.ndarray,
    edt: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    angles: np.ndarray,
    max_t: np.ndarray,
    outside_blocks: bool,
) -> np.ndarray:
    n = angles.shape[0]
    out = np.empty(n)
    for k in range(n):
        out[k] = cast_ray_cells(
            blocked,
            edt,
            gx[k],
            gy[k],
            math.cos(angles[k]),
            math.sin(angles[k]),
            max_t[k],
            outside_blocks,
        )
    return out


@njit_cached()
def _cast_fan(
    blocked: np.ndarray,
    edt: np.ndarray,
    gx: float,
    gy: float,
    angles: np.ndarray,
    max_t: float,
    outside_blocks: bool,
    resolution: float,
) -> np.ndarray:
    """Rays from one origin (cell units) along ``angles``; ranges in metres (the fan of a scan)."""
    n = angles.shape[0]
    out = np.empty(n)
    for k in range(n):
        out[k] = cast_ray_cells(blocked, edt, gx, gy, math.cos(angles[k]), math.sin(angles[k]),
                                max_t, outside_blocks) * resolution
    return out


@njit_cached()
def _cast_fan_ranges(
    blocked: np.ndarray,
    edt: np.ndarray,
    gx: float,
    gy: float,
    angles: np.ndarray,
    max_range: np.ndarray,
    outside_blocks: bool,
    resolution: float,
) -> np.ndarray:
    """Rays from one origin (cells) along ``angles``, each with its own ``max_range`` (m);
    ranges in metres."""
    n = angles.shape[0]
    out = np.empty(n)
    for k in range(n):
        out[k] = cast_ray_cells(blocked, edt, gx, gy, math.cos(angles[k]), math.sin(angles[k]),
                                max_range[k] / resolution, outside_blocks) * resolution
    return out


def cast_rays(
    blocked: np.ndarray,
    edt_cells: np.ndarray,
    origin_xy: tuple[float, float],
    resolution: float,
    x: np.ndarray,
    y: np.ndarray,
    angles: np.ndarray,
    max_range: float | np.ndarray,
    outside_blocks: bool = True,
) -> np.ndarray:
    """Cast rays from points ``(x, y)`` (world, m) along world ``angles`` (rad).

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        Obstacle mask, row 0 at ``origin_xy[1]``.
    edt_cells : ndarray of float, shape (H, W)
        Distance from each cell centre to the nearest obstacle cell centre, in cells.
    x, y, angles : ndarray, shape (N,) (broadcast together)
        Ray origins in metres and directions in radians.
    max_range : float or ndarray (N,)
        Range returned when nothing is hit, m.
    outside_blocks : bool
        Whether leaving the map counts as a hit.

    Returns
    -------
    ndarray, shape (N,)
        Hit ranges, m, in ``[0, max_range]``.
    """
    if (np.ndim(x) == 0 and np.ndim(y) == 0 and np.ndim(max_range) == 0
            and isinstance(angles, np.ndarray) and angles.ndim == 1):
        # One origin, one range (a LiDAR scan): no broadcasting, one compiled call.
        a = angles if angles.dtype == np.float64 and angles.flags.c_contiguous else (
            np.ascontiguousarray(angles, dtype=float))
        return _cast_fan(blocked, edt_cells, (float(x) - origin_xy[0]) / resolution,
                         (float(y) - origin_xy[1]) / resolution, a,
                         float(max_range) / resolution, bool(outside_blocks), float(resolution))
    if (np.ndim(x) == 0 and np.ndim(y) == 0 and isinstance(angles, np.ndarray)
            and isinstance(max_range, np.ndarray) and angles.ndim == 1
            and max_range.shape == angles.shape):
        # One origin, a range per ray (the camera's joints and depth pixels): the same
        # arithmetic as the general path below, without broadcasting.
        return _cast_fan_ranges(blocked, edt_cells, (float(x) - origin_xy[0]) / resolution,
                                (float(y) - origin_xy[1]) / resolution,
                                np.ascontiguousarray(angles, dtype=float),
                                np.ascontiguousarray(max_range, dtype=float),
                                bool(outside_blocks), float(resolution))
    x, y, angles, max_range = np.broadcast_arrays(
        np.asarray(x, float),
        np.asarray(y, float),
        np.asarray(angles, float),
        np.asarray(max_range, float),
    )
    gx = (x.ravel() - origin_xy[0]) / resolution
    gy = (y.ravel() - origin_xy[1]) / resolution
    t = _cast_many(
        blocked,
        edt_cells,
        np.ascontiguousarray(gx),
        np.ascontiguousarray(gy),
        np.ascontiguousarray(angles.ravel()),
        np.ascontiguousarray(max_range.ravel() / resolution),
        outside_blocks,
    )
    return (t * resolution).reshape(angles.shape)


def _crossings(g: float, d: float, max_t: float, n_cells: int) -> list[float]:
    """Ray parameters ``t in (0, max_t]`` where ``g + t d`` crosses an integer (a grid line)."""
    if d == 0:
        return []
    step = 1 if d > 0 else -1
    line = math.floor(g) + (1 if d > 0 else 0)  # first grid line ahead
    out = []
    for _ in range(n_cells + 3):
        t = (line - g) / d
        if t > max_t:
            break
        if t > 0:
            out.append(t)
        line += step
    return out


def cast_rays_reference(
    blocked: np.ndarray,
    origin_xy: tuple[float, float],
    resolution: float,
    x: float,
    y: float,
    angles: np.ndarray,
    max_range: float,
    outside_blocks: bool = True,
) -> np.ndarray:
    """Slow reference: plain cell-by-cell grid traversal, one beam at a time, no distance field.

    Walks every cell the ray crosses in order (the ray's crossings with the vertical and the
    horizontal grid lines, merged) and stops at the first obstacle cell. Exact up to float
    rounding, so corner clips that a point-sampling march would step over are found too.
    """
    h, w = blocked.shape
    gx = (x - origin_xy[0]) / resolution
    gy = (y - origin_xy[1]) / resolution
    max_t = max_range / resolution
    out = np.empty(len(angles))
    for k, a in enumerate(np.asarray(angles, dtype=float)):
        dx, dy = math.cos(a), math.sin(a)
        # Parameters t at which the ray crosses grid lines x = integer and y = integer.
        ts = [0.0, *_crossings(gx, dx, max_t, w), *_crossings(gy, dy, max_t, h)]
        hit = max_t
        for t0, t1 in zip(sorted(ts), [*sorted(ts)[1:], max_t], strict=True):
            tm = 0.5 * (t0 + t1)  # a point strictly inside the segment's cell
            i, j = math.floor(gx + tm * dx), math.floor(gy + tm * dy)
            if not (0 <= i < w and 0 <= j < h):
                if outside_blocks:
                    hit = t0
                break
            if blocked[j, i]:
                hit = t0
                break
        out[k] = min(hit, max_t) * resolution
    return out
