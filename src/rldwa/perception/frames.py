"""Perception on real camera frames: RGB (+ aligned depth) -> every person, and the target.

:class:`FramePerception` chains a :class:`~rldwa.perception.pose.PoseEstimator` (every person in
the frame), the torso colour signature of each (:mod:`rldwa.perception.appearance`) and
:class:`~rldwa.perception.pipeline.PersonLocalizer` (box -> SORT -> gating on the target's
predicted position + appearance -> C -> depth -> map). It reports one
:class:`PersonObservation` per detected person (tracked or not) and the target's
:class:`~rldwa.types.PersonMeasurement`; ``rldwa track``, the ROS 2 camera path and the
benchmark use it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rldwa.config import CameraConfig
from rldwa.perception.appearance import colour_histogram
from rldwa.perception.keypoints import Keypoints, bbox_from_keypoints, centre_point
from rldwa.perception.localize import depth_at, image_lookup
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.perception.pose import PoseError, PoseEstimator, check_frame
from rldwa.types import PersonMeasurement

NAN = float("nan")


class PersonObservation(NamedTuple):
    """One detected person in one frame.

    Attributes
    ----------
    track_id : int
        SORT track id, -1 while the track is not confirmed (reported).
    x1, y1, x2, y2 : float
        Person box from the keypoints, clipped to the image, px.
    cx, cy : float
        Centre point C, px (NaN without shoulders or hips).
    depth_m : float
        Robust depth at C, m (NaN without depth, C, or a valid reading).
    x, y : float
        Body-axis position in the map frame (the robot frame for a robot pose of zero), m; NaN
        when ``depth_m`` is NaN or outside the camera range.
    is_target : bool
        Whether this is the followed person.
    """

    track_id: int
    x1: float
    y1: float
    x2: float
    y2: float
    cx: float
    cy: float
    depth_m: float
    x: float
    y: float
    is_target: bool


class FrameResult(NamedTuple):
    """A processed frame: every person, the target measurement and the raw keypoints."""

    people: tuple[PersonObservation, ...]
    target: PersonMeasurement | None
    keypoints: tuple[Keypoints, ...]


class FramePerception:
    """Pose estimator + appearance + :class:`PersonLocalizer` on real frames.

    Parameters
    ----------
    estimator : PoseEstimator
        Any backend (:func:`rldwa.perception.pose.make_estimator`).
    camera : CameraConfig
        Intrinsics, range and mount; :meth:`process` may replace it with the stream's.
    localizer : PersonLocalizer, optional
        Defaults to ``PersonLocalizer(camera)``.
    appearance : bool
        Pass each person's torso colour histogram to the localizer's target gating.
    """

    def __init__(
        self,
        estimator: PoseEstimator,
        camera: CameraConfig,
        localizer: PersonLocalizer | None = None,
        appearance: bool = True,
    ) -> None:
        self.estimator = estimator
        self.localizer = localizer or PersonLocalizer(camera)
        self.localizer.camera = camera
        self.appearance = bool(appearance)

    @property
    def camera(self) -> CameraConfig:
        """The camera model in use."""
        return self.localizer.camera

    def process(
        self,
        rgb: np.ndarray,
        depth: np.ndarray | None,
        stamp: float,
        robot_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        camera: CameraConfig | None = None,
    ) -> FrameResult:
        """One frame.

        Parameters
        ----------
        rgb : numpy.ndarray
            (H, W, 3) uint8 RGB.
        depth : numpy.ndarray or None
            (H, W) depth aligned with ``rgb``, m (0 or NaN: no reading); ``None``: no depth
            (boxes and tracks only, no positions).
        stamp : float
            Capture time, s.
        robot_pose : tuple of float
            Robot pose ``(x, y, theta)`` at capture in the map frame, m and rad.
        camera : CameraConfig, optional
            The stream's camera model for this frame (replaces the current one).

        Raises
        ------
        PoseError
            The frame or depth image has the wrong shape or type.
        """
        frame = check_frame(rgb)
        if camera is not None:
            self.localizer.camera = camera
        cam = self.localizer.camera
        h, w = frame.shape[:2]
        if (w, h) != (cam.width, cam.height):
            raise PoseError(f"frame is {w}x{h} px but the camera model is "
                            f"{cam.width}x{cam.height} (give the stream's camera or --camera)")
        if depth is not None:
            depth = np.asarray(depth)
            if depth.shape != (h, w):
                raise PoseError(f"depth image is {depth.shape[1]}x{depth.shape[0]} px, "
                                f"the colour frame {w}x{h}: depth must be aligned to colour")
        kps = tuple(self.estimator.estimate(frame))
        boxes = [bbox_from_keypoints(kp, self.localizer.min_score) for kp in kps]
        sigs = None
        if self.appearance:
            sigs = [None if b is None else colour_histogram(frame, b, kp)
                    for kp, b in zip(kps, boxes, strict=True)]
        lookup = image_lookup(depth) if depth is not None else None
        target = self.localizer.update(kps, lookup, robot_pose, stamp, appearance=sigs)
        track_of = {d.index: d.track_id for d in self.localizer.last_people}
        people = []
        for i, (kp, box) in enumerate(zip(kps, boxes, strict=True)):
            if box is None:
                continue
            x1, x2 = (min(max(v, 0.0), float(w)) for v in (box[0], box[2]))
            y1, y2 = (min(max(v, 0.0), float(h)) for v in (box[1], box[3]))
            c = centre_point(kp, self.localizer.min_score)
            cx, cy = (float(c[0]), float(c[1])) if c is not None else (NAN, NAN)
            d = NAN
            x = y = NAN
            if lookup is not None and c is not None:
                d = depth_at(lookup, cx, cy, cam, self.localizer.depth_window)
                p = self.localizer.locate(kp, lookup, robot_pose)
                if p is not None:
                    x, y = float(p[0]), float(p[1])
            tid = int(track_of.get(i, -1))
            is_target = target is not None and tid == target.track_id and math.isfinite(x)
            people.append(PersonObservation(tid, x1, y1, x2, y2, cx, cy, d, x, y, is_target))
        return FrameResult(tuple(people), target, kps)

    def close(self) -> None:
        """Close the pose backend."""
        self.estimator.close()


__all__ = ["FramePerception", "FrameResult", "PersonObservation"]
