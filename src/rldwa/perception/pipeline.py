"""The paper's perception pipeline: keypoints -> box -> SORT -> C -> depth -> (x_P, y_P).

:class:`PersonLocalizer` runs once per camera frame:

1. every detected person's COCO-17 keypoints give a box
   (:func:`~rldwa.perception.keypoints.bbox_from_keypoints`, clipped to the image; score = mean
   detected-joint score);
2. the boxes go through :class:`~rldwa.perception.sort.SortTracker` (called every frame, also with
   no boxes, so tracks age) in **yaw-stabilised** image coordinates. SORT's constant-velocity
   model assumes a still camera; a robot turning at omega shifts every box by about
   ``fx * omega * dt`` px per frame (25 px at 0.8 rad/s and 20 Hz: more than half the width of a
   person 6 m away, so IoU association fails while the robot searches by rotating). A column
   ``u`` is seen at bearing ``beta = atan((cx - u) / fx)`` (left positive); with the robot's
   unwrapped heading ``psi`` the column ``u_s = -fx (psi + beta)`` depends only on the world
   azimuth, so rotation no longer moves the boxes SORT sees;
3. the followed person is one track id, the **lock**:

   - at start the reported track whose box centre is nearest the image centre column (the robot
     is started facing the person it must follow); for the first ``START_WAIT`` s after
     someone was first seen, only a track within ``START_HALF_ANGLE`` of the centre may take
     it (no measurement meanwhile): the person in front may be missed in the first frames, and
     a walker to the side locked meanwhile is followed for a frame or more;
   - while the locked track lives (reported, or coasting up to SORT's ``max_age``) no older
     track is considered; a coasting frame gives no measurement, unless exactly one track born
     since the lock's last hit passes the gates below: it takes the lock (a person turning back
     at close range breaks SORT's box prediction and starts a new track; ``real`` random-147);
   - once SORT deletes it, the lock goes to the reported track whose measured position is
     nearest the target's **predicted** position (the last locked position moved on at the
     target's smoothed velocity, at most ``max_person_speed``, for at most ``PREDICT_FOR`` s:
     beyond that the direction is unknown; extrapolated for the whole loss, a wrong-way velocity
     moved the prediction away as fast as the gate grew and the person, seen again 1 m in front
     of the robot, was never re-acquired: ``real`` random-22, omni-rl, 60 s), within
     ``reacquire_gate + max_person_speed * elapsed`` (m), and, when the host passes appearance
     signatures (``appearance``: e.g. the torso colour histogram of
     :mod:`rldwa.perception.appearance` on real frames), whose signature lies within
     ``appearance_gate`` of the target's (an exponential average of its signatures while
     locked); the cost is the sum of both distances, each divided by its gate. None within the
     gates: no measurement, try again next frame;
   - every measurement of the locked track passes the same gates: when SORT has handed the
     track to someone else (two people crossing, IoU association only), it fails, the lock is
     dropped and the candidates are searched as above (``rejected_switches`` counts these);
   - every other reported track that can be located is listed in ``others`` (map frame), so
     that the follower keeps its personal space from those people too;

4. the locked person's centre C (:func:`~rldwa.perception.keypoints.centre_point`: shoulders,
   else hips; for the locked track, and a new track taking over from it, else elbows: a
   followed person too close for both of those pairs to be in the image,
   :data:`~rldwa.perception.keypoints.CLOSE_PAIR`), its depth
   (median over a small window, :func:`~rldwa.perception.localize.depth_at`) and the camera model
   give the body-surface point in the map frame; readings outside the camera range
   ``[range_min, range_max]`` are rejected;
5. the surface point is pushed ``surface_offset`` m further along the horizontal viewing ray to
   the body axis (half a chest depth; 0 gives the paper's raw surface point).

Every measurement carries the frame's **capture stamp** (the ``stamp`` given to
:meth:`PersonLocalizer.update`, not the time it is used). With ``output_frame="base"`` it is
given in the robot frame at that stamp (``PersonMeasurement.frame == "base"``), so that the
follower places it with its own pose at the stamp (:mod:`rldwa.control.pose_history`); the
robot pose passed in then only serves the yaw stabilisation and the re-acquisition gate.
SORT's age and confirmation are frame counts or durations on those stamps
(:class:`~rldwa.config.TrackingConfig`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from rldwa.config import CameraConfig, TrackingConfig
from rldwa.perception import _kernels
from rldwa.perception.appearance import bhattacharyya
from rldwa.perception.keypoints import (
    MIN_SCORE,
    Keypoints,
    bbox_from_keypoints,
    centre_point,
    torso_point,
)
from rldwa.perception.localize import DepthLookup, depth_at, image_lookup, pixel_to_map
from rldwa.perception.sort import SortTracker
from rldwa.types import PersonMeasurement

#: Default distance from the chest surface seen at C to the body axis, m (half a chest depth).
SURFACE_OFFSET = 0.11
#: For this long after the first detection (s), no track farther than ``START_HALF_ANGLE``
#: (rad) from the image centre may take the first lock (the robot starts facing the person).
#: random-42, omni-rl: the target was missed in the first frame and a walker 18 deg to the side
#: kept the lock (7 target switches in the run); moving such a lock once a centred track
#: appeared still published the walker's position for a frame (``real`` random-42: one switch
#: at 0.2 s, the estimate on a walker 4.5 m away).
START_WAIT = 1.0
START_HALF_ANGLE = math.radians(12.0)
#: The predicted position of a lost target moves on with its velocity for at most this long, s.
PREDICT_FOR = 1.0


class TrackedDetection(NamedTuple):
    """A reported SORT track of the last frame and the keypoints entry that updated it."""

    track_id: int
    index: int


class PersonLocalizer:
    """Localise the followed person in the map frame from per-frame keypoints and depth.

    Parameters
    ----------
    camera : CameraConfig
        Intrinsics, image size, depth range and mount height.
    min_score : float
        Joint detection threshold.
    max_age, min_hits, iou_threshold
        :class:`~rldwa.perception.sort.SortTracker` parameters (the SORT defaults).
    depth_window : int
        Half-size of the depth window around C, px.
    surface_offset : float
        Body-surface to body-axis distance added along the viewing ray, m.
    reacquire_gate : float
        Base radius around the last locked position in which a new track can take the lock, m.
    max_person_speed : float
        Growth rate of that radius while the person is unseen, m/s; also caps the velocity used
        to predict the target.
    appearance_gate : float
        Largest appearance distance of a track that may take the lock.
    appearance_rate : float
        Weight of each new signature in the target's running signature, (0, 1].
    appearance_distance : callable
        Distance between two signatures (Bhattacharyya by default), [0, 1].
    tracking : TrackingConfig, optional
        SORT settings; overrides ``max_age``, ``min_hits`` and ``iou_threshold`` and, with
        ``tracking.max_age_s > 0``, makes track age and confirmation durations.
    output_frame : {"map", "base"}
        Frame of the emitted measurements (see the module docstring).
    report_others : bool
        Locate the reported tracks other than the target every frame (``others``); off, no
        depth is read for them.
    start_wait : float
        For this long after the first detection (s), only a track within ``START_HALF_ANGLE`` of
        the image centre may take the first lock (module docstring; 0: the track nearest the
        centre takes it at once).

    Attributes
    ----------
    last_people : list of TrackedDetection
        The reported tracks of the last :meth:`update` (every person SORT reports, target or not).
    others : list of PersonMeasurement
        The other people located in the last frame (map frame, their track ids).
    rejected_switches : int
        Measurements of the locked track rejected by the gates since :meth:`reset`.
    """

    def __init__(
        self,
        camera: CameraConfig,
        *,
        min_score: float = MIN_SCORE,
        max_age: int = 1,
        min_hits: int = 3,
        iou_threshold: float = 0.3,
        depth_window: int = 2,
        surface_offset: float = SURFACE_OFFSET,
        reacquire_gate: float = 0.75,
        max_person_speed: float = 1.5,
        appearance_gate: float = 0.5,
        appearance_rate: float = 0.2,
        appearance_distance: Callable[[np.ndarray, np.ndarray], float] = bhattacharyya,
        tracking: TrackingConfig | None = None,
        output_frame: str = "map",
        report_others: bool = True,
        start_wait: float = START_WAIT,
    ) -> None:
        if not (math.isfinite(start_wait) and start_wait >= 0):
            raise ValueError(f"start_wait must be >= 0 s, got {start_wait!r}")
        self.start_wait = float(start_wait)
        self.camera = camera
        self.min_score = float(min_score)
        self.depth_window = int(depth_window)
        self.surface_offset = float(surface_offset)
        self.reacquire_gate = float(reacquire_gate)
        self.max_person_speed = float(max_person_speed)
        self.appearance_gate = float(appearance_gate)
        self.appearance_rate = float(appearance_rate)
        self.appearance_distance = appearance_distance
        if output_frame not in ("map", "base"):
            raise ValueError(f"output_frame must be 'map' or 'base', got {output_frame!r}")
        self.output_frame = output_frame
        self.report_others = bool(report_others)
        if tracking is not None:
            timed = tracking.max_age_s > 0
            self.tracker = SortTracker(
                tracking.max_age, tracking.min_hits, tracking.iou_threshold,
                max_age_s=tracking.max_age_s if timed else None, confirm_s=tracking.confirm_s,
                keep_confirmed=tracking.keep_confirmed)
        else:
            self.tracker = SortTracker(max_age, min_hits, iou_threshold)
        self.reset()

    def reset(self) -> None:
        """Forget the tracks, the lock and the last position."""
        self.tracker.reset()
        self._psi: float | None = None  # unwrapped robot heading, rad
        self._locked: int | None = None
        self._last_xy: np.ndarray | None = None
        self._last_stamp = -math.inf
        self._new_from = 0
        self._first_frame: float | None = None  # stamp of the first frame with a detection
        self._velocity = np.zeros(2)  # smoothed target velocity, m/s
        self._signature: np.ndarray | None = None
        self._look: np.ndarray | None = None  # the emitted frame's signature
        self.last_people: list[TrackedDetection] = []
        self.others: list[PersonMeasurement] = []
        self.rejected_switches = 0

    @property
    def locked_id(self) -> int | None:
        """Track id of the followed person, or ``None`` before the first lock / after a loss."""
        return self._locked

    def locate(
        self,
        kp: Keypoints,
        depth: np.ndarray | DepthLookup,
        robot_pose: tuple[float, float, float],
        close: bool = False,
        torso: bool = False,
    ) -> np.ndarray | None:
        """One person's body-axis position in the map frame from its C and the depth
        (``close``: C may fall back on the elbows, for the followed person's own track;
        ``torso``: on the mean of the detected torso joints,
        :func:`~rldwa.perception.keypoints.torso_point`, for someone else seen from one side).

        Returns
        -------
        numpy.ndarray or None
            (2,) ``(x, y)`` m; ``None`` without C or without a valid depth inside the camera range.
        """
        c = centre_point(kp, self.min_score, close)
        if c is None and torso:
            c = torso_point(kp, self.min_score)
        if c is None:
            return None
        cam = self.camera
        d = depth_at(depth, float(c[0]), float(c[1]), cam, self.depth_window)
        if not (cam.range_min <= d <= cam.range_max):  # also False for NaN
            return None
        q = pixel_to_map(c[0], c[1], d, cam, robot_pose)
        px, py = q[0, 0], q[0, 1]
        # in scalars, NumPy's order: p + (offset * ray) / n
        rx, ry = px - float(robot_pose[0]), py - float(robot_pose[1])
        n = math.hypot(rx, ry)
        if n > 0:
            s = self.surface_offset
            return np.array([px + s * rx / n, py + s * ry / n])
        return np.array([px, py])

    def detection_rows(self, keypoints: Sequence[Keypoints]) -> tuple[np.ndarray, list[int]]:
        """SORT's input ``[x1, y1, x2, y2, score]`` (N, 5) px, before stabilisation: each
        person's joint box clipped to the image and its mean score over the joints at least
        ``min_score``, and the index of the keypoints entry of each row (people without a box
        are left out). Compiled per person (:func:`rldwa.perception._kernels.detection_row`;
        :meth:`detection_rows_reference`)."""
        owners: list[int] = []
        rows: list[tuple[float, ...]] = []
        w, h = float(self.camera.width), float(self.camera.height)
        for i, kp in enumerate(keypoints):
            xy = np.asarray(kp.xy, dtype=float)
            sc = np.asarray(kp.score, dtype=float)
            if not (xy.ndim == 2 and xy.shape[1] == 2 and sc.shape == (len(xy),)):
                one = self._detection_row_reference(kp)
                if one is not None:
                    rows.append(one)
                    owners.append(i)
                continue
            found, x1, y1, x2, y2, score = _kernels.detection_row(
                xy, sc, self.min_score, 0.1, 2.0, w, h)  # bbox_from_keypoints's defaults
            if found:
                rows.append((x1, y1, x2, y2, score))
                owners.append(i)
        return np.array(rows, dtype=float).reshape(-1, 5), owners

    def detection_rows_reference(self, keypoints: Sequence[Keypoints]
                                 ) -> tuple[np.ndarray, list[int]]:
        """The NumPy :meth:`detection_rows`."""
        owners: list[int] = []
        rows: list[tuple[float, ...]] = []
        for i, kp in enumerate(keypoints):
            one = self._detection_row_reference(kp)
            if one is not None:
                rows.append(one)
                owners.append(i)
        return np.array(rows, dtype=float).reshape(-1, 5), owners

    def _detection_row_reference(self, kp: Keypoints) -> tuple[float, ...] | None:
        box = bbox_from_keypoints(kp, self.min_score)
        if box is None:
            return None
        sc = np.asarray(kp.score, dtype=float)
        w, h = self.camera.width, self.camera.height
        x1, y1, x2, y2 = min(max(box[0], 0.0), w), min(max(box[1], 0.0), h), \
            min(max(box[2], 0.0), w), min(max(box[3], 0.0), h)
        return x1, y1, x2, y2, float(sc[sc >= self.min_score].mean())

    def _stabilise(self, x: np.ndarray, psi: float) -> np.ndarray:
        """Map image columns ``x`` (px) to yaw-stabilised columns ``-fx (psi + beta)``."""
        cam = self.camera
        return -cam.fx * (psi + np.arctan((cam.cx - x) / cam.fx))

    def update(
        self,
        keypoints: Sequence[Keypoints],
        depth: np.ndarray | DepthLookup | None,
        robot_pose: tuple[float, float, float],
        stamp: float,
        appearance: Sequence[np.ndarray | None] | None = None,
    ) -> PersonMeasurement | None:
        """Process one frame (see the module docstring).

        Parameters
        ----------
        keypoints : sequence of Keypoints
            One entry per person the pose estimator found (may be empty).
        depth : numpy.ndarray or DepthLookup or None
            Depth image (H, W) in m (0 or NaN invalid) aligned with the keypoints' image, or a
            callable ``lookup(cols, rows) -> depths``; ``None`` only when there are no keypoints.
        robot_pose : tuple of float
            Robot pose ``(x, y, theta)`` in the map frame at the frame's time, m and rad.
        stamp : float
            Frame time, s.
        appearance : sequence of (numpy.ndarray or None), optional
            One signature per ``keypoints`` entry (``None`` where unknown).

        Returns
        -------
        PersonMeasurement or None
            The followed person's map position with its track id, or ``None``.
        """
        dets, owners = self.detection_rows(keypoints)
        theta = float(robot_pose[2])
        if math.isfinite(theta):
            # unwrap the heading so the stabilised columns never jump by 2 pi fx
            psi = theta if self._psi is None else (
                self._psi + math.remainder(theta - self._psi, 2.0 * math.pi))
            self._psi = psi
            if len(dets):  # both columns in one call (elementwise: as two)
                dets[:, 0:3:2] = self._stabilise(dets[:, 0:3:2], psi)
            centre_col = -self.camera.fx * psi  # where the image centre column lies now
        else:
            centre_col = self.camera.cx
        tracks = self.tracker.update(dets, stamp)
        det_rows = self.tracker.last_detections
        ids = tracks[:, 4].astype(int)
        self.last_people = [TrackedDetection(int(i), owners[det_rows[j]])
                            for j, i in enumerate(ids)]
        self._look = None

        def look(j: int) -> np.ndarray | None:
            if appearance is None:
                return None
            return appearance[owners[det_rows[j]]]
        if len(ids) and depth is not None and isinstance(depth, np.ndarray):
            depth = image_lookup(depth)

        located: dict[tuple[int, bool, bool], np.ndarray | None] = {}

        def measure(j: int, close: bool = False, torso: bool = False) -> np.ndarray | None:
            if depth is None:  # once per track and frame (depth draws)
                return None
            kp = keypoints[owners[det_rows[j]]]
            if (close or torso) and centre_point(kp, self.min_score) is not None:
                close = torso = False  # the paper's C is there: the fallbacks read the same
            if (j, close, torso) not in located:
                located[j, close, torso] = self.locate(kp, depth, robot_pose, close, torso)
            return located[j, close, torso]

        if self._last_xy is None and len(dets) and self._first_frame is None:
            self._first_frame = float(stamp)  # before the first lock: when someone was first seen
        out = self._select(ids, tracks, centre_col, measure, look, stamp, robot_pose)
        self.others = []
        if self.report_others:
            for j in range(len(ids)):
                if int(ids[j]) != self._locked and (p := measure(j, torso=True)) is not None:
                    self.others.append(PersonMeasurement(float(p[0]), float(p[1]), float(stamp),
                                                         int(ids[j])))
        return out

    def _cost(self, p: np.ndarray, sig: np.ndarray | None, stamp: float) -> float:
        """Gated cost of a candidate at ``p`` (m) with signature ``sig``: inf outside a gate."""
        if self._last_xy is None:
            return 0.0
        elapsed = max(stamp - self._last_stamp, 0.0)
        gate = self.reacquire_gate + self.max_person_speed * elapsed
        ahead = min(elapsed, PREDICT_FOR)
        # |p - (last + velocity ahead)| in scalars, NumPy's operations
        dx = p[0] - (self._last_xy[0] + self._velocity[0] * ahead)
        dy = p[1] - (self._last_xy[1] + self._velocity[1] * ahead)
        cost = float(np.hypot(dx, dy)) / gate
        if cost > 1.0:
            return math.inf
        if sig is not None and self._signature is not None:
            app = float(self.appearance_distance(sig, self._signature))
            if app > self.appearance_gate:
                return math.inf
            cost += app / self.appearance_gate
        return cost

    def _select(
        self,
        ids: np.ndarray,
        tracks: np.ndarray,
        centre_col: float,
        measure: Callable[[int], np.ndarray | None],
        look: Callable[[int], np.ndarray | None],
        stamp: float,
        robot_pose: tuple[float, float, float],
    ) -> PersonMeasurement | None:
        """The lock and the followed person's measurement (module docstring, step 3)."""
        if self._locked is not None:
            hit = np.flatnonzero(ids == self._locked)
            if len(hit):
                j = int(hit[0])
                p = measure(j, close=True)
                if p is None or math.isfinite(self._cost(p, look(j), stamp)):
                    self._look = look(j)
                    return self._emit(p, self._locked, stamp, robot_pose)
                self.rejected_switches += 1  # SORT gave the track to someone else
                self._locked = None
            elif np.any(self.tracker.track_ids == self._locked):
                # coasting: SORT may still re-associate it, unless a new track is the person
                return self._take_over(ids, measure, look, stamp, robot_pose)
            else:
                self._locked = None
        if len(ids) == 0:
            return None
        if self._last_xy is None:
            off = np.abs(0.5 * (tracks[:, 0] + tracks[:, 2]) - centre_col)
            waiting = (self._first_frame is not None
                       and float(stamp) - self._first_frame < self.start_wait)
            near = self.camera.fx * math.tan(START_HALF_ANGLE)
            for j in np.argsort(off):
                if waiting and off[j] > near:
                    break  # no one near the centre yet: wait for the person in front
                p = measure(int(j))
                if p is not None:
                    self._locked = int(ids[j])
                    self._look = look(int(j))
                    return self._emit(p, self._locked, stamp, robot_pose)
            return None
        best, best_cost, best_p = -1, math.inf, None
        for j in range(len(ids)):
            p = measure(j)
            if p is None:
                continue
            cost = self._cost(p, look(j), stamp)
            if cost < best_cost:
                best, best_cost, best_p = j, cost, p
        if best < 0:
            return None
        self._locked = int(ids[best])
        self._look = look(best)
        return self._emit(best_p, self._locked, stamp, robot_pose)

    def _take_over(
        self,
        ids: np.ndarray,
        measure: Callable[[int], np.ndarray | None],
        look: Callable[[int], np.ndarray | None],
        stamp: float,
        robot_pose: tuple[float, float, float],
    ) -> PersonMeasurement | None:
        """While the locked track coasts: the only track born since its last hit that passes
        the gates of :meth:`_cost` takes the lock (else None: wait for the coasting track).

        SORT's constant-velocity box prediction misses a person who turns back at close range
        (the box grows and moves the other way): the detection starts a new track and the lock
        waited for the coasting one until ``max_age`` ended it (``real`` random-147: 0.5 s with
        the person in view 0.9 m away; the estimate ran on the old way meanwhile, the robot
        turned after it and lost them). Only tracks born after the locked one was last hit
        qualify (a walker tracked all along is someone else), and only when one does. As for the
        locked track, C may fall back on the elbows (``close``): a person walking at the robot
        loses shoulders and hips out of the image, their box shrinks to the elbows' and SORT
        starts a new track for it.
        """
        found = [(j, p) for j in range(len(ids)) if int(ids[j]) >= self._new_from
                 and (p := measure(j, close=True)) is not None
                 and math.isfinite(self._cost(p, look(j), stamp))]
        if len(found) != 1:
            return None
        j, p = found[0]
        self._locked = int(ids[j])
        self._look = look(j)
        return self._emit(p, self._locked, stamp, robot_pose)

    def _emit(self, p: np.ndarray | None, track_id: int, stamp: float,
              robot_pose: tuple[float, float, float]) -> PersonMeasurement | None:
        if p is None:
            return None
        dt = float(stamp) - self._last_stamp
        if self._last_xy is not None and 0.0 < dt <= 1.0:
            # 0.7 v + 0.3 (p - last) / dt in scalars, NumPy's operations and order
            last, vel = self._last_xy, self._velocity
            vx = 0.7 * vel[0] + 0.3 * (p[0] - last[0]) / dt
            vy = 0.7 * vel[1] + 0.3 * (p[1] - last[1]) / dt
            speed = float(np.hypot(vx, vy))
            if not speed <= self.max_person_speed:  # (NaN scales, as before)
                k = self.max_person_speed / speed
                vx, vy = vx * k, vy * k
            self._velocity = np.array([vx, vy], dtype=float)
        elif self._last_xy is None or dt > 1.0:
            self._velocity = np.zeros(2)
        if self._look is not None:
            sig = np.asarray(self._look, dtype=float)
            self._signature = sig if self._signature is None else \
                (1.0 - self.appearance_rate) * self._signature + self.appearance_rate * sig
        self._last_xy = p
        self._last_stamp = float(stamp)
        self._new_from = self.tracker.next_id  # tracks born after this hit have ids from here
        if self.output_frame == "base":
            dx, dy = float(p[0]) - robot_pose[0], float(p[1]) - robot_pose[1]
            c, s = math.cos(robot_pose[2]), math.sin(robot_pose[2])
            return PersonMeasurement(c * dx + s * dy, -s * dx + c * dy, float(stamp),
                                     int(track_id), "base")
        return PersonMeasurement(float(p[0]), float(p[1]), float(stamp), int(track_id))


__all__ = ["PREDICT_FOR", "START_HALF_ANGLE", "START_WAIT", "SURFACE_OFFSET", "PersonLocalizer",
           "TrackedDetection"]
