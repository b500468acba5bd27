"""People near the robot in the LiDAR scan: moving clusters the static map does not explain.

The camera sees a person only inside its field of view; a person who walks at the robot from
behind or from the side is unknown to the personal-space critic and to the retreat
(:mod:`rldwa.planning.dwa.proximity`) unless the scan shows them. :class:`LidarPeopleTracker`
does what a 2D leg/body tracker does (after Arras, Martinez Mozos and Burgard, *Using Boosted
Features for the Detection of People in 2D Range Data*, ICRA 2007, in its simplest form:
segments of consecutive returns, no learned classifier), once per new scan:

1. every valid return within ``max_range`` of the robot is placed in the map frame with the
   odometry pose; returns farther than ``map_margin`` from the static map's obstacles are
   *unexplained* (a wall seen with the odometry's drift stays within a few centimetres);
2. consecutive unexplained returns (beam order, the scan wraps around) closer than
   ``cluster_gap`` to each other form a segment; segments of at least ``min_points`` returns
   and at most ``max_width`` m end to end are person candidates. The centre of a body of
   diameter ``w`` seen from the side of the sensor lies ``pi w / 8`` behind the mean of its
   returns along the line of sight (the mean depth of a half circle sampled evenly across);
3. candidates are associated with the tracks greedily, nearest first, within ``gate`` m of the
   track's predicted position; a track's velocity is the least-squares slope of its positions
   over the last ``window`` s (at least half of it spanned); tracks unseen for ``forget`` s are
   dropped.

Only tracks that have *moved* (speed above ``min_speed`` at some point while tracked) are
reported (:meth:`LidarPeopleTracker.states`): a chair that is not in the map is an obstacle
for the DWA's scan points, not a person to keep a personal space from, and a paper scenario
with unmapped furniture behaves as before. Nothing here knows the simulator.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from rldwa.planning.costmap import scan_points
from rldwa.types import LaserScan, Odometry
from rldwa.world.grid import OccupancyGrid


class _Track:
    __slots__ = ("hist", "moved", "v")

    def __init__(self, t: float, z: np.ndarray) -> None:
        self.hist: deque[tuple[float, np.ndarray]] = deque([(t, z)])
        self.v = np.zeros(2)
        self.moved = False

    @property
    def t(self) -> float:
        return self.hist[-1][0]

    @property
    def x(self) -> np.ndarray:
        return self.hist[-1][1]


def scan_segments(points: np.ndarray, gap: float) -> list[np.ndarray]:
    """Split points (M, 2), in beam order around the scan, where consecutive points lie more
    than ``gap`` m apart; the last segment joins the first if the scan closes on itself.
    Returns index arrays into ``points``."""
    m = len(points)
    if m == 0:
        return []
    step = np.hypot(*np.diff(points, axis=0).T) if m > 1 else np.empty(0)
    cuts = np.flatnonzero(step > gap) + 1
    segs = np.split(np.arange(m), cuts)
    if len(segs) > 1 and float(np.hypot(*(points[0] - points[-1]))) <= gap:
        segs = [np.r_[segs[-1], segs[0]], *segs[1:-1]]
    return segs


class LidarPeopleTracker:
    """Moving people in the LiDAR scan (module docstring).

    Parameters
    ----------
    grid : OccupancyGrid
        The static map (map frame).
    max_range : float
        Returns beyond this range are ignored, m.
    map_margin : float
        Returns closer than this to a static obstacle are explained by the map, m.
    cluster_gap : float
        Largest distance between consecutive returns of one segment, m.
    min_points : int
        Fewest returns of a candidate.
    max_width : float
        Largest end-to-end size of a candidate, m.
    gate : float
        Association radius around a track's predicted position, m.
    window : float
        Span of the velocity fit, s.
    forget : float
        A track unseen this long is dropped, s.
    min_speed : float
        A track counts as a person once it has moved faster than this, m/s.
    max_speed : float
        Fitted velocities are clipped to this, m/s.
    """

    def __init__(self, grid: OccupancyGrid, max_range: float = 5.0, map_margin: float = 0.15,
                 cluster_gap: float = 0.2, min_points: int = 3, max_width: float = 0.8,
                 gate: float = 0.6, window: float = 0.8, forget: float = 1.0,
                 min_speed: float = 0.3, max_speed: float = 2.0) -> None:
        self.grid = grid
        self.max_range = float(max_range)
        self.map_margin = float(map_margin)
        self.cluster_gap = float(cluster_gap)
        self.min_points = int(min_points)
        self.max_width = float(max_width)
        self.gate = float(gate)
        self.window = float(window)
        self.forget = float(forget)
        self.min_speed = float(min_speed)
        self.max_speed = float(max_speed)
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self._tracks: list[_Track] = []
        self._stamp = math.nan

    def detect(self, scan: LaserScan, odom: Odometry) -> np.ndarray:
        """Person candidates ``[x, y]`` (K, 2) in the map frame, m, from one scan."""
        pose = (float(odom.x), float(odom.y), float(odom.theta))
        pts = scan_points(scan, pose)
        if len(pts) == 0:
            return np.empty((0, 2))
        rng = np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1])
        keep = (rng <= self.max_range) & (self.grid.clearance(pts) > self.map_margin)
        pts = pts[keep]
        out = []
        for seg in scan_segments(pts, self.cluster_gap):
            if len(seg) < self.min_points:
                continue
            p = pts[seg]
            width = float(np.hypot(*(p[-1] - p[0])))
            if width > self.max_width:
                continue
            c = p.mean(axis=0)
            u = c - np.array(pose[:2])
            n = float(np.hypot(*u))
            if n > 1e-9:
                c = c + (math.pi / 8.0) * max(width, 0.1) * u / n
            out.append(c)
        return np.array(out, dtype=float).reshape(-1, 2)

    def update(self, scan: LaserScan | None, odom: Odometry | None) -> None:
        """Fuse one scan (a scan already seen, by its stamp, is skipped)."""
        if scan is None or odom is None:
            return
        t = float(scan.stamp)
        if not math.isfinite(t) or t == self._stamp:
            return
        self._stamp = t
        cands = self.detect(scan, odom)
        free = list(range(len(self._tracks)))
        pairs = []
        for j, z in enumerate(cands):
            for i in free:
                tr = self._tracks[i]
                d = float(np.hypot(*(z - (tr.x + tr.v * (t - tr.t)))))
                if d < self.gate:
                    pairs.append((d, i, j))
        pairs.sort()
        used_t: set[int] = set()
        used_c: set[int] = set()
        for _, i, j in pairs:
            if i in used_t or j in used_c:
                continue
            used_t.add(i)
            used_c.add(j)
            self._observe(self._tracks[i], t, cands[j])
        for j, z in enumerate(cands):
            if j not in used_c:
                self._tracks.append(_Track(t, z))
        self._tracks = [tr for tr in self._tracks if t - tr.t <= self.forget]

    def _observe(self, tr: _Track, t: float, z: np.ndarray) -> None:
        tr.hist.append((t, z))
        while tr.hist and t - tr.hist[0][0] > self.window:
            tr.hist.popleft()
        ts = np.array([h[0] for h in tr.hist])
        if len(ts) < 3 or ts[-1] - ts[0] < 0.5 * self.window:
            return
        xs = np.array([h[1] for h in tr.hist])
        dt = ts - ts.mean()
        v = (dt[:, None] * (xs - xs.mean(axis=0))).sum(axis=0) / float((dt * dt).sum())
        s = float(np.hypot(*v))
        if s > self.max_speed:
            v *= self.max_speed / s
        tr.v = v
        tr.moved = tr.moved or s > self.min_speed

    def states(self, time: float) -> np.ndarray:
        """``[x, y, vx, vy]`` rows (K, 4) of the tracks that have moved, predicted to ``time``
        (s), m and m/s."""
        rows = [np.r_[tr.x + tr.v * max(0.0, time - tr.t), tr.v]
                for tr in self._tracks if tr.moved]
        return np.array(rows, dtype=float).reshape(-1, 4)


__all__ = ["LidarPeopleTracker", "scan_segments"]
