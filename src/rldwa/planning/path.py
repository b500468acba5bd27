"""Path operations: truncation before the person (Nav2 ``TruncatePath``), pruning, resampling.

A path is an array of world points (N, 2) or poses (N, 3) ``[x, y, yaw]`` in metres and radians,
ordered from the robot to the goal.
"""

from __future__ import annotations

import math

import numpy as np

from rldwa.planning import path_kernels


def path_yaws(points: np.ndarray) -> np.ndarray:
    """Heading of each pose along a polyline (N,), rad: the direction to the next point.

    The last pose repeats the previous heading (0 for a single point).
    """
    pts = np.asarray(points, dtype=float)[:, :2]
    if len(pts) < 2:
        return np.zeros(len(pts))
    d = np.diff(pts, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return np.append(yaw, yaw[-1])


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length ``s_i`` (N,) of a polyline, m, ``s_0 = 0`` (compiled:
    :func:`rldwa.planning.path_kernels.arc_length`, equal to :func:`arc_length_reference`)."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim == 2 and pts.shape[1] >= 2:
        return path_kernels.arc_length(pts)
    return arc_length_reference(pts)


def arc_length_reference(points: np.ndarray) -> np.ndarray:
    """The NumPy :func:`arc_length`."""
    pts = np.asarray(points, dtype=float)[:, :2]
    if len(pts) == 0:
        return np.zeros(0)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    return np.concatenate(([0.0], np.cumsum(seg)))


def truncate_path(
    path: np.ndarray, truncate_distance: float, person_xy: np.ndarray | None = None
) -> np.ndarray:
    """Nav2 ``TruncatePath``: end the path ``truncate_distance`` before the person.

    Poses are dropped from the end while the straight-line distance from the last remaining pose
    to the reference point (``person_xy``, default the path's final point) is below
    ``truncate_distance``, keeping at least two poses. The last pose is then oriented toward the
    reference point (unless it coincides with it); the other poses face the next one.

    Parameters
    ----------
    path : ndarray, shape (N, 2) or (N, 3)
        World path, m.
    truncate_distance : float
        m (>= 0).
    person_xy : array-like of 2 floats, optional
        The person's position, m.

    Returns
    -------
    ndarray, shape (K, 3)
        Poses ``[x, y, yaw]``, ``K = min(N, max(2, ...))``; (0, 3) for an empty path.
    """
    pts = np.asarray(path, dtype=float)
    if pts.ndim != 2 or len(pts) == 0:
        return np.empty((0, 3))
    pts = pts[:, :2]
    ref = pts[-1] if person_xy is None else np.asarray(person_xy, dtype=float).reshape(2)
    dist = np.hypot(pts[:, 0] - ref[0], pts[:, 1] - ref[1])
    # Nav2 pops from the back while dist(back, final) < truncate_distance and size > 2: keep the
    # prefix up to the last pose that is not within the distance, but at least two poses.
    keep = len(pts)
    while keep > 2 and dist[keep - 1] < truncate_distance:
        keep -= 1
    out = pts[:keep]
    yaw = path_yaws(out)
    dx, dy = ref[0] - out[-1, 0], ref[1] - out[-1, 1]
    if math.hypot(dx, dy) > 1e-9 and math.isfinite(dx) and math.isfinite(dy):
        yaw[-1] = math.atan2(dy, dx)
    return np.column_stack((out, yaw))


def project_onto_path(path: np.ndarray, xy: np.ndarray) -> tuple[int, float, np.ndarray, float]:
    """Closest point of a polyline to ``xy``.

    Returns
    -------
    segment : int
        Index ``i`` of the segment ``path[i] -> path[i+1]`` (0 for a single point).
    t : float
        Position along that segment in [0, 1].
    point : ndarray, shape (2,)
        The closest point, m.
    distance : float
        Its distance to ``xy``, m.
    """
    pts = np.asarray(path, dtype=float)
    q = np.asarray(xy, dtype=float).reshape(2)
    if pts.ndim == 2 and pts.shape[1] >= 2 and len(pts) >= 2:
        i, t, px, py, d = path_kernels.project(pts, len(pts), float(q[0]), float(q[1]))
        return int(i), float(t), np.array([px, py]), float(d)
    return project_onto_path_reference(pts, q)


def project_onto_path_reference(path: np.ndarray, xy: np.ndarray
                                ) -> tuple[int, float, np.ndarray, float]:
    """The NumPy :func:`project_onto_path`."""
    pts = np.asarray(path, dtype=float)[:, :2]
    q = np.asarray(xy, dtype=float).reshape(2)
    if len(pts) == 1:
        return 0, 0.0, pts[0].copy(), float(np.hypot(*(pts[0] - q)))
    a, b = pts[:-1], pts[1:]
    ab = b - a
    den = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    proj = a + t[:, None] * ab
    d = np.hypot(proj[:, 0] - q[0], proj[:, 1] - q[1])
    i = int(np.argmin(d))
    return i, float(t[i]), proj[i], float(d[i])


def prune_path(path: np.ndarray, robot_xy: np.ndarray, search_distance: float = 2.0) -> np.ndarray:
    """Drop the part of ``path`` the robot has already passed.

    The robot is projected onto the first ``search_distance`` metres of the path (so that a path
    folding back near itself is not skipped ahead); the result starts at that projection and keeps
    the rest. Columns beyond x, y (a yaw) are kept for the original points; the projected point
    takes the yaw of its segment's start.

    Returns
    -------
    ndarray, shape (K, D)
        ``K >= 1`` for a non-empty path.
    """
    pts = np.asarray(path, dtype=float)
    if len(pts) <= 1:
        return pts.copy()
    if pts.ndim == 2 and pts.shape[1] >= 2:
        q = np.asarray(robot_xy, dtype=float).reshape(2)
        return path_kernels.prune(pts, float(q[0]), float(q[1]), float(search_distance))
    return prune_path_reference(pts, robot_xy, search_distance)


def prune_path_reference(path: np.ndarray, robot_xy: np.ndarray,
                         search_distance: float = 2.0) -> np.ndarray:
    """The NumPy :func:`prune_path` (the compiled :func:`rldwa.planning.path_kernels.prune`
    equals it bit for bit)."""
    pts = np.asarray(path, dtype=float)
    if len(pts) <= 1:
        return pts.copy()
    s = arc_length_reference(pts)
    n_search = int(np.searchsorted(s, search_distance, side="right")) + 1
    n_search = min(max(n_search, 2), len(pts))
    i, t, proj, _ = project_onto_path_reference(pts[:n_search], robot_xy)
    if t >= 1.0 - 1e-12:
        i, t = i + 1, 0.0
        proj = pts[i, :2]
    head = pts[i].copy()
    head[:2] = proj
    rest = pts[i + 1:]
    if len(rest) and np.hypot(*(rest[0, :2] - head[:2])) < 1e-9:
        return rest.copy()
    return np.vstack((head[None, :], rest))


def resample_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """Points (K, 2) at equal arc-length ``spacing`` (m) along the polyline, ends included."""
    pts = np.asarray(path, dtype=float)[:, :2]
    if len(pts) < 2:
        return pts.copy()
    s = arc_length(pts)
    keep = np.concatenate(([True], np.diff(s) > 1e-12))
    pts, s = pts[keep], s[keep]
    if len(pts) < 2:
        return pts[:1].copy()
    n = max(math.ceil(s[-1] / spacing), 1)
    si = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack((np.interp(si, s, pts[:, 0]), np.interp(si, s, pts[:, 1])))


def smooth_path(path: np.ndarray, window: int = 5) -> np.ndarray:
    """Moving-average smoothing (odd ``window`` points) of a polyline; the end points are kept.

    Removes the staircase of an 8-connected grid path. Near the ends the window shrinks
    symmetrically so that the first and last points stay where they are.
    """
    pts = np.asarray(path, dtype=float)[:, :2]
    n = len(pts)
    half = window // 2
    if n < 3 or half < 1:
        return pts.copy()
    c = np.vstack((np.zeros((1, 2)), np.cumsum(pts, axis=0)))
    i = np.arange(n)
    h = np.minimum(np.minimum(i, n - 1 - i), half)
    return (c[i + h + 1] - c[i - h]) / (2 * h + 1)[:, None]


def clip_path(path: np.ndarray, length: float) -> np.ndarray:
    """The first ``length`` metres of the path (at least the first two points)."""
    pts = np.asarray(path, dtype=float)
    if len(pts) <= 2:
        return pts.copy()
    s = arc_length(pts)
    k = int(np.searchsorted(s, length, side="right"))
    return pts[: max(k + 1, 2)].copy()
