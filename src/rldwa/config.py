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
import difflib
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from rldwa.errors import ConfigError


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
    """

    radius: float = 0.22
    max_vx: float = 0.6
    max_vy: float = 0.6
    max_omega: float = 1.5
    acc_lin: float = 1.5
    acc_ang: float = 3.0

    def __post_init__(self) -> None:
        _positive(self, "radius", "max_vx", "max_vy", "max_omega", "acc_lin", "acc_ang")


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
    """

    beams: int = 360
    fov: float = 2.0 * math.pi
    range_min: float = 0.15
    range_max: float = 12.0
    noise_std: float = 0.01

    def __post_init__(self) -> None:
        _positive(self, "beams", "fov", "range_max")
        _nonnegative(self, "range_min", "noise_std")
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
    depth_noise : float
        Depth noise coefficient k: sigma_depth = k * d^2, m^-1.
    pixel_noise : float
        Standard deviation of synthetic keypoint pixel noise, px.
    keypoint_dropout : float
        Probability that a synthetic keypoint is missing, [0, 1].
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
    depth_noise: float = 0.002
    pixel_noise: float = 2.0
    keypoint_dropout: float = 0.05

    def __post_init__(self) -> None:
        _positive(self, "width", "height", "fx", "fy", "range_max")
        _nonnegative(self, "range_min", "depth_noise", "pixel_noise", "keypoint_dropout")
        if not 0.0 <= self.keypoint_dropout <= 1.0:
            raise ConfigError("camera.keypoint_dropout must lie in [0, 1]")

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
    behaviour : {"scripted", "yielding"}
        How the person and the scenario's other walkers move (:mod:`rldwa.sim.pedestrians`):
        ``scripted`` walks the route and never yields (the worst case); ``yielding`` is the
        social force model (Helbing & Molnar 1995) steering around the robot, the others and
        the walls.
    """

    radius: float = 0.25
    speed: float = 0.5
    behaviour: Literal["scripted", "yielding"] = "scripted"

    def __post_init__(self) -> None:
        _positive(self, "radius", "speed")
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
    goal_tolerance: float = 0.1
    min_distance: float = 0.8

    def __post_init__(self) -> None:
        _positive(self, "replan_rate", "detection_timeout", "stale_timeout")
        _nonnegative(self, "truncate_distance", "search_omega", "goal_tolerance",
                     "predict_horizon", "min_distance")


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
    """

    dt: float = 0.05
    perception: Literal["ideal", "keypoints"] = "keypoints"
    ideal_noise: float = 0.03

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


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{_group(obj)}.{n} must be a positive number, got {v!r}")


def _nonnegative(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"{_group(obj)}.{n} must be a non-negative number, got {v!r}")


def _group(obj: Any) -> str:
    return type(obj).__name__.removesuffix("Config").lower() or "config"


def suggest(name: str, valid: typing.Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the nearest valid name, or ``""``."""
    close = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Check/convert a YAML scalar to the field's annotated type."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(f"{where} must be one of {list(typing.get_args(tp))}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{where} must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {value!r}")
        return value
    return value


def merge_dataclass(base: Any, overrides: Mapping[str, Any], where: str = "") -> Any:
    """Return a copy of the frozen dataclass ``base`` with ``overrides`` applied recursively.

    Raises
    ------
    ConfigError
        On an unknown key (with the nearest valid key suggested) or a value of the wrong type.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{where or 'config'} must be a mapping, got {type(overrides).__name__}")
    hints = typing.get_type_hints(type(base))
    fields = {f.name: f for f in dataclasses.fields(base)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in fields:
            raise ConfigError(f"unknown key {path!r}{suggest(str(key), fields)}")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current):
            changes[key] = merge_dataclass(current, value or {}, path)
        else:
            changes[key] = _coerce(value, hints[key], path)
    try:
        return dataclasses.replace(base, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{where + ': ' if where else ''}{exc}") from None


def merge_config(base: Config, overrides: Mapping[str, Any]) -> Config:
    """Merge a nested mapping over ``base`` (see :func:`merge_dataclass`)."""
    return merge_dataclass(base, overrides)


def load_config(
    source: str | Path | Mapping[str, Any] | None = None, base: Config | None = None
) -> Config:
    """Load parameters from a YAML file or mapping, merged over ``base`` (the defaults).

    Raises
    ------
    ConfigError
        The file is missing or not YAML, or a key/value is invalid.
    """
    base = base or Config()
    if source is None:
        return base
    if isinstance(source, Mapping):
        return merge_config(base, source)
    path = Path(source)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read config {path}: {str(exc).splitlines()[0]}") from None
    return merge_config(base, data or {})


def config_to_dict(cfg: Any) -> dict[str, Any]:
    """Return the configuration as a plain nested dict (for logs and YAML dumps)."""
    return dataclasses.asdict(cfg)
