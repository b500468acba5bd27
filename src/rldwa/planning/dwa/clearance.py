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
from rldwa.planning.dwa.kernels import farthest2, within_disc

__all__ = ["clearances_kernel", "clearances_reference", "costmap_arrays", "obstacle_scores",
           "obstacle_scores_reference", "pairwise_sum", "pose_clearances", "sorted_points"]

#: Above this many scan points the points are sorted by x and scanned in a window.
SORT_ABOVE = 16

_NO_MAP = np.zeros((0, 0))


def costmap_arrays(costmap: Costmap | None) -> tuple[np.ndarray, float, float, float, bool]:
    """The map arguments of the kernels, ``(edt_cells, origin_x, origin_y, resolution,
    outside_blocks)``; an empty distance transform for no map (scan points only)."""
    if costmap is None:
        return _NO_MAP, 0.0, 0.0, 1.0, False
    return (costmap.distance_cells, float(costmap.origin[0]), float(costmap.origin[1]),
            float(costmap.resolution), bool(costmap.outside_blocks))


@njit_cached(fastmath=True)
def _map_clearance(x: float, y: float, edt_cells: np.ndarray, res: float, ox: float, oy: float,
                   h: int, w: int, cap: float, outside_blocks: bool) -> float:
    """The static map's clearance at ``(x, y)`` capped at ``cap``, m: ``max(e res - res / 2, 0)``
    from the cell's distance ``e`` (cells) to the nearest obstacle cell; off the map 0 if the
    unknown blocks, else ``cap``; ``cap`` without a map (``h == 0``)."""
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
    return c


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
            c = _map_clearance(x, y, edt_cells, res, ox, oy, h, w, cap, outside_blocks)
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
    edt, ox, oy, res, ob = costmap_arrays(costmap)
    sort = len(pts) > SORT_ABOVE
    if sort and not presorted:
        pts = sorted_points(pts)
    return clearances_kernel(
        xs, ys, edt, ox, oy, res, ob,
        np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), float(cap), sort,
    )


# ---------------------------------------------------------------------------- fused obstacle critic
#: Cell size of the point buckets of :func:`obstacle_scores`, as a fraction of ``cap``.
BUCKET_FRACTION = 0.25
#: "No bound known" in :func:`_bucketed_clearances` (finite: it is compiled with fastmath).
_NO_BOUND = 1e300


@njit_cached(fastmath=True, error_model="numpy")
def _bucketed_clearances(
    poses: np.ndarray, edt_cells: np.ndarray, ox: float, oy: float, res: float,
    outside_blocks: bool, cap: float, bx: np.ndarray, by: np.ndarray, starts: np.ndarray,
    x0: float, y0: float, g: float, nx: int, ny: int, limit: float, out: np.ndarray,
) -> None:
    """Clearance of every pose (N, T, >=2) into ``out`` (N, T), m: :func:`clearances_kernel`'s
    arithmetic under its flags, with the scan points bucketed (``bx, by`` ordered by the
    row-major cell of side ``g`` from ``(x0, y0)``, cell ``j``'s points at
    ``starts[j]:starts[j + 1]``; ``nx x ny`` cells, 0 for none).

    A rollout is left at its first pose whose clearance is below ``limit`` (its score is inf
    whatever follows): that value fills the rest of its row.

    Each pose scans the cells within ``min(c_map, bound)``, with ``c_map`` the map term (capped)
    and ``bound`` the previous pose's nearest point plus the step between the poses: the distance
    to a point set changes by at most the step, so no point outside can be nearer. No inf or NaN
    may enter (``fastmath`` assumes none): "no bound" is :data:`_NO_BOUND`.
    """
    n, t_len = poses.shape[0], poses.shape[1]
    h, w = edt_cells.shape
    for i in range(n):
        bound = _NO_BOUND
        for k in range(t_len):
            x = poses[i, k, 0]
            y = poses[i, k, 1]
            if bound < _NO_BOUND:
                bound = bound + math.hypot(x - poses[i, k - 1, 0], y - poses[i, k - 1, 1])
            c = _map_clearance(x, y, edt_cells, res, ox, oy, h, w, cap, outside_blocks)
            c2 = c * c
            found = -1.0
            if nx > 0:
                half = min(c, bound) * 1.000001 + 1e-9  # farther in x or y: no nearer
                ix0 = max(math.floor((x - half - x0) / g), 0)
                ix1 = min(math.floor((x + half - x0) / g), nx - 1)
                iy0 = max(math.floor((y - half - y0) / g), 0)
                iy1 = min(math.floor((y + half - y0) / g), ny - 1)
                if ix0 > ix1:  # the window is left or right of every point
                    iy1 = iy0 - 1
                for iy in range(iy0, iy1 + 1):  # cells ix0..ix1 of a row are contiguous
                    for j in range(starts[iy * nx + ix0], starts[iy * nx + ix1 + 1]):
                        dx = bx[j] - x
                        dy = by[j] - y
                        d2 = dx * dx + dy * dy
                        if d2 < c2:
                            c2 = d2
                            found = d2
            bound = math.sqrt(found) if found >= 0.0 else _NO_BOUND
            c = math.sqrt(c2)
            out[i, k] = c
            if c < limit:
                for kk in range(k + 1, t_len):
                    out[i, kk] = c
                break


@njit_cached()
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:
    """NumPy's pairwise sum of ``a[lo:lo + n]`` for ``n <= 128``, in its operation order: a
    plain loop below 8, else 8 interleaved partial sums combined as a tree, then the tail."""
    if n < 8:
        s = 0.0
        for i in range(lo, lo + n):
            s += a[i]
        return s
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s += a[lo + i]
        i += 1
    return s


@njit_cached()
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``np.add.reduce(a[lo:lo + n])`` on a contiguous float64 row, bit for bit: NumPy's pairwise
    summation (blocks of up to 128 summed by :func:`_block_sum`, longer runs halved at a multiple
    of 8 and the halves added). Iterative (numba cannot cache a recursive function)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    stage = np.empty(64, dtype=np.int64)
    vals = np.empty(64)
    sp = 0
    nv = 0
    los[0] = lo
    ns[0] = n
    stage[0] = 0
    while sp >= 0:
        m = ns[sp]
        if m <= 128:
            vals[nv] = _block_sum(a, los[sp], m)
            nv += 1
            sp -= 1
            continue
        m2 = m // 2
        m2 -= m2 % 8
        if stage[sp] == 0:
            stage[sp] = 1
            los[sp + 1] = los[sp]
            ns[sp + 1] = m2
        elif stage[sp] == 1:
            stage[sp] = 2
            los[sp + 1] = los[sp] + m2
            ns[sp + 1] = m - m2
        else:
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            sp -= 1
            continue
        sp += 1
        stage[sp] = 0
    return vals[0]


@njit_cached(error_model="numpy")  # divisions only by cap > 0, res > 0 and T >= 1
def obstacle_scores(
    poses: np.ndarray, start: np.ndarray, points: np.ndarray, edt_cells: np.ndarray,
    ox: float, oy: float, res: float, outside_blocks: bool, cap: float, radius: float,
    margin: float, inflation_radius: float, scaling: float, last: bool,
) -> np.ndarray:
    """The obstacle critic's raw scores (N,) of rollouts ``poses`` (N, T, >=2) in one pass.

    :func:`obstacle_scores_reference` fused: the scan points that can matter (those of
    :func:`~rldwa.planning.dwa.kernels.relevant_points`) are bucketed on a grid of cell
    ``BUCKET_FRACTION * cap``; each pose's clearance (:func:`clearances_kernel`'s arithmetic)
    scans the buckets within its map clearance, or within the nearest point of the previous pose
    plus the step between them (a distance to a point set changes by at most the step); then
    the collision test against ``min(radius + margin, c_0)``, the inflation cost
    ``252 exp(-scaling (c - radius))`` for ``c <= inflation_radius`` and its NumPy-ordered mean
    (``last``: the end pose's cost). ``inf`` marks a candidate that collides.

    Bit-identical to the reference wherever NumPy's float64 ``exp`` is libm's (all but AVX512F
    CPUs; :mod:`rldwa.planning.dwa.kernels`); there, within a few ulp.
    """
    n, t_len = poses.shape[0], poses.shape[1]
    sx = start[0]
    sy = start[1]
    # relevant_points: the disc of reach max |p - start| + cap around the start.
    reach = math.sqrt(farthest2(poses, sx, sy)) + cap
    m = points.shape[0]
    keep = within_disc(points, sx, sy, reach * reach)
    count = 0
    x0 = math.inf
    y0 = math.inf
    x1 = -math.inf
    y1 = -math.inf
    for k in range(m):
        if keep[k]:
            count += 1
            x0 = min(x0, points[k, 0])
            y0 = min(y0, points[k, 1])
            x1 = max(x1, points[k, 0])
            y1 = max(y1, points[k, 1])
    # Buckets (counting sort by cell, row-major).
    g = BUCKET_FRACTION * cap
    nx = 0
    ny = 0
    if count > 0:
        nx = math.floor((x1 - x0) / g) + 1
        ny = math.floor((y1 - y0) / g) + 1
        while nx * ny > 4 * count + 64:  # far-flung points: coarser buckets
            g *= 2.0
            nx = math.floor((x1 - x0) / g) + 1
            ny = math.floor((y1 - y0) / g) + 1
    starts = np.zeros(nx * ny + 1, dtype=np.int64)
    cell_of = np.empty(m, dtype=np.int64)
    for k in range(m):
        if keep[k]:
            ix = min(math.floor((points[k, 0] - x0) / g), nx - 1)
            iy = min(math.floor((points[k, 1] - y0) / g), ny - 1)
            cell_of[k] = iy * nx + ix
            starts[cell_of[k] + 1] += 1
    for cell in range(nx * ny):
        starts[cell + 1] += starts[cell]
    fill = starts[:-1].copy()
    bx = np.empty(count)
    by = np.empty(count)
    for k in range(m):
        if keep[k]:
            j = fill[cell_of[k]]
            bx[j] = points[k, 0]
            by[j] = points[k, 1]
            fill[cell_of[k]] += 1
    c00 = np.empty((1, 1))
    _bucketed_clearances(start.reshape(1, 1, -1), edt_cells, ox, oy, res, outside_blocks, cap,
                         bx, by, starts, x0, y0, g, nx, ny, -1.0, c00)
    c0 = c00[0, 0]
    limit = min(radius + margin, c0)
    c = np.empty((n, t_len))
    _bucketed_clearances(poses, edt_cells, ox, oy, res, outside_blocks, cap, bx, by, starts,
                         x0, y0, g, nx, ny, limit, c)
    out = np.empty(n)
    cost = np.empty(t_len)
    for i in range(n):
        worst = math.inf
        for k in range(t_len):
            ck = c[i, k]
            worst = min(worst, ck)
            cost[k] = (252.0 * math.exp(-scaling * (ck - radius)) if ck <= inflation_radius
                       else 0.0)
        if worst < limit:
            out[i] = math.inf
        elif last:
            out[i] = cost[t_len - 1]
        else:
            out[i] = pairwise_sum(cost, 0, t_len) / t_len
    return out


def obstacle_scores_reference(
    poses: np.ndarray, start: np.ndarray, points: np.ndarray, costmap: Costmap | None,
    cap: float, radius: float, margin: float, inflation_radius: float, scaling: float,
    last: bool,
) -> np.ndarray:
    """NumPy reference of :func:`obstacle_scores`: the relevant points, their clearances by
    :func:`pose_clearances` (start pose and rollouts), then the collision test, the cost and its
    mean (or last) in NumPy."""
    from rldwa.planning.dwa.kernels import relevant_points_reference

    poses = np.asarray(poses, dtype=float)
    start = np.asarray(start, dtype=float)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts):
        pts = relevant_points_reference(poses, start, pts, cap)
    c0 = float(pose_clearances(start[None, None, :], costmap, pts, cap)[0, 0])
    c = pose_clearances(poses, costmap, pts, cap)
    bad = c.min(axis=1) < min(radius + margin, c0)
    cost = np.where(c <= inflation_radius, 252 * np.exp(-scaling * (c - radius)), 0.0)
    raw = cost[:, -1] if last else cost.mean(axis=1)
    return np.where(bad, np.inf, raw)
