"""Parameters of the whole stack as frozen dataclasses, loaded and merged from YAML.

Every group has the defaults of DESIGN.md section 3 (the paper, the authors' PIC4rl-gym code, Nav2
and the sensors' data sheets). :func:`load_config` merges a YAML file (or a mapping) over the
defaults; an unknown key is an error naming it and the nearest valid key.

The groups live by concern: :mod:`rldwa.config.robot` (the base), :mod:`rldwa.config.sensors`
(LiDAR, camera, perception timing, tracker), :mod:`rldwa.config.planning` (costmap, follower,
DWA, target filter, navigator) and :mod:`rldwa.config.simulation` (person, simulator); all of
them are importable from here.

Example
-------
>>> cfg = merge_config(Config(), {"robot": {"max_vx": 0.4}})
>>> cfg.robot.max_vx
0.4
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rldwa.config.planning import (
    CostmapConfig,
    DwaConfig,
    FollowConfig,
    NavigationConfig,
    TargetConfig,
)
from rldwa.config.robot import RobotConfig
from rldwa.config.sensors import CameraConfig, LidarConfig, PerceptionConfig, TrackingConfig
from rldwa.config.simulation import PersonConfig, SimConfig
from rldwa.dataclass_io import merge_dataclass, suggest
from rldwa.errors import ConfigError

__all__ = [
    "CameraConfig", "Config", "CostmapConfig", "DwaConfig", "FollowConfig", "LidarConfig",
    "NavigationConfig", "PerceptionConfig", "PersonConfig", "RobotConfig", "SimConfig",
    "TargetConfig", "TrackingConfig",
    "config_to_dict", "load_config", "merge_config", "merge_dataclass", "suggest",
]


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
