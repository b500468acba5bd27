"""The yaw policy's observation, re-exported for the training code.

It lives in :mod:`rldwa.control.observation` (run-time code, NumPy only).
"""

from rldwa.control.observation import (
    D_MAX,
    FEATURE_NAMES,
    N_SECTORS,
    OBS_KINDS,
    OMEGA_MAX,
    ObsKind,
    ObsSpec,
    build_observation,
    lidar_sectors,
    obs_spec,
)

__all__ = [
    "D_MAX",
    "FEATURE_NAMES",
    "N_SECTORS",
    "OBS_KINDS",
    "OMEGA_MAX",
    "ObsKind",
    "ObsSpec",
    "build_observation",
    "lidar_sectors",
    "obs_spec",
]
