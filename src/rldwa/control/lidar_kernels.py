"""Compiled (numba) kernels of :class:`rldwa.control.lidar_people.LidarPeopleTracker`.

One scan of the detector was ~40 small NumPy calls over a few hundred returns (the free-space
test against the earlier scan, the split into segments, a mask and a sum per segment); these
loops do the same arithmetic and give **bit-identical** results to the NumPy code they replace
(kept as the ``*_reference`` functions of :mod:`rldwa.control.lidar_people`; the tests compare
them with ``==``), under the rules of :mod:`rldwa.perception._kernels`: no ``fastmath``, and
``arctan2`` stays in NumPy (the caller passes the angles), as do the segment means.

:func:`free_before`
    Step 2 of the detector: whether each return lies where the earlier scan saw free space.
:func:`offsets`, :func:`free_before_bearing`
    The same step from the points: their offsets and ranges from the earlier pose (one loop),
    NumPy's ``arctan2`` between, the bearing made relative to the earlier scan in the loop.
:func:`segment_runs`
    Step 1: the runs of consecutive returns closer than the gap (the last run joins the first
    when the scan closes on itself), as ``(start, length)`` over the cyclic index.
:func:`run_stats`
    Per run: its returns in earlier free space and its end-to-end width.
:func:`velocity_fit`
    Step 3's track velocity: the least-squares slope of its positions over time.
:func:`within_range`, :func:`candidate_runs`
    The returns within ``max_range``; the runs that are candidates (step 1's limits, step 2's
    count).
:func:`standing_runs`
    :mod:`rldwa.control.standing_people`: the person-wide runs facing the sensor whose body
    centre lies off the static map.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached
from rldwa.planning.dwa.clearance import (
    _map_clearance,
    pairwise_sum,  # NumPy's 1-D summation order
)


@njit_cached(error_model="numpy")
def offsets(points: np.ndarray, x: float, y: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``dx, dy`` (M,) of points (M, 2) from ``(x, y)`` and their length ``hypot(dx, dy)``, m:
    ``points - [x, y]`` and ``np.hypot`` of its columns, as contiguous arrays (the caller takes
    NumPy's ``arctan2(dy, dx)``)."""
    m = points.shape[0]
    dx = np.empty(m)
    dy = np.empty(m)
    rng = np.empty(m)
    for i in range(m):
        a = points[i, 0] - x
        b = points[i, 1] - y
        dx[i] = a
        dy[i] = b
        rng[i] = math.hypot(a, b)
    return dx, dy, rng


@njit_cached(error_model="numpy")
def within_range(points: np.ndarray, x: float, y: float, max_range: float) -> np.ndarray:
    """The points (M, 2) at most ``max_range`` m from ``(x, y)`` (``np.hypot`` of the offsets,
    as :func:`offsets`), in order, as a new contiguous (K, 2) array."""
    m = points.shape[0]
    out = np.empty((m, 2))
    k = 0
    for i in range(m):
        if math.hypot(points[i, 0] - x, points[i, 1] - y) <= max_range:
            out[k, 0] = points[i, 0]
            out[k, 1] = points[i, 1]
            k += 1
    return out[:k].copy()


@njit_cached(error_model="numpy")
def candidate_runs(lengths: np.ndarray, count: np.ndarray, width: np.ndarray, min_points: int,
                   min_moving: int, max_width: float) -> np.ndarray:
    """Indices of the runs with at least ``min_points`` returns, ``min_moving`` of them moving,
    and a width of at most ``max_width`` m (NaN is not)."""
    n = lengths.shape[0]
    out = np.empty(n, np.int64)
    k = 0
    for r in range(n):
        if lengths[r] >= min_points and count[r] >= min_moving and width[r] <= max_width:
            out[k] = r
            k += 1
    return out[:k].copy()


@njit_cached(error_model="numpy")
def moving_blocks(points: np.ndarray, moving: np.ndarray, starts: np.ndarray,
                  lengths: np.ndarray, count: np.ndarray, width: np.ndarray, min_points: int,
                  min_moving: int, max_width: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Blocks of consecutive moving returns inside the runs wider than ``max_width`` with at
    least ``min_moving`` moving returns: ``(start, length, width)`` of each block of at least
    ``min_points`` returns and at most ``max_width`` m end to end, where one static return
    between two moving ones does not split a block (``LidarPeopleTracker``'s step 1;
    :meth:`~rldwa.control.lidar_people.LidarPeopleTracker.moving_blocks_reference`)."""
    m = points.shape[0]
    n_max = 0
    for r in range(starts.shape[0]):
        n_max += lengths[r] // 2 + 1
    bs = np.empty(n_max, np.int64)
    bl = np.empty(n_max, np.int64)
    bw = np.empty(n_max)
    k = 0
    for r in range(starts.shape[0]):
        if not (width[r] > max_width and count[r] >= min_moving):
            continue
        n = lengths[r]
        a = -1
        for j in range(n + 1):
            on = False
            if j < n:
                i = (starts[r] + j) % m
                on = moving[i]
                if not on and 0 < j < n - 1:  # a one-return hole between two moving ones
                    on = moving[(starts[r] + j - 1) % m] and moving[(starts[r] + j + 1) % m]
            if on and a < 0:
                a = j
            elif not on and a >= 0:
                if j - a >= min_points:
                    i0 = (starts[r] + a) % m
                    i1 = (starts[r] + j - 1) % m
                    w = math.hypot(points[i1, 0] - points[i0, 0], points[i1, 1] - points[i0, 1])
                    if w <= max_width:
                        bs[k] = i0
                        bl[k] = j - a
                        bw[k] = w
                        k += 1
                a = -1
    return bs[:k].copy(), bl[:k].copy(), bw[:k].copy()


@njit_cached(error_model="numpy")
def free_before_bearing(bearing: np.ndarray, theta: float, angle_min: float, rng: np.ndarray,
                        r_old: np.ndarray, increment: float, full: bool,
                        free_margin: float) -> np.ndarray:
    """:func:`free_before` of the returns at map bearings ``bearing`` (M,) rad from the earlier
    sensor pose: ``ang = bearing - theta - angle_min`` (the earlier pose's heading and its scan's
    first beam, rad), in NumPy's order, inside the loop."""
    m = bearing.shape[0]
    ang = np.empty(m)
    for i in range(m):
        ang[i] = (bearing[i] - theta) - angle_min
    return free_before(ang, rng, r_old, increment, full, free_margin)


@njit_cached(error_model="numpy")
def free_before(ang: np.ndarray, rng: np.ndarray, r_old: np.ndarray, increment: float,
                full: bool, free_margin: float) -> np.ndarray:
    """(M,) bool: for each return at bearing ``ang`` (rad, from the earlier scan's first beam,
    unwrapped) and range ``rng`` (m) from the earlier sensor pose, whether the earlier beams
    nearest it (the nearest and its two neighbours) reached more than ``free_margin + 0.05 rng``
    beyond it. ``r_old`` (N,) are the earlier ranges (REP 117: ``+inf`` free, ``-inf`` and
    negative or NaN blocked); ``full``: the earlier beams cover the whole turn (indices wrap)."""
    n = r_old.shape[0]
    reach = np.empty(n)
    for b in range(n):
        r = r_old[b]
        if math.isnan(r) or r < 0:
            reach[b] = 0.0
        else:
            reach[b] = r  # +inf stays: nothing in range, free
    m = ang.shape[0]
    out = np.empty(m, dtype=np.bool_)
    two_pi = 2.0 * math.pi
    for i in range(m):
        k = int(np.rint((ang[i] % two_pi) / increment))
        need = rng[i] + free_margin + 0.05 * rng[i]
        ok = True
        for off in (-1, 0, 1):
            j = k + off
            if full:
                j = j % n
            if j < 0 or j >= n or not reach[j] > need:
                ok = False
                break
        out[i] = ok
    return out


@njit_cached(error_model="numpy")
def segment_runs(points: np.ndarray, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Runs of consecutive points (M, 2) no more than ``gap`` m apart: ``(start, length)``
    arrays; run ``r`` covers indices ``(start[r] + arange(length[r])) % M``. When there is more
    than one run and the first and last points lie within ``gap``, the last run joins the first
    (it comes first, then the runs between)."""
    m = points.shape[0]
    starts = np.empty(m, np.int64)
    lengths = np.empty(m, np.int64)
    if m == 0:
        return starts[:0], lengths[:0]
    n_runs = 0
    begin = 0
    for i in range(1, m):
        if math.hypot(points[i, 0] - points[i - 1, 0], points[i, 1] - points[i - 1, 1]) > gap:
            starts[n_runs] = begin
            lengths[n_runs] = i - begin
            n_runs += 1
            begin = i
    starts[n_runs] = begin
    lengths[n_runs] = m - begin
    n_runs += 1
    if n_runs > 1 and math.hypot(points[0, 0] - points[m - 1, 0],
                                 points[0, 1] - points[m - 1, 1]) <= gap:
        first_len = lengths[0]
        starts[0] = starts[n_runs - 1]
        lengths[0] = lengths[n_runs - 1] + first_len
        n_runs -= 1
    return starts[:n_runs].copy(), lengths[:n_runs].copy()


@njit_cached(error_model="numpy")
def run_stats(points: np.ndarray, moving: np.ndarray, starts: np.ndarray,
              lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per run of :func:`segment_runs`: how many of its points are ``moving`` (M,) and its width,
    the distance between its first and last point, m."""
    m = points.shape[0]
    n = starts.shape[0]
    count = np.zeros(n, np.int64)
    width = np.empty(n)
    for r in range(n):
        for a in range(lengths[r]):
            if moving[(starts[r] + a) % m]:
                count[r] += 1
        i0 = starts[r]
        i1 = (starts[r] + lengths[r] - 1) % m
        width[r] = math.hypot(points[i1, 0] - points[i0, 0], points[i1, 1] - points[i0, 1])
    return count, width


@njit_cached(error_model="numpy")
def velocity_fit(ts: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Least-squares slope (2,) of positions ``xs`` (n, 2) over times ``ts`` (n,), m/s: NumPy's
    ``(dt[:, None] * (xs - xs.mean(axis=0))).sum(axis=0) / (dt * dt).sum()`` with
    ``dt = ts - ts.mean()``, in its summation orders (pairwise along 1-D arrays, row after row
    down axis 0, starting from the first row)."""
    n = ts.shape[0]
    dt = np.empty(n)
    tm = pairwise_sum(ts, 0, n) / n
    for i in range(n):
        dt[i] = ts[i] - tm
    sq = np.empty(n)
    for i in range(n):
        sq[i] = dt[i] * dt[i]
    den = pairwise_sum(sq, 0, n)
    v = np.empty(2)
    for j in range(2):
        acc = xs[0, j]
        for i in range(1, n):
            acc += xs[i, j]
        mean = acc / n
        num = dt[0] * (xs[0, j] - mean)
        for i in range(1, n):
            num += dt[i] * (xs[i, j] - mean)
        v[j] = num / den
    return v


__all__ = ["candidate_runs", "free_before", "free_before_bearing", "moving_blocks", "offsets",
           "run_stats", "segment_runs", "velocity_fit", "within_range"]


@njit_cached(error_model="numpy")
def standing_runs(points: np.ndarray, starts: np.ndarray, lengths: np.ndarray,
                  width: np.ndarray, min_points: int, max_width: float, x: float, y: float,
                  edt_cells: np.ndarray, ox: float, oy: float, res: float,
                  outside_blocks: bool, clear_of_map: float) -> np.ndarray:
    """Body centres (K, 2), m, of the runs of :func:`segment_runs` that may be a person seen
    from the sensor at ``(x, y)``: at least ``min_points`` returns, at most ``max_width`` m end
    to end (``width`` from :func:`run_stats`), their mean at least half their mean range from
    the sensor (a run closing round it is none); the centre is the mean pushed
    ``pi max(w, 0.1) / 8`` away from the sensor (:meth:`LidarPeopleTracker._centres`); and
    only centres at least ``clear_of_map`` m from the static map's obstacles (the map arguments
    of :func:`rldwa.planning.dwa.clearance.costmap_arrays`).
    :func:`rldwa.control.standing_people.standing_people_reference` is the NumPy definition
    (equal to ~1e-15: sequential sums here)."""
    m = points.shape[0]
    n = starts.shape[0]
    out = np.empty((n, 2))
    k = 0
    for r in range(n):
        n_pts = lengths[r]
        if n_pts < min_points or not width[r] <= max_width:
            continue
        sx = 0.0
        sy = 0.0
        sr = 0.0
        for a in range(n_pts):
            i = (starts[r] + a) % m
            sx += points[i, 0]
            sy += points[i, 1]
            sr += math.hypot(points[i, 0] - x, points[i, 1] - y)
        cx = sx / n_pts
        cy = sy / n_pts
        ux = cx - x
        uy = cy - y
        d = math.hypot(ux, uy)
        if d < 0.5 * (sr / n_pts):
            continue
        if d > 1e-9:
            push = (math.pi / 8.0) * max(width[r], 0.1)
            cx += push * ux / d
            cy += push * uy / d
        if _map_clearance(cx, cy, edt_cells, res, ox, oy, edt_cells.shape[0],
                          edt_cells.shape[1], math.inf, outside_blocks) < clear_of_map:
            continue
        out[k, 0] = cx
        out[k, 1] = cy
        k += 1
    return out[:k].copy()
