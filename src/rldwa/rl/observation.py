"""The yaw policy's observation, re-exported for the training code.

It lives in :mod:`rldwa.control.observation` (run-time code, NumPy only).
"""

from rldwa.control.observation import (
    AGE_MAX,
    D_MAX,
    FEATURE_NAMES,
    HISTORY,
    LOS_RATE_MAX,
    N_SECTORS,
    OBS_KINDS,
    ObservationBuilder,
    ObsKind,
    ObsSpec,
    build_observation,
    lidar_sectors,
    obs_spec,
)

__all__ = [
    "AGE_MAX",
    "D_MAX",
    "FEATURE_NAMES",
    "HISTORY",
    "LOS_RATE_MAX",
    "N_SECTORS",
    "OBS_KINDS",
    "ObsKind",
    "ObsSpec",
    "ObservationBuilder",
    "build_observation",
    "lidar_sectors",
    "obs_spec",
]
