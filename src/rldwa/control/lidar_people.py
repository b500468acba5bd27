"""People near the robot in the LiDAR scan: segments that move into space seen free before.

The camera sees a person only inside its field of view; a person who walks at the robot from
behind or from the side is unknown to the personal-space critic and to the retreat
(:mod:`rldwa.planning.dwa.proximity`) unless the scan shows them. :class:`LidarPeopleTracker`
does what a 2D person tracker does in its simplest form (segments of consecutive returns, as in
Arras, Martinez Mozos and Burgard, *Using Boosted Features for the Detection of People in 2D
Range Data*, ICRA 2007, without the learned classifier; motion by free-space violation, as in
occupancy-based moving-object detection), once per new scan:

1. the returns within ``max_range`` are placed in the map frame with the odometry pose and split
   into segments where consecutive returns lie more than ``cluster_gap`` apart; segments of at
   least ``min_points`` returns and at most ``max_width`` m end to end are candidates. A person
   who walks beside a wall or furniture merges with it into one wider segment; there each block
   of consecutive *moving* returns (step 2; one static return inside a block does not split
   it) of at least ``min_points`` returns and at most ``max_width`` m is a candidate of its own
   (measured, ``real`` random-760: the lost target walked along a wall at the searching robot
   inside a 2.1 m segment for 0.95 s and was reported 0.46 m away, 8 contact steps);
2. a candidate is *moving* when at least ``min_moving`` of its returns lie where an earlier scan
   (the newest at least ``lag`` s old, or the newest at least ``long_lag`` s old, each placed
   with its own odometry pose) saw free space: the
   earlier beams nearest that direction (the nearest and its two neighbours) all reached more than
   ``free_margin`` (plus 5 % of the range) beyond the point. A static wall or piece of furniture
   never violates the earlier scan, also when the odometry has drifted off the map (the drift
   within ``lag`` is millimetres), nor does a wall that a moving robot uncovers (the earlier ray
   stopped short of it). Testing the returns against the static map instead mistook walls seen
   with the ``real`` profile's odometry drift for walkers (s3-clutter, diff: 3138 of 4280
   reported rows far from any person), and the retreats they caused doubled diff's error. The
   long baseline is for people who walk slowly at the sensor: their front moves toward it by
   ``v * lag``, 0.18 m at 0.5 m/s over one 5.5 Hz scan period past 0.3 s, under the margin
   (``real`` random-2, omni-rl: the target came back at the robot at 0.5 m/s from behind a
   standing walker, unseen by the camera and by the scan, and walked into it);
3. the centre of a body of diameter ``w`` seen from the side of the sensor lies ``pi w / 8``
   behind the mean of its returns along the line of sight (the mean depth of a half circle
   sampled evenly across); moving candidates are associated with the tracks greedily, nearest
   first, within ``gate`` m of the track's predicted position; a track's velocity is the
   least-squares slope of its positions over the last ``window`` s (at least half of it
   spanned); tracks unseen for ``forget`` s are dropped.

**Frames.** The free-space test compares scans placed with their own poses, so it needs poses
that are consistent from scan to scan, not ones that are right in the map: a map localiser
(AMCL, :class:`~rldwa.sim.timing.MapLocalization`) corrects the map-frame pose in steps of
centimetres and a degree, and a wall 5 m away then moves by ~0.1 m between two scans (measured:
``real`` with independent 5 cm / 0.02 rad localiser errors, 5 of 64 random apartments had
person contacts against 1 with dead reckoning). Given the pose in a continuous local frame too
(ROS's ``odom``, ``local`` in :meth:`update`), the tracker works in that frame and converts at
its interface with the latest ``map <- local`` transform: everything it returns and takes is in
the map frame.

A person walking straight away from the sensor does not violate the earlier scan (their surface
moves into space that was behind them): they are no threat to the personal space. Only tracks
faster than ``min_speed`` at some point are reported (:meth:`LidarPeopleTracker.states`).
Nothing here knows the simulator.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from rldwa.control import lidar_kernels
from rldwa.geometry import Pose2D, map_from_local
from rldwa.planning.costmap import scan_points
from rldwa.types import LaserScan, Odometry


class _Track:
    __slots__ = ("born", "hist", "id", "moved", "v")

    def __init__(self, t: float, z: np.ndarray, track_id: int = 0) -> None:
        self.id = track_id
        self.born = t
        self.hist: deque[tuple[float, np.ndarray]] = deque([(t, z)])
        self.v = np.zeros(2)
        self.moved = False

    @property
    def t(self) -> float:
        return self.hist[-1][0]

    @property
    def x(self) -> np.ndarray:
        return self.hist[-1][1]


def velocity_fit_reference(ts: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """The least-squares slope (2,) of positions ``xs`` (n, 2) over times ``ts`` (n,), m/s, in
    NumPy (the compiled :func:`rldwa.control.lidar_kernels.velocity_fit` equals it)."""
    dt = ts - ts.mean()
    return (dt[:, None] * (xs - xs.mean(axis=0))).sum(axis=0) / float((dt * dt).sum())


def scan_segments(points: np.ndarray, gap: float) -> list[np.ndarray]:
    """Split points (M, 2), in beam order around the scan, where consecutive points lie more
    than ``gap`` m apart; the last segment joins the first if the scan closes on itself.
    Returns index arrays into ``points``. The NumPy reference of the compiled
    :func:`rldwa.control.lidar_kernels.segment_runs` that :meth:`LidarPeopleTracker.detect`
    runs."""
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
    max_range : float
        Returns beyond this range are ignored, m.
    cluster_gap : float
        Largest distance between consecutive returns of one segment, m.
    min_points : int
        Fewest returns of a candidate.
    max_width : float
        Largest end-to-end size of a candidate, m.
    lag : float
        Age of the earlier scan the returns are tested against, s.
    long_lag : float
        Age of the second earlier scan they are tested against, s (0 or <= ``lag``: none).
    free_margin : float
        How far beyond a return the earlier beams must have reached, m (plus 5 % of the range).
    min_moving : int
        Fewest returns in earlier free space that make a candidate moving.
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

    def __init__(self, max_range: float = 5.0, cluster_gap: float = 0.2, min_points: int = 3,
                 max_width: float = 0.8, lag: float = 0.3, long_lag: float = 1.0,
                 free_margin: float = 0.15,
                 min_moving: int = 2, gate: float = 0.6, window: float = 0.8,
                 forget: float = 1.0, min_speed: float = 0.3, max_speed: float = 2.0) -> None:
        self.max_range = float(max_range)
        self.cluster_gap = float(cluster_gap)
        self.min_points = int(min_points)
        self.max_width = float(max_width)
        self.lag = float(lag)
        self.long_lag = float(long_lag)
        self.free_margin = float(free_margin)
        self.min_moving = int(min_moving)
        self.gate = float(gate)
        self.window = float(window)
        self.forget = float(forget)
        self.min_speed = float(min_speed)
        self.max_speed = float(max_speed)
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self._tracks: list[_Track] = []
        self._next_id = 0
        self._stamp = math.nan
        self._past: deque[tuple[float, tuple[float, float, float], LaserScan]] = deque()
        #: ``map <- local`` (None: the identity, no local pose given).
        self._frame: Pose2D | None = None

    # ------------------------------------------------------------------ frames
    def _to_map(self, xy: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """A local-frame point (2,) (and velocity (2,), appended) in the map frame."""
        f = self._frame
        if f is not None:
            xy = f.transform_points(xy)[0]
            if v is not None:
                v = Pose2D(0.0, 0.0, f.theta).transform_points(v)[0]
        return xy if v is None else np.r_[xy, v]

    def _to_local(self, xy: np.ndarray) -> np.ndarray:
        """A map-frame point (2,) in the local frame."""
        f = self._frame
        return np.asarray(xy, dtype=float) if f is None else f.to_local(xy)[0]

    @property
    def _lags(self) -> tuple[float, ...]:
        return (self.lag, self.long_lag) if self.long_lag > self.lag else (self.lag,)

    def _old_scan(self, t: float, lag: float
                  ) -> tuple[tuple[float, float, float], LaserScan, np.ndarray] | None:
        """The newest earlier scan at least ``lag`` s old: its pose, the scan and its ranges
        (float, contiguous); None without one, or when it has no usable beams."""
        old = None
        for rec in self._past:  # oldest first: keep the newest that is old enough
            if t - rec[0] >= lag - 1e-9:
                old = rec
        if old is None:
            return None
        _, pose, sc = old
        r_old = np.ascontiguousarray(sc.ranges, dtype=float).reshape(-1)
        if r_old.size == 0 or not (math.isfinite(sc.angle_increment)
                                   and sc.angle_increment != 0.0):
            return None
        return pose, sc, r_old

    @staticmethod
    def _full_turn(sc: LaserScan, n: int) -> bool:
        return bool(abs(n * sc.angle_increment - 2.0 * math.pi) < 1e-6)

    def _free_inputs(self, pts: np.ndarray, t: float, lag: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool] | None:
        """What the free-space test needs of the newest earlier scan at least ``lag`` s old:
        each point's bearing from that scan's first beam (rad) and range from its pose (m), its
        ranges, beam increment and whether its beams cover the whole turn; None without one."""
        old = self._old_scan(t, lag) if len(pts) else None
        if old is None:
            return None
        (x, y, th), sc, r_old = old
        d = pts - np.array([x, y])
        rng = np.hypot(d[:, 0], d[:, 1])
        ang = np.arctan2(d[:, 1], d[:, 0]) - th - sc.angle_min
        return ang, rng, r_old, float(sc.angle_increment), self._full_turn(sc, r_old.size)

    def _free_before(self, pts: np.ndarray, t: float) -> np.ndarray:
        """Whether each map point (M, 2) lay in space the earlier scan saw free (module docstring);
        all False without an earlier scan at least ``lag`` s old. Compiled
        (:func:`rldwa.control.lidar_kernels.offsets`, ``free_before_bearing``; NumPy's
        ``arctan2`` between; :meth:`_free_before_reference`)."""
        free = np.zeros(len(pts), bool)
        if len(pts) == 0:
            return free
        for lag in self._lags:
            old = self._old_scan(t, lag)
            if old is None:
                continue
            (x, y, th), sc, r_old = old
            dx, dy, rng = lidar_kernels.offsets(pts, x, y)
            free |= lidar_kernels.free_before_bearing(
                np.arctan2(dy, dx), th, sc.angle_min, rng, r_old, float(sc.angle_increment),
                self._full_turn(sc, r_old.size), self.free_margin)
        return free

    def _free_before_reference(self, pts: np.ndarray, t: float) -> np.ndarray:
        """The NumPy :meth:`_free_before`."""
        out = np.zeros(len(pts), bool)
        for lag in self._lags:
            out |= self._free_before_one(pts, t, lag)
        return out

    def _free_before_one(self, pts: np.ndarray, t: float, lag: float) -> np.ndarray:
        inputs = self._free_inputs(pts, t, lag)
        if inputs is None:
            return np.zeros(len(pts), bool)
        ang, rng, r_old, inc, full = inputs
        n = r_old.size
        with np.errstate(invalid="ignore"):
            reach = np.where(np.isnan(r_old) | (r_old < 0), 0.0, r_old)
        reach = np.where(np.isneginf(r_old), 0.0, reach)  # closer than range_min: blocked
        reach = np.where(np.isposinf(r_old), np.inf, reach)  # nothing in range: free
        k = np.rint(np.mod(ang, 2.0 * math.pi) / inc).astype(int)
        free = np.ones(len(pts), bool)
        for off in (-1, 0, 1):
            j = k + off
            j = np.mod(j, n) if full else j
            inside = (j >= 0) & (j < n)
            jj = np.clip(j, 0, n - 1)
            free &= inside & (reach[jj] > rng + self.free_margin + 0.05 * rng)
        return free

    def detect(self, scan: LaserScan, odom: Odometry) -> np.ndarray:
        """Moving person candidates ``[x, y]`` (K, 2) in the frame of ``odom`` (the tracker's
        working frame: the local one when :meth:`update` has it), m, from one scan (against the
        earlier scans :meth:`update` kept)."""
        pose = (float(odom.x), float(odom.y), float(odom.theta))
        pts = scan_points(scan, pose)
        if len(pts) == 0:
            return np.empty((0, 2))
        # compiled (detect_reference: the NumPy statements)
        pts = lidar_kernels.within_range(pts, pose[0], pose[1], self.max_range)
        moving = self._free_before(pts, float(scan.stamp))
        # segments (scan_segments) and their moving counts and widths
        starts, lengths = lidar_kernels.segment_runs(pts, self.cluster_gap)
        count, width = lidar_kernels.run_stats(pts, moving, starts, lengths)
        runs = lidar_kernels.candidate_runs(lengths, count, width, self.min_points,
                                            self.min_moving, self.max_width)
        starts, lengths, width, runs = self._with_moving_blocks(pts, moving, starts, lengths,
                                                                count, width, runs)
        return self._centres(pts, starts, lengths, width, runs, pose)

    def detect_reference(self, scan: LaserScan, odom: Odometry) -> np.ndarray:
        """:meth:`detect` in NumPy statements (and the compiled free-space test's reference)."""
        pose = (float(odom.x), float(odom.y), float(odom.theta))
        pts = scan_points(scan, pose)
        if len(pts) == 0:
            return np.empty((0, 2))
        rng = np.hypot(pts[:, 0] - pose[0], pts[:, 1] - pose[1])
        pts = np.ascontiguousarray(pts[rng <= self.max_range])
        moving = self._free_before_reference(pts, float(scan.stamp))
        starts, lengths = lidar_kernels.segment_runs(pts, self.cluster_gap)
        count, width = lidar_kernels.run_stats(pts, moving, starts, lengths)
        keep = (lengths >= self.min_points) & (count >= self.min_moving) & (
            width <= self.max_width)
        blocks = self.moving_blocks_reference(pts, moving, starts, lengths, count, width)
        starts, lengths, width, runs = self._append_blocks(starts, lengths, width,
                                                           np.flatnonzero(keep), blocks)
        return self._centres(pts, starts, lengths, width, runs, pose)

    def _with_moving_blocks(self, pts: np.ndarray, moving: np.ndarray, starts: np.ndarray,
                            lengths: np.ndarray, count: np.ndarray, width: np.ndarray,
                            runs: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step 1's moving blocks inside segments wider than ``max_width``, appended to the runs
        ``(starts, lengths, width)`` and to the candidate indices ``runs`` (module docstring;
        compiled: :func:`rldwa.control.lidar_kernels.moving_blocks`)."""
        blocks = lidar_kernels.moving_blocks(
            pts, np.ascontiguousarray(moving, dtype=np.bool_), starts, lengths, count, width,
            self.min_points, self.min_moving, self.max_width)
        return self._append_blocks(starts, lengths, width, runs, blocks)

    @staticmethod
    def _append_blocks(starts: np.ndarray, lengths: np.ndarray, width: np.ndarray,
                       runs: np.ndarray, blocks: tuple[np.ndarray, np.ndarray, np.ndarray]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The runs with the moving ``blocks`` ``(start, length, width)`` appended, and the
        candidate indices ``runs`` with theirs."""
        bs, bl, bw = blocks
        if len(bs) == 0:
            return starts, lengths, width, runs
        n = len(starts)
        return (np.concatenate((starts, bs)), np.concatenate((lengths, bl)),
                np.concatenate((width, bw)),
                np.concatenate((np.asarray(runs, dtype=np.int64), n + np.arange(len(bs)))))

    def moving_blocks_reference(self, pts: np.ndarray, moving: np.ndarray, starts: np.ndarray,
                                lengths: np.ndarray, count: np.ndarray, width: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """NumPy statement of :func:`rldwa.control.lidar_kernels.moving_blocks`:
        ``(start, length, width)`` of each moving block."""
        m = len(pts)
        wide = np.flatnonzero((width > self.max_width) & (count >= self.min_moving))
        moving = np.asarray(moving, dtype=bool)
        extra: list[tuple[int, int, float]] = []
        for r in wide:
            idx = (starts[r] + np.arange(lengths[r])) % m
            mv = moving[idx]
            # close one-return holes, then take the maximal runs of moving returns
            filled = mv.copy()
            filled[1:-1] |= mv[:-2] & mv[2:]
            edges = np.diff(np.concatenate(([0], filled.astype(np.int8), [0])))
            for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                            strict=True):
                if b - a < self.min_points:
                    continue
                i0, i1 = idx[a], idx[b - 1]
                w = float(np.hypot(*(pts[i1] - pts[i0])))
                if w <= self.max_width:
                    extra.append((int(i0), int(b - a), w))
        e = np.array(extra, dtype=float).reshape(-1, 3)
        return e[:, 0].astype(np.int64), e[:, 1].astype(np.int64), e[:, 2]

    @staticmethod
    def _centres(pts: np.ndarray, starts: np.ndarray, lengths: np.ndarray, width: np.ndarray,
                 runs: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
        """Step 3's body centres (K, 2) of the candidate ``runs``, m."""
        out = []
        for r in runs:
            p = pts[(starts[r] + np.arange(lengths[r])) % len(pts)]
            c = p.mean(axis=0)
            u = c - np.array(pose[:2])
            n = float(np.hypot(*u))
            if n > 1e-9:
                c = c + (math.pi / 8.0) * max(float(width[r]), 0.1) * u / n
            out.append(c)
        return np.array(out, dtype=float).reshape(-1, 2)

    def update(self, scan: LaserScan | None, odom: Odometry | None,
               local: Odometry | None = None) -> None:
        """Fuse one scan (a scan already seen, by its stamp, is skipped).

        ``odom``: the robot pose in the map frame; ``local``: the same pose in a continuous
        local frame (ROS ``odom``), if the host has one (module docstring, *Frames*).
        """
        if scan is None or odom is None:
            return
        t = float(scan.stamp)
        if not math.isfinite(t) or t == self._stamp:
            return
        self._stamp = t
        frame = None if local is None else map_from_local(
            (odom.x, odom.y, odom.theta), (local.x, local.y, local.theta))
        if frame is not None:
            self._frame = frame
            odom = local
        cands = self.detect(scan, odom)
        self._past.append((t, (float(odom.x), float(odom.y), float(odom.theta)), scan))
        keep = max(self._lags)
        while len(self._past) > 1 and t - self._past[1][0] >= keep - 1e-9:
            self._past.popleft()  # keep the newest scan old enough, and the newer ones
        free = list(range(len(self._tracks)))
        pairs = []
        for j, z in enumerate(cands):
            for i in free:
                tr = self._tracks[i]
                # |z - (x + v (t - t_track))| in scalars, NumPy's operations
                dt = t - tr.t
                x, v = tr.x, tr.v
                d = float(np.hypot(z[0] - (x[0] + v[0] * dt), z[1] - (x[1] + v[1] * dt)))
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
                self._tracks.append(_Track(t, z, self._next_id))
                self._next_id += 1
        self._tracks = [tr for tr in self._tracks if t - tr.t <= self.forget]

    def _observe(self, tr: _Track, t: float, z: np.ndarray) -> None:
        tr.hist.append((t, z))
        while tr.hist and t - tr.hist[0][0] > self.window:
            tr.hist.popleft()
        ts = np.array([h[0] for h in tr.hist])
        if len(ts) < 3 or ts[-1] - ts[0] < 0.5 * self.window:
            return
        xs = np.array([h[1] for h in tr.hist])
        if xs.shape == (len(ts), 2) and ts.dtype == xs.dtype == np.float64:
            v = lidar_kernels.velocity_fit(ts, xs)  # compiled, the NumPy expression's order
        else:
            v = velocity_fit_reference(ts, xs)
        s = float(np.hypot(*v))
        if s > self.max_speed:
            v *= self.max_speed / s
        tr.v = v
        tr.moved = tr.moved or s > self.min_speed

    def states(self, time: float) -> np.ndarray:
        """``[x, y, vx, vy]`` rows (K, 4) of the tracks that have moved, predicted to ``time``
        (s), m and m/s."""
        rows = [self._to_map(tr.x + tr.v * max(0.0, time - tr.t), tr.v)
                for tr in self._tracks if tr.moved]
        return np.array(rows, dtype=float).reshape(-1, 4)

    def nearest(self, xy: np.ndarray, time: float, within: float) -> int | None:
        """Id of the track (moved or not) whose position predicted to ``time`` lies nearest to
        ``xy`` (m, map frame) and within ``within`` m, if any."""
        best, best_d = None, float(within)
        xy = self._to_local(xy)
        for tr in self._tracks:
            q = tr.x + tr.v * max(0.0, time - tr.t)
            d = float(np.hypot(q[0] - xy[0], q[1] - xy[1]))
            if d <= best_d:
                best, best_d = tr.id, d
        return best

    def moving_within(self, xy: np.ndarray, radius: float,
                      born_after: float = -math.inf) -> list[int]:
        """Ids of the tracks that have moved, started after ``born_after`` (s), whose latest
        position lies within ``radius`` m of ``xy`` (m, map frame)."""
        return [tr.id for tr in self._within(xy, radius) if tr.moved and tr.born > born_after]

    def tracks_within(self, xy: np.ndarray, radius: float) -> list[int]:
        """Ids of the tracks (moved or not) whose latest position lies within ``radius`` m of
        ``xy`` (m, map frame)."""
        return [tr.id for tr in self._within(xy, radius)]

    def _within(self, xy: np.ndarray, radius: float) -> list[_Track]:
        """The tracks whose latest position lies within ``radius`` m of ``xy`` (map frame)."""
        q = self._to_local(xy)
        return [tr for tr in self._tracks
                if float(np.hypot(tr.x[0] - q[0], tr.x[1] - q[1])) <= radius]

    def track_ids(self) -> set[int]:
        """Ids of the tracks alive (moved or not)."""
        return {tr.id for tr in self._tracks}

    def predicted(self, track_id: int, time: float) -> np.ndarray | None:
        """Position (2,) of track ``track_id`` predicted to ``time`` (s) with its velocity, m;
        None once the track is dropped."""
        for tr in self._tracks:
            if tr.id == track_id:
                return self._to_map(tr.x + tr.v * (time - tr.t))
        return None

    def last(self, track_id: int) -> tuple[float, float, float] | None:
        """The latest position ``(x, y, stamp)`` of track ``track_id`` (m, m, s: the stamp of the
        scan that saw it), or None once the track is dropped."""
        for tr in self._tracks:
            if tr.id == track_id:
                q = self._to_map(tr.x)
                return float(q[0]), float(q[1]), tr.t
        return None


__all__ = ["LidarPeopleTracker", "scan_segments", "velocity_fit_reference"]
