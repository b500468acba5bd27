"""Parameters of the whole stack as frozen dataclasses, loaded and merged from YAML.

Every group has the defaults of DESIGN.md section 3 (the paper, the authors' PIC4rl-gym code, Nav2
and the sensors' data sheets). :func:`load_config` merges a YAML file (or a mapping) over the
defaults; an unknown key is an error naming it and the nearest valid key.

Example
-------
>>> cfg = merge_config(Config(), {"robot": {"max_vx": 0.4}})
>>> cfg.robot.max_vx
0.4
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from rldwa.dataclass_io import _fraction, _nonnegative, _positive, merge_dataclass, suggest
from rldwa.errors import ConfigError

__all__ = [
    "CameraConfig", "Config", "CostmapConfig", "DwaConfig", "FollowConfig", "LidarConfig",
    "NavigationConfig", "PerceptionConfig", "PersonConfig", "RobotConfig", "SimConfig",
    "TargetConfig", "TrackingConfig",
    "config_to_dict", "load_config", "merge_config", "merge_dataclass", "suggest",
]


@dataclass(frozen=True)
class RobotConfig:
    """The robot base (Marvin: four mecanum wheels).

    Attributes
    ----------
    radius : float
        Circular footprint radius, m.
    max_vx, max_vy : float
        Body-frame linear speed limits, m/s (``max_vy`` is ignored by a differential drive).
    max_omega : float
        Yaw rate limit, rad/s.
    acc_lin : float
        Linear acceleration limit per axis, m/s^2.
    acc_ang : float
        Yaw acceleration limit, rad/s^2.
    actuator_tau_s : float
        Time constant of the first-order lag between the commanded and the executed twist, s
        (0: executed at once, the ``ideal`` profile).
    slip_vy, slip_omega : float
        Mecanum slip: fraction of the commanded lateral speed and yaw rate lost at the floor,
        [0, 1) (0: no slip).
    odom_drift : float
        Odometry scale error: each run draws per-run factors ``1 + N(0, odom_drift^2)`` for the
        travelled distance and the turned angle that the odometry reports (0: exact odometry).
    """

    radius: float = 0.22
    max_vx: float = 0.6
    max_vy: float = 0.6
    max_omega: float = 1.5
    acc_lin: float = 1.5
    acc_ang: float = 3.0
    actuator_tau_s: float = 0.0
    slip_vy: float = 0.0
    slip_omega: float = 0.0
    odom_drift: float = 0.0

    def __post_init__(self) -> None:
        _positive(self, "radius", "max_vx", "max_vy", "max_omega", "acc_lin", "acc_ang")
        _nonnegative(self, "actuator_tau_s", "odom_drift")
        _fraction(self, "slip_vy", "slip_omega")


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

    def __post_init__(self) -> None:
        _positive(self, "width", "height", "fx", "fy", "range_max")
        _nonnegative(self, "range_min", "depth_noise", "pixel_noise", "keypoint_dropout")
        if not 0.0 <= self.keypoint_dropout <= 1.0:
            raise ConfigError("camera.keypoint_dropout must lie in [0, 1]")
        _fraction(self, "depth_frame_corr", "depth_hole_prob", closed=True)

    @property
    def hfov(self) -> float:
        """Horizontal field of view, rad: ``2 atan(width / (2 fx))`` (about 55 deg)."""
        return 2.0 * math.atan(self.width / (2.0 * self.fx))


@dataclass(frozen=True)
class PersonConfig:
    """The followed person.

    Attributes
    ----------
    radius : float
        Disc radius seen by the LiDAR and used for collisions, m.
    speed : float
        Default walking speed along the route, m/s (a scenario may override it).
    sway_amplitude : float
        Lateral sway of the body centre while walking, m (amplitude; 0: none).
    sway_freq_hz : float
        Frequency of that sway, Hz (once per stride).
    speed_jitter : float
        Relative standard deviation of the walking speed around the route's speed (a smooth
        random modulation, correlation time ~2 s; 0: constant speed).
    stop_rate_hz : float
        Rate of short unscripted stops while walking, 1/s (0: none).
    stop_s : float
        Mean length of such a stop (exponential), s.
    behaviour : {"scripted", "yielding"}
        How the person and the scenario's other walkers move (:mod:`rldwa.sim.pedestrians`):
        ``scripted`` walks the route and never yields (the worst case); ``yielding`` is the
        social force model (Helbing & Molnar 1995) steering around the robot, the others and
        the walls.
    """

    radius: float = 0.25
    speed: float = 0.5
    sway_amplitude: float = 0.0
    sway_freq_hz: float = 0.9
    speed_jitter: float = 0.0
    stop_rate_hz: float = 0.0
    stop_s: float = 1.0
    behaviour: Literal["scripted", "yielding"] = "scripted"

    def __post_init__(self) -> None:
        _positive(self, "radius", "speed", "sway_freq_hz", "stop_s")
        _nonnegative(self, "sway_amplitude", "stop_rate_hz")
        _fraction(self, "speed_jitter")
        if self.behaviour not in ("scripted", "yielding"):
            raise ConfigError(
                f"person.behaviour must be 'scripted' or 'yielding', got {self.behaviour!r}"
            )


@dataclass(frozen=True)
class CostmapConfig:
    """Inflation of the static map, as Nav2's inflation layer.

    Attributes
    ----------
    inflation_radius : float
        Distance from obstacles beyond which the cost is zero, m.
    cost_scaling_factor : float
        Exponential decay rate of the cost outside the inscribed radius, 1/m.
    """

    inflation_radius: float = 0.55
    cost_scaling_factor: float = 3.0

    def __post_init__(self) -> None:
        _positive(self, "inflation_radius", "cost_scaling_factor")


@dataclass(frozen=True)
class FollowConfig:
    """Person-following behaviour around the planner.

    Attributes
    ----------
    truncate_distance : float
        The path ends this far before the person (Nav2 TruncatePath), m.
    replan_rate : float
        Global replanning rate, Hz.
    detection_timeout : float
        After this long unseen the follower searches: it goes to the predicted position, then
        rotates, s.
    predict_horizon : float
        While unseen, the person estimate is extrapolated with its last velocity for this long,
        then held, s. 3 s carries the goal around the corner a person vanished behind (measured:
        the differential baseline keeps the person in view 70 % of s2-narrow instead of 32 %
        with 1 s).
    search_omega : float
        Yaw rate of the search rotation toward the last seen side, rad/s.
    stale_timeout : float
        Scan or odometry older than this stops the robot (watchdog), s.
    clock_skew : float
        Scan, odometry or person stamps more than this ahead of the current time stop the robot
        too (watchdog: data from the future is as unusable as stale data), s. 0.1 s is an
        assumption: two NTP/chrony-synchronised hosts on one LAN agree to a few ms; the simulator
        and a replay stamp nothing ahead of their clock.
    goal_tolerance : float
        The robot has arrived within ``truncate_distance + goal_tolerance`` of the person (with
        a clear line of sight), m (Nav2's goal checker ``xy_goal_tolerance`` around the truncated
        path's end).
    min_distance : float
        Personal space kept from the person, between body centres, m (0: off). 0.8 m lies in
        Hall's personal zone (0.45-1.2 m; Hall 1966, as surveyed for robot navigation by
        Rios-Martinez et al., Int. J. Social Robotics 7:137-153, 2015). When the person's
        predicted motion would bring them closer, the robot backs away or steps aside
        (:mod:`rldwa.planning.dwa.proximity`).
    """

    truncate_distance: float = 1.0
    replan_rate: float = 1.0
    detection_timeout: float = 2.0
    predict_horizon: float = 3.0
    search_omega: float = 0.8
    stale_timeout: float = 0.5
    clock_skew: float = 0.1
    goal_tolerance: float = 0.1
    min_distance: float = 0.8

    def __post_init__(self) -> None:
        _positive(self, "replan_rate", "detection_timeout", "stale_timeout")
        _nonnegative(self, "truncate_distance", "search_omega", "goal_tolerance",
                     "predict_horizon", "clock_skew", "min_distance")


@dataclass(frozen=True)
class DwaConfig:
    """Dynamic Window Approach local planner (Nav2 DWB defaults).

    Attributes
    ----------
    vx_samples, vy_samples, vtheta_samples : int
        Velocity samples per axis of the dynamic window.
    sim_time : float
        Rollout horizon, s.
    sim_step : float
        Rollout integration step, s.
    obstacle_scale, path_dist_scale, goal_dist_scale, path_align_scale : float
        Critic weights.
    heading_align_scale : float
        Weight of the heading-based path alignment of :class:`~rldwa.planning.dwa.planner.OmniDWA`
        (the ``omni-dwa`` baseline, whose heading only the critics decide); Nav2 DWB's PathAlign
        default, 32. Measured on s1-u-path / s3-clutter (seed 0): MAE 45 / 76 deg at 8,
        22 / 18 deg at 32, 20 / 15 deg at 96 with the robot falling 3.2 m behind.
    person_scale : float
        Weight of the person-proximity critic, per m of intrusion into ``follow.min_distance``
        (:class:`~rldwa.planning.dwa.proximity.PersonProximityCritic`); 100: 0.1 m of intrusion
        outweighs 0.4 m of goal distance (a design choice, not a Nav2 value).
    """

    vx_samples: int = 20
    vy_samples: int = 5
    vtheta_samples: int = 20
    sim_time: float = 1.7
    sim_step: float = 0.1
    obstacle_scale: float = 0.02
    path_dist_scale: float = 32.0
    goal_dist_scale: float = 24.0
    path_align_scale: float = 8.0
    heading_align_scale: float = 32.0
    person_scale: float = 100.0

    def __post_init__(self) -> None:
        _positive(self, "vx_samples", "vy_samples", "vtheta_samples", "sim_time", "sim_step")
        _nonnegative(
            self, "obstacle_scale", "path_dist_scale", "goal_dist_scale", "path_align_scale",
            "heading_align_scale", "person_scale",
        )


@dataclass(frozen=True)
class TargetConfig:
    """Gains and limits of the person estimate, the alpha-beta filter of
    :class:`rldwa.control.target.TargetEstimator` (its parameters of the same names): ``alpha``
    and ``beta`` in (0, 1] correct position and velocity; ``max_speed`` (m/s) caps the velocity
    estimate at a walking pace; a measurement farther than ``gate`` (m) from the prediction
    starts a new track. ``follow.predict_horizon`` sets how long it is extrapolated.
    """

    alpha: float = 0.5
    beta: float = 0.1
    max_speed: float = 1.5
    gate: float = 1.5

    def __post_init__(self) -> None:
        _positive(self, "alpha", "beta", "max_speed", "gate")
        if self.alpha > 1.0 or self.beta > 1.0:
            raise ConfigError("target.alpha and target.beta must lie in (0, 1]")


@dataclass(frozen=True)
class NavigationConfig:
    """Replanning and end-of-run thresholds (:class:`rldwa.planning.navigator.Navigator`,
    :class:`rldwa.sim.simulator.Simulator`).

    Attributes
    ----------
    replan_goal_shift : float
        Replan at once when the goal moved farther than this from the last planned goal, m.
    replan_path_deviation : float
        Replan at once when the robot is farther than this from the path, m.
    rotate_gain : float
        Proportional gain of the in-place rotation toward the goal once arrived (drives whose
        DWA chooses omega), 1/s.
    settle_time : float
        A run ends when the person has finished the route and the robot has been still this
        long, s.
    still_speed : float
        The robot counts as still below this linear speed, m/s.
    """

    replan_goal_shift: float = 0.5
    replan_path_deviation: float = 0.5
    rotate_gain: float = 1.3
    settle_time: float = 2.0
    still_speed: float = 0.05

    def __post_init__(self) -> None:
        _positive(self, "replan_goal_shift", "replan_path_deviation", "rotate_gain",
                  "settle_time", "still_speed")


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
        if self.sync not in ("capture", "latest"):
            raise ConfigError(
                f"perception.sync must be 'capture' or 'latest', got {self.sync!r}"
            )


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


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Attributes
    ----------
    dt : float
        Control period, s (20 Hz).
    perception : {"ideal", "keypoints"}
        How the person's position reaches the follower in simulation: ``ideal`` hands the true
        position plus Gaussian noise while the person is in view; ``keypoints`` projects a
        synthetic 17-joint skeleton and reads a synthetic depth, then runs the real perception
        pipeline (:class:`rldwa.perception.pipeline.PersonLocalizer`: box, SORT, C, depth, map
        frame), as DESIGN.md asks for evaluation. Training the yaw policy uses ground truth
        and runs its simulator with ``ideal`` (cheaper by ~0.5 ms per step).
    ideal_noise : float
        Standard deviation of the position noise of the ``ideal`` perception, m.
    profile : {"ideal", "real"}
        Which sensing and actuation defaults the configuration was built on
        (:mod:`rldwa.profiles`): ``ideal`` (every sensor each step, no latency, exact odometry,
        commands executed at once) or ``real`` (the paper's hardware). Set it in a parameter
        file or with ``--profile``; :func:`load_config` then merges the profile's values under
        the file's own.
    """

    dt: float = 0.05
    perception: Literal["ideal", "keypoints"] = "keypoints"
    ideal_noise: float = 0.03
    profile: Literal["ideal", "real"] = "ideal"

    def __post_init__(self) -> None:
        _positive(self, "dt")
        _nonnegative(self, "ideal_noise")
        if self.perception not in ("ideal", "keypoints"):
            raise ConfigError(
                f"sim.perception must be 'ideal' or 'keypoints', got {self.perception!r}"
            )


@dataclass(frozen=True)
class Config:
    """All parameter groups of the stack."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    person: PersonConfig = field(default_factory=PersonConfig)
    costmap: CostmapConfig = field(default_factory=CostmapConfig)
    follow: FollowConfig = field(default_factory=FollowConfig)
    dwa: DwaConfig = field(default_factory=DwaConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)


def merge_config(base: Config, overrides: Mapping[str, Any]) -> Config:
    """Merge a nested mapping over ``base`` (see :func:`merge_dataclass`)."""
    return merge_dataclass(base, overrides)


def read_params(path: str | Path) -> Mapping[str, Any]:
    """The mapping of a parameter YAML file (empty for an empty file).

    Raises
    ------
    ConfigError
        The file is missing, not YAML or not a mapping.
    """
    from rldwa.errors import RldwaError
    from rldwa.safeio import load_yaml_file

    path = Path(path)
    if not path.exists():
        raise ConfigError(f"config file not found: {path}")
    try:  # regular files only, bounded bytes and alias expansion
        data = load_yaml_file(path, "config")
    except RldwaError as exc:
        raise ConfigError(str(exc)) from None
    data = data or {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"config {path} must be a mapping, got {type(data).__name__}")
    return data


def file_profile(data: Mapping[str, Any]) -> str | None:
    """The ``sim.profile`` a parameter mapping names, or ``None``."""
    sim = data.get("sim")
    prof = sim.get("profile") if isinstance(sim, Mapping) else None
    return None if prof is None else str(prof)


def load_config(
    source: str | Path | Mapping[str, Any] | None = None,
    base: Config | None = None,
    profile: str | None = None,
) -> Config:
    """Load parameters from a YAML file or mapping, merged over ``base`` (the defaults).

    A profile (:mod:`rldwa.profiles`) named by ``profile`` (``--profile``) or else by the
    source's ``sim.profile`` is merged over ``base`` first, so the source's own values win over
    the profile's; an explicit ``profile`` also wins over the source's ``sim.profile``.

    Raises
    ------
    ConfigError
        The file is missing or not YAML, or a key/value (or the profile name) is invalid.
    """
    from rldwa.profiles import profile_values

    base = base or Config()
    data: Any
    if source is None:
        data = {}
    elif isinstance(source, Mapping):
        data = source
    else:
        data = read_params(source)
    sim = data.get("sim") if isinstance(data, Mapping) else None
    name = profile if profile is not None else (
        sim.get("profile") if isinstance(sim, Mapping) else None)
    if name is not None:
        try:
            base = merge_config(base, profile_values(str(name)))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    cfg = merge_config(base, data)
    if profile is not None and cfg.sim.profile != profile:
        cfg = merge_config(cfg, {"sim": {"profile": profile}})
    return cfg


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Return the configuration as a plain nested dict (for logs and YAML dumps)."""
    return dataclasses.asdict(cfg)
