"""COCO-17 body keypoints, the person box they span and the paper's centre point C.

PoseNet (the paper), MoveNet and most pose estimators report the 17 COCO joints, in this order:
nose, left/right eye, left/right ear, left/right shoulder (5, 6), left/right elbow, left/right
wrist, left/right hip (11, 12), left/right knee, left/right ankle. A joint counts as detected when
its score is at least ``min_score``.

- Box (the paper: "key points ... translated into a bounding box"): the extent of the detected
  joints, grown by ``margin`` of its width and height on every side (joints sit inside the body
  outline: the head top is above the eyes, the feet below the ankles), at least ``min_margin`` px.
- Centre C (the paper: "the average of shoulders or hip joints"): the mean of the two shoulders if
  both are detected, else the mean of the two hips, else none. Beyond the paper, for a followed
  person close to the camera: else the mean of the two elbows (:data:`CLOSE_PAIR`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from rldwa.perception import _kernels

NOSE = 0
LEFT_EYE, RIGHT_EYE = 1, 2
LEFT_EAR, RIGHT_EAR = 3, 4
LEFT_SHOULDER, RIGHT_SHOULDER = 5, 6
LEFT_ELBOW, RIGHT_ELBOW = 7, 8
LEFT_WRIST, RIGHT_WRIST = 9, 10
LEFT_HIP, RIGHT_HIP = 11, 12
LEFT_KNEE, RIGHT_KNEE = 13, 14
LEFT_ANKLE, RIGHT_ANKLE = 15, 16
#: Number of COCO keypoints.
NUM_KEYPOINTS = 17
#: COCO-17 joint names, in index order.
KEYPOINT_NAMES: tuple[str, ...] = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear",
    "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
)
#: Default detection threshold on a joint score.
MIN_SCORE = 0.3


class Keypoints(NamedTuple):
    """One person's 17 COCO keypoints in an image.

    Attributes
    ----------
    xy : numpy.ndarray
        (17, 2) pixel coordinates ``(u, v)`` (u right, v down), px; undefined (e.g. NaN) for
        joints that were not detected.
    score : numpy.ndarray
        (17,) confidence in [0, 1]; 0 for a joint that was not detected.
    """

    xy: np.ndarray
    score: np.ndarray

    def detected(self, min_score: float = MIN_SCORE) -> np.ndarray:
        """(17,) bool: joints with ``score >= min_score`` and finite pixel coordinates."""
        return (np.asarray(self.score) >= min_score) & np.isfinite(self.xy).all(axis=1)


def bbox_from_keypoints(
    kp: Keypoints,
    min_score: float = MIN_SCORE,
    margin: float = 0.1,
    min_margin: float = 2.0,
) -> tuple[float, float, float, float] | None:
    """The person box spanned by the detected joints.

    Parameters
    ----------
    kp : Keypoints
        The person's keypoints.
    min_score : float
        Joint detection threshold.
    margin : float
        Growth on every side as a fraction of the joints' extent (width for x, height for y).
    min_margin : float
        Minimum growth on every side, px (keeps the box of a single column of joints non-empty).

    Returns
    -------
    tuple of float or None
        ``(x1, y1, x2, y2)`` px, or ``None`` with fewer than two detected joints.
    """
    xy = np.asarray(kp.xy, dtype=float)
    score = np.asarray(kp.score, dtype=float)
    if xy.ndim == 2 and xy.shape[1] == 2 and score.shape == (len(xy),):  # compiled, identical
        found, x1, y1, x2, y2 = _kernels.keypoint_box(xy, score, float(min_score),
                                                      float(margin), float(min_margin))
        return (float(x1), float(y1), float(x2), float(y2)) if found else None
    return bbox_reference(kp, min_score, margin, min_margin)


def bbox_reference(
    kp: Keypoints,
    min_score: float = MIN_SCORE,
    margin: float = 0.1,
    min_margin: float = 2.0,
) -> tuple[float, float, float, float] | None:
    """The NumPy :func:`bbox_from_keypoints`."""
    ok = kp.detected(min_score)
    if ok.sum() < 2:
        return None
    xy = np.asarray(kp.xy, dtype=float)[ok]
    lo = xy.min(axis=0)
    hi = xy.max(axis=0)
    grow = np.maximum(margin * (hi - lo), min_margin)
    x1, y1 = lo - grow
    x2, y2 = hi + grow
    return float(x1), float(y1), float(x2), float(y2)


#: The joint pairs whose mean is the paper's C, in order: the shoulders, else the hips.
CENTRE_PAIRS = ((LEFT_SHOULDER, RIGHT_SHOULDER), (LEFT_HIP, RIGHT_HIP))
#: The pair C falls back on for a person already followed at close range (``close=True``): the
#: elbows. A person close to the camera leaves its image above and below first. With the
#: camera 1.2 m up and the D435 colour sensor's 42 degree vertical field of view (``fy`` 615
#: px, 480 rows), the shoulders (1.45 m) and hips (0.95 m) are out of the image closer than
#: 0.64 m of optical depth, and one of each pair earlier when the person is turned or off the
#: optical axis; the elbows (1.13 m) stay in it down to the depth camera's ``range_min``. The
#: pixel between the elbows of hanging arms lies on the torso, so its depth is the torso's.
#: Measured (``real`` h4-door-and-back seed 4, omni-rl): the person turning 0.75 m in front of
#: the robot kept one shoulder, one hip and both elbows in view, C was lost for 0.7 s, the
#: estimate ran on along the old direction and the robot stepped into the new one (7 contact
#: steps); with the elbows, 0 (closest 0.78 m). The fallback is for the followed person's own
#: track only (:class:`~rldwa.perception.pipeline.PersonLocalizer`): used for every track, it
#: also located walkers passing close in front of the robot, and on 500 random apartments the
#: target switches went from 5 to 11.
CLOSE_PAIR = (LEFT_ELBOW, RIGHT_ELBOW)
_WITH_CLOSE = (*CENTRE_PAIRS, CLOSE_PAIR)


def centre_point(kp: Keypoints, min_score: float = MIN_SCORE,
                 close: bool = False) -> np.ndarray | None:
    """The paper's centre point C, px.

    Parameters
    ----------
    kp : Keypoints
        The person's keypoints.
    min_score : float
        Joint detection threshold.
    close : bool
        Also fall back on the elbows (:data:`CLOSE_PAIR`: a followed person close to the camera).

    Returns
    -------
    numpy.ndarray or None
        (2,) ``(u, v)``: mean of the shoulders if both are detected, else mean of the hips if
        both are detected (the paper's C), else, with ``close``, mean of the elbows if both are
        detected, else ``None``.
    """
    xy = np.asarray(kp.xy, dtype=float)
    score = np.asarray(kp.score)
    if not (xy.ndim == 2 and xy.shape == (NUM_KEYPOINTS, 2) and score.shape == (NUM_KEYPOINTS,)):
        return centre_point_reference(kp, min_score, close)
    for a, b in _WITH_CLOSE if close else CENTRE_PAIRS:  # kp.detected for these, in scalars
        if (score[a] >= min_score and math.isfinite(xy[a, 0]) and math.isfinite(xy[a, 1])
                and score[b] >= min_score and math.isfinite(xy[b, 0])
                and math.isfinite(xy[b, 1])):
            return 0.5 * (xy[a] + xy[b])
    return None


def centre_point_reference(kp: Keypoints, min_score: float = MIN_SCORE,
                           close: bool = False) -> np.ndarray | None:
    """The NumPy :func:`centre_point` (every joint's :meth:`Keypoints.detected`)."""
    ok = kp.detected(min_score)
    xy = np.asarray(kp.xy, dtype=float)
    for a, b in _WITH_CLOSE if close else CENTRE_PAIRS:
        if ok[a] and ok[b]:
            return 0.5 * (xy[a] + xy[b])
    return None


#: The torso joints. Someone else seen from one side only (half of them behind a door frame)
#: has no pair for C; the mean of their detected torso joints still places them, on the body
#: surface within half a shoulder width of C, for the follower's personal space and its
#: identity rules (:attr:`~rldwa.perception.pipeline.PersonLocalizer.others`), never for the
#: followed person, whose position must be C.
TORSO = (LEFT_SHOULDER, RIGHT_SHOULDER, LEFT_HIP, RIGHT_HIP)


def torso_point(kp: Keypoints, min_score: float = MIN_SCORE) -> np.ndarray | None:
    """(2,) ``(u, v)`` px: the mean of the detected :data:`TORSO` joints, or ``None``."""
    ok = kp.detected(min_score)
    idx = [j for j in TORSO if ok[j]]
    if not idx:
        return None
    return np.asarray(kp.xy, dtype=float)[idx].mean(axis=0)


__all__ = [
    "CENTRE_PAIRS", "CLOSE_PAIR", "KEYPOINT_NAMES", "LEFT_ANKLE", "LEFT_EAR", "LEFT_ELBOW",
    "LEFT_EYE", "LEFT_HIP",
    "LEFT_KNEE", "LEFT_SHOULDER", "LEFT_WRIST", "MIN_SCORE", "NOSE", "NUM_KEYPOINTS",
    "RIGHT_ANKLE", "RIGHT_EAR", "RIGHT_ELBOW", "RIGHT_EYE", "RIGHT_HIP", "RIGHT_KNEE",
    "RIGHT_SHOULDER", "RIGHT_WRIST", "TORSO", "Keypoints", "bbox_from_keypoints",
    "bbox_reference", "centre_point", "centre_point_reference", "torso_point",
]
