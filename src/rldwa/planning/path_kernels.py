"""Compiled (numba) twins of the path and scan helpers the navigator calls every period.

:func:`arc_length`, :func:`project`, :func:`prune` and :func:`scan_points` do, operation for
operation, what their NumPy references do (:mod:`rldwa.planning.path`'s ``arc_length``,
``project_onto_path``, ``prune_path`` on paths of tens to hundreds of points, and
:func:`rldwa.planning.costmap.scan_points_reference` on a 360-beam scan) without their ~30
small array calls each: **bit-identical** results (the tests compare with ``==``), under the
rules of :mod:`rldwa.planning.dwa.kernels` (no ``fastmath``, the NumPy expressions' operation
order, ``hypot``, ``sqrt``, ``sin`` and ``cos`` from the same library; NumPy's ``cumsum`` is a
sequential sum, ``argmin`` takes the first minimum or the first NaN, ``clip`` keeps NaN).
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.jit import njit_cached


@njit_cached(error_model="numpy")
def arc_length(pts: np.ndarray) -> np.ndarray:
    """Cumulative arc length (N,) of the polyline ``pts`` (N, >=2), m (``s_0 = 0``)."""
    n = pts.shape[0]
    s = np.zeros(n)
    acc = 0.0
    for k in range(1, n):
        acc = acc + math.hypot(pts[k, 0] - pts[k - 1, 0], pts[k, 1] - pts[k - 1, 1])
        s[k] = acc
    return s


@njit_cached(error_model="numpy")
def project(pts: np.ndarray, n: int, qx: float, qy: float
            ) -> tuple[int, float, float, float, float]:
    """Closest point to ``(qx, qy)`` of the polyline ``pts[:n]`` (n >= 2): segment index,
    position ``t`` in [0, 1], the point ``(x, y)`` and its distance, m."""
    best_i, best_d = 0, np.inf
    best_t, best_x, best_y = 0.0, 0.0, 0.0
    for i in range(n - 1):
        ax, ay = pts[i, 0], pts[i, 1]
        abx, aby = pts[i + 1, 0] - ax, pts[i + 1, 1] - ay
        den = abx * abx + aby * aby
        t = ((qx - ax) * abx + (qy - ay) * aby) / (den if den > 0 else 1.0)
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        px, py = ax + t * abx, ay + t * aby
        d = math.hypot(px - qx, py - qy)
        if d != d:  # np.argmin stops at the first NaN
            return i, t, px, py, d
        if d < best_d or i == 0:
            best_i, best_d, best_t, best_x, best_y = i, d, t, px, py
    return best_i, best_t, best_x, best_y, best_d


@njit_cached(error_model="numpy")
def prune(pts: np.ndarray, qx: float, qy: float, search_distance: float) -> np.ndarray:
    """:func:`rldwa.planning.path.prune_path` of ``pts`` (N >= 2, D >= 2 columns)."""
    n_pts = pts.shape[0]
    s = arc_length(pts)
    n_search = 0
    while n_search < n_pts and s[n_search] <= search_distance:  # searchsorted(side="right")
        n_search += 1
    n_search = min(max(n_search + 1, 2), n_pts)
    i, t, px, py, _ = project(pts, n_search, qx, qy)
    if t >= 1.0 - 1e-12:
        i = i + 1
        px, py = pts[i, 0], pts[i, 1]
    rest = n_pts - i - 1
    if rest > 0 and math.hypot(pts[i + 1, 0] - px, pts[i + 1, 1] - py) < 1e-9:
        return pts[i + 1:].copy()
    out = np.empty((rest + 1, pts.shape[1]))
    out[0] = pts[i]
    out[0, 0] = px
    out[0, 1] = py
    out[1:] = pts[i + 1:]
    return out


@njit_cached(error_model="numpy")
def local_path(pts: np.ndarray, qx: float, qy: float, search_distance: float, length: float
               ) -> tuple[np.ndarray, float, np.ndarray]:
    """The DWA's local path from a finite path ``pts`` (N >= 2, 2): :func:`prune` to the robot
    ``(qx, qy)``, then the shortest prefix reaching ``length`` m of arc (at least 2 points;
    ``searchsorted(side="right") + 1``). Returns the prefix (P, 2), the path length beyond it,
    m, and the prefix's arc length (P,) (a prefix of the pruned path's). P may be 1 (the
    pruned path had one point; remaining length then 0)."""
    p = prune(pts, qx, qy, search_distance)
    n_p = p.shape[0]
    if n_p <= 1:
        return p, 0.0, np.zeros(n_p)
    s = arc_length(p)
    n = n_p
    if n_p > 2:
        k = 0
        while k < n_p and s[k] <= length:  # searchsorted(side="right")
            k += 1
        n = min(max(k + 1, 2), n_p)
    return p[:n].copy(), max(s[n_p - 1] - s[n - 1], 0.0), s[:n].copy()


@njit_cached(error_model="numpy")
def scan_points(r: np.ndarray, rmin: float, rmax: float, angle_min: float, inc: float,
                x: float, y: float, th: float) -> np.ndarray:
    """:func:`rldwa.planning.costmap.scan_points` after its argument checks: the valid returns
    of the ranges ``r`` (N,) as map-frame points (M, 2) (REP 117; ``-inf`` kept at ``rmin`` when
    ``rmin`` is positive and finite)."""
    n = r.shape[0]
    out = np.empty((n, 2))
    m = 0
    close_ok = rmin > 0.0 and math.isfinite(rmin)
    for k in range(n):
        rk = r[k]
        keep = math.isfinite(rk) and rk >= rmin and rk <= rmax and rk > 0.0
        if close_ok and rk == -np.inf:
            keep = True
            rk = rmin
        if not keep:
            continue
        a = angle_min + inc * k + th
        px = x + rk * math.cos(a)
        py = y + rk * math.sin(a)
        if math.isfinite(px) and math.isfinite(py):
            out[m, 0] = px
            out[m, 1] = py
            m += 1
    return out[:m].copy()


__all__ = ["arc_length", "local_path", "project", "prune", "scan_points"]
