"""Ray casting on an occupancy grid.

Two implementations of the same definition: a ray hits at the first point along it that lies in an
obstacle cell, and the range is the distance from the origin to that point (the entry into the
cell).

* :func:`cast_rays` -- compiled (numba) grid traversal that skips free space with **free
  squares**. :func:`free_squares` stores, for every cell ``(i, j)`` and each quadrant of
  directions ``q``, the side ``s`` of the largest square of free cells that has ``(i, j)`` as its
  corner and extends into that quadrant (the classic maximal-square recurrence
  ``s(i, j) = 1 + min(s(i+1, j), s(i, j+1), s(i+1, j+1))`` run from the quadrant's far corner;
  ``s = 0`` on an obstacle cell). A ray in quadrant ``q`` that is in cell ``(i, j)`` can therefore
  go straight to where it leaves that square, ``t = min((x_b - g_x) / d_x, (y_b - g_y) / d_y)``
  with ``x_b = i + s`` (or ``i - s + 1`` for ``d_x < 0``) and ``y_b`` alike, and it enters the
  next cell there. Every step ends on a grid line and every parameter is computed from the
  origin, ``t = (line - g) / d``, exactly as the reference computes its crossings, so the two
  agree to the bit except where a ray passes within rounding of a grid vertex. Next to a wall
  ``s = 1`` and this is the plain cell-by-cell traversal (Amanatides-Woo); in open space one step
  crosses the whole square. The table is ``uint8`` (sides capped at 255), 4 bytes a cell, so a
  scan's lookups stay in cache (the earlier distance-field march read 8-byte floats and two
  arrays per step, and its rounding depended on how far it had jumped).
* :func:`cast_rays_reference` -- a slow, obviously-correct traversal in plain Python that lists
  every grid-line crossing of the ray, used by the tests beam for beam.

At a grid vertex (the ray meets both lines within :data:`VERTEX_EPS` of each other) the ray goes
on diagonally, unless both cells beside the vertex are obstacles: a diagonal wall of touching
cells is closed.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached

#: Largest square side stored (``uint8``); a smaller square of a larger free one is free too.
MAX_SQUARE = 255
_SCALARS = (float, int, np.floating, np.integer)
_F64 = np.dtype(np.float64)
#: Two crossings closer than this (cells) are one grid vertex (cos and sin of 45 deg differ in
#: their last bit, so a diagonal ray would otherwise graze one of the two cells by 1e-16).
VERTEX_EPS = 1e-9
#: Quadrant of a direction ``(sign dx, sign dy)`` -> index into :func:`free_squares`' first axis.
QUADRANTS = ((1, 1), (-1, 1), (-1, -1), (1, -1))


@njit_cached()
def _maximal_squares(free: np.ndarray) -> np.ndarray:
    """``s[j, i]``: side of the largest free square with corner ``(i, j)`` towards +x, +y."""
    h, w = free.shape
    s = np.zeros((h, w), np.int32)
    for j in range(h - 1, -1, -1):
        for i in range(w - 1, -1, -1):
            if free[j, i]:
                if i == w - 1 or j == h - 1:
                    s[j, i] = 1
                else:
                    s[j, i] = 1 + min(s[j, i + 1], s[j + 1, i], s[j + 1, i + 1])
    return s


def free_squares(blocked: np.ndarray) -> np.ndarray:
    """The free-square table of a grid, shape (4, H, W) ``uint8`` (see the module docstring).

    Parameters
    ----------
    blocked : ndarray of bool, shape (H, W)
        Obstacle mask, row ``j`` is y, column ``i`` is x.

    Returns
    -------
    ndarray of uint8, shape (4, H, W)
        ``squares[q, j, i]`` for the quadrants of :data:`QUADRANTS`; 0 on obstacle cells.
    """
    free = ~np.asarray(blocked, dtype=bool)
    out = np.empty((4, *free.shape), np.uint8)
    for q, (sx, sy) in enumerate(QUADRANTS):
        s = _maximal_squares(np.ascontiguousarray(free[::sy, ::sx]))
        out[q] = np.minimum(s, MAX_SQUARE)[::sy, ::sx]
    return out


@njit_cached(fastmath=False, inline="always")
def _square_exit(c: int, s: int, g: float, d: float) -> tuple[int, float]:
    """Along one axis: the grid line ``b`` where a ray in cell ``c`` (origin ``g``, direction
    ``d``) leaves the free square of side ``s`` ahead of it, and its parameter ``(b - g) / d``
    (``inf`` when ``d = 0``)."""
    if d > 0.0:
        b = c + s
        return b, (b - g) / d
    if d < 0.0:
        b = c - s + 1
        return b, (b - g) / d
    return c, math.inf


@njit_cached(fastmath=False)
def cast_ray_cells(
    squares: np.ndarray,
    gx: float,
    gy: float,
    dx: float,
    dy: float,
    max_t: float,
    outside_blocks: bool,
) -> float:
    """Traverse one ray in cell units; return the hit distance in cells (or ``max_t``).

    The compiled kernel, callable from other numba code (the LiDAR, the camera). ``(gx, gy)`` is
    the origin in cell coordinates, ``(dx, dy)`` a unit direction, ``squares`` the table of
    :func:`free_squares` (:meth:`rldwa.world.grid.OccupancyGrid.raycast_arrays`).
    """
    _, h, w = squares.shape
    if not (0.0 <= gx <= w and 0.0 <= gy <= h):  # (also NaN)
        return 0.0 if outside_blocks else max_t
    # The first cell is the one the ray enters: from a grid line, the one on its side.
    i = math.floor(gx)
    j = math.floor(gy)
    if dx < 0.0 and i == gx:
        i -= 1
    if dy < 0.0 and j == gy:
        j -= 1
    if not (0 <= i < w and 0 <= j < h):
        return 0.0 if outside_blocks else max_t
    if dx >= 0.0:
        q = 0 if dy >= 0.0 else 3
    else:
        q = 1 if dy >= 0.0 else 2
    s = squares[q, j, i]
    if s == 0:
        return 0.0
    while True:
        # Where the ray leaves the free square ahead of it (cell units, from the origin).
        xb, tx = _square_exit(i, s, gx, dx)
        yb, ty = _square_exit(j, s, gy, dy)
        if tx < ty - VERTEX_EPS:
            t = tx
            i = xb if dx > 0.0 else xb - 1
            row = math.floor(gy + t * dy)  # the row it enters in (monotone along the ray)
            if (dy > 0.0 and row > j) or (dy < 0.0 and row < j):
                j = row
        elif ty < tx - VERTEX_EPS:
            t = ty
            j = yb if dy > 0.0 else yb - 1
            col = math.floor(gx + t * dx)
            if (dx > 0.0 and col > i) or (dx < 0.0 and col < i):
                i = col
        else:  # through a grid vertex: diagonally, unless both side cells are obstacles
            t = max(tx, ty)
            ni = xb if dx > 0.0 else xb - 1
            nj = yb if dy > 0.0 else yb - 1
            if t < max_t:
                # the two cells that share only this vertex's edges with the ray's path
                ax, ay = ni, nj - (1 if dy > 0.0 else -1)
                bx, by = ni - (1 if dx > 0.0 else -1), nj
                a_in = 0 <= ax < w and 0 <= ay < h
                b_in = 0 <= bx < w and 0 <= by < h
                a_blocked = squares[q, ay, ax] == 0 if a_in else outside_blocks
                b_blocked = squares[q, by, bx] == 0 if b_in else outside_blocks
                if a_blocked and b_blocked:
                    return t
            i = ni
            j = nj
        if t >= max_t:
            return max_t
        if i < 0 or j < 0 or i >= w or j >= h:
            return t if outside_blocks else max_t
        s = squares[q, j, i]
        if s == 0:
            return t


@njit_cached()
def _cast_many(
    squares: np.ndarray,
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
            squares,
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
    squares: np.ndarray,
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
        out[k] = cast_ray_cells(squares, gx, gy, math.cos(angles[k]), math.sin(angles[k]),
                                max_t, outside_blocks) * resolution
    return out


@njit_cached()
def _cast_fan_ranges(
    squares: np.ndarray,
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
        out[k] = cast_ray_cells(squares, gx, gy, math.cos(angles[k]), math.sin(angles[k]),
                                max_range[k] / resolution, outside_blocks) * resolution
    return out


def cast_rays(
    squares: np.ndarray,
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
    squares : ndarray of uint8, shape (4, H, W)
        :func:`free_squares` of the obstacle mask, row 0 at ``origin_xy[1]``.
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
    if (isinstance(x, _SCALARS) and isinstance(y, _SCALARS) and isinstance(max_range, _SCALARS)
            and isinstance(angles, np.ndarray) and angles.ndim == 1):
        # One origin, one range (a LiDAR scan): no broadcasting, one compiled call (the checks
        # are isinstance, not np.ndim: they are most of the cost of a scan's Python side).
        a = angles if angles.dtype is _F64 and angles.flags.c_contiguous else (
            np.ascontiguousarray(angles, dtype=float))
        return _cast_fan(squares, (float(x) - origin_xy[0]) / resolution,
                         (float(y) - origin_xy[1]) / resolution, a,
                         float(max_range) / resolution, bool(outside_blocks), float(resolution))
    if (isinstance(x, _SCALARS) and isinstance(y, _SCALARS) and isinstance(angles, np.ndarray)
            and isinstance(max_range, np.ndarray) and angles.ndim == 1
            and max_range.shape == angles.shape):
        # One origin, a range per ray (the camera's joints and depth pixels): the same
        # arithmetic as the general path below, without broadcasting.
        return _cast_fan_ranges(squares, (float(x) - origin_xy[0]) / resolution,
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
        squares,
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


def _blocked_at(blocked: np.ndarray, i: int, j: int, outside_blocks: bool) -> bool:
    h, w = blocked.shape
    return bool(blocked[j, i]) if (0 <= i < w and 0 <= j < h) else outside_blocks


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
    """Slow reference: plain cell-by-cell grid traversal, one beam at a time, no skipping table.

    Walks every cell the ray crosses in order (the ray's crossings with the vertical and the
    horizontal grid lines, merged) and stops at the first obstacle cell. Exact up to float
    rounding, so corner clips that a point-sampling march would step over are found too; a ray
    through a grid vertex between two obstacle cells that touch there is stopped (the module
    docstring's rule).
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
        prev: tuple[int, int] | None = None
        for t0, t1 in zip(sorted(ts), [*sorted(ts)[1:], max_t], strict=True):
            if t1 - t0 <= VERTEX_EPS and t0 > 0:
                continue  # the ray meets both lines at once (a vertex): no cell in between
            tm = 0.5 * (t0 + t1)  # a point strictly inside the segment's cell
            i, j = math.floor(gx + tm * dx), math.floor(gy + tm * dy)
            if prev is not None and i != prev[0] and j != prev[1]:
                # through a vertex: closed when both cells beside it are obstacles
                if (_blocked_at(blocked, i, prev[1], outside_blocks)
                        and _blocked_at(blocked, prev[0], j, outside_blocks)):
                    hit = t0
                    break
            if not (0 <= i < w and 0 <= j < h):
                if outside_blocks:
                    hit = t0
                break
            if blocked[j, i]:
                hit = t0
                break
            prev = (i, j)
        out[k] = min(hit, max_t) * resolution
    return out
