"""Sensing groups: the 2D LiDAR, the RGB-D camera, the perception timing and the SORT tracker."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from rldwa.dataclass_io import _fraction, _nonnegative, _one_of, _positive
from rldwa.errors import ConfigError

__all__ = ["CameraConfig", "LidarConfig", "PerceptionConfig", "TrackingConfig"]


@dataclass(frozen=True)
class LidarConfig:
    """2D LiDAR (RPLiDAR A1), mounted at the robot centre.

    Attributes
    ----------
    beams : int
        Number of beams over ``fov``.
    fov : float
        Angular span, rad (2 pi: a full turn, first beam at -pi).
    range_min, range_max : float
        Valid range, m.
    noise_std : float
        Standard deviation of the additive Gaussian range noise, m.
    noise_frac : float
        Further Gaussian range noise proportional to the range: sigma = ``noise_frac * r``
        (0: none).
    rate_hz : float
        Scan rate, Hz; a scan completes at the first control step at or after each scan time
        and is held until the next (0: a scan every control step, the ``ideal`` profile).
    """

    beams: int = 360
    fov: float = 2.0 * math.pi
    range_min: float = 0.15
    range_max: float = 12.0
    noise_std: float = 0.01
    noise_frac: float = 0.0
    rate_hz: float = 0.0

    def __post_init__(self) -> None:
        _positive(self, "beams", "fov", "range_max")
        _nonnegative(self, "range_min", "noise_std", "noise_frac", "rate_hz")
        if self.range_min >= self.range_max:
            raise ConfigError("lidar.range_min must be below lidar.range_max")


@dataclass(frozen=True)
class CameraConfig:
    """RGB-D camera (RealSense D435i colour stream at 640x480), facing the robot's +x.

    Attributes
    ----------
    width, height : int
        Image size, px.
    fx, fy, cx, cy : float
        Pinhole intrinsics, px.
    range_min, range_max : float
        Depth range in which the person counts as seen, m.
    mount_height : float
        Height of the optical centre above the floor, m.
    mount_x, mount_y : float
        Optical centre in the robot frame (x forward, y left), m; 0 = the robot centre.
    mount_yaw, mount_pitch : float
        Camera heading relative to the robot's +x (left positive) and tilt (down positive), rad.
        The simulator renders the default mount (all 0); real frames may set them.
    depth_noise : float
        Depth noise coefficient k: sigma_depth = k * d^2, m^-1.
    pixel_noise : float
        Standard deviation of synthetic keypoint pixel noise, px.
    keypoint_dropout : float
        Probability that a synthetic keypoint is missing, [0, 1].
    depth_frame_corr : float
        Share of the depth noise variance common to every pixel of one frame, [0, 1] (the D435's
        error is largely a per-frame offset of the stereo match; 0: independent pixels).
    depth_hole_prob : float
        Probability that a depth pixel reads 0 (no stereo match), [0, 1].
    min_pose_score : float
        The simulated pose estimator also reports a person whose centre is hidden (half of them
        behind a door frame) when the mean of their 17 joint scores (a hidden joint scores 0)
        reaches this, [0, 1]; 1 reports only people whose centre is seen. 0.2 is an
        assumption: the multi-person PoseNet demos filter poses at ``minPoseConfidence``
        0.1-0.2, the pose score being that mean; with the simulator's joint score 0.9 it takes
        4 seen joints.
    """

    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    cx: float = 320.0
    cy: float = 240.0
    range_min: float = 0.3
    range_max: float = 8.0
    mount_height: float = 1.2
    mount_x: float = 0.0
    mount_y: float = 0.0
    mount_yaw: float = 0.0
    mount_pitch: float = 0.0
    depth_noise: float = 0.002
    pixel_noise: float = 2.0
    keypoint_dropout: float = 0.05
    depth_frame_corr: float = 0.0
    depth_hole_prob: float = 0.0
    min_pose_score: float = 0.2

    def __post_init__(self) -> None:
        _positive(self, "width", "height", "fx", "fy", "range_max")
        _nonnegative(self, "range_min", "depth_noise", "pixel_noise", "keypoint_dropout")
        if not 0.0 <= self.keypoint_dropout <= 1.0:
            raise ConfigError("camera.keypoint_dropout must lie in [0, 1]")
        _fraction(self, "depth_frame_corr", "depth_hole_prob", "min_pose_score", closed=True)

    @property
    def hfov(self) -> float:
        """Horizontal field of view, rad: ``2 atan(width / (2 fx))`` (about 55 deg)."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))


@dataclass(frozen=True)
class PerceptionConfig:
    """Timing and failures of the person detections (camera + pose estimator) in simulation.

    Attributes
    ----------
    rate_hz : float
        Frame rate of the camera + pose estimator, Hz; frames are captured at ``k / rate_hz``
        (between control steps too) (0: one frame at every control step, the ``ideal`` profile).
    latency_s : float
        Capture-to-use latency: a frame's detection reaches the follower this long after its
        capture stamp, s.
    sync : {"capture", "latest"}
        How the follower places a detection given in the robot frame: with its odometry pose at
        the detection's capture stamp (a ``tf2`` lookup at the message stamp) or with the latest
        pose (``tf2`` "latest", wrong by whatever the robot moved during the latency).
    miss_prob : float
        Long-run fraction of frames in which the pose estimator finds nobody, [0, 1).
    miss_burst_s : float
        Mean length of a burst of missed frames, s: misses follow a two-state Markov chain whose
        "miss" state lasts ``miss_burst_s`` on average.
    false_prob : float
        Probability per frame that the detection handed on is a false one (a point at a random
        place inside the camera's view), [0, 1).
    """

    rate_hz: float = 0.0
    latency_s: float = 0.0
    sync: Literal["capture", "latest"] = "capture"
    miss_prob: float = 0.0
    miss_burst_s: float = 0.2
    false_prob: float = 0.0

    def __post_init__(self) -> None:
        _nonnegative(self, "rate_hz", "latency_s")
        _positive(self, "miss_burst_s")
        _fraction(self, "miss_prob", "false_prob")
        _one_of(self, "sync", ("capture", "latest"))


@dataclass(frozen=True)
class TrackingConfig:
    """SORT track management of the perception pipeline.

    Attributes
    ----------
    max_age, min_hits : int
        The SORT reference's frame counts: a track unmatched for more than ``max_age`` frames is
        deleted; it is reported after ``min_hits`` consecutive matches. Used when
        ``max_age_s`` is 0.
    iou_threshold : float
        Minimum IoU of a detection-track match.
    max_age_s : float
        When positive, track age is a duration: a track unmatched for longer than this is
        deleted, s (frame-rate independent).
    confirm_s : float
        With ``max_age_s``: a track is reported once it has been matched over at least this
        long, s.
    keep_confirmed : bool
        With ``max_age_s``: a confirmed track stays confirmed while it lives (DeepSORT's track
        states), instead of needing ``confirm_s`` again after every missed frame (the SORT
        reference's hit streak).
    """

    max_age: int = 1
    min_hits: int = 3
    iou_threshold: float = 0.3
    max_age_s: float = 0.0
    confirm_s: float = 0.1
    keep_confirmed: bool = False

    def __post_init__(self) -> None:
        _nonnegative(self, "max_age", "min_hits", "max_age_s", "confirm_s")
        _fraction(self, "iou_threshold", closed=True)
