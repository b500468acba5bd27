"""Camera models and depth images from real streams: intrinsics, mount, raw depth -> metres.

Real frames bring their camera with them (a RealSense stream's intrinsics, a ROS ``CameraInfo``'s
``K``) or from a YAML file, :func:`load_camera_yaml`, in either of two forms:

- the ROS ``camera_calibration`` / ``camera_info_manager`` file (``image_width``,
  ``image_height``, ``camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}``);
- rldwa's own ``camera:`` section (the :class:`~rldwa.config.CameraConfig` fields).

Both may carry a ``mount:`` mapping (``x``, ``y``, ``height``, ``yaw``, ``pitch``: metres and
radians, the camera's pose on the robot, see :mod:`rldwa.perception.localize`). Lens distortion is
ignored (the D435's colour stream reports zero Brown-Conrady coefficients; a strongly distorted
lens should be rectified first, as ROS's ``image_proc`` does).

Depth images are metres as float (0 or NaN: no reading). A RealSense or a ROS ``16UC1`` image
stores millimetres (``depth_units`` 0.001 m); :func:`depth_to_metres` converts. The depth must be
aligned to the colour image (RealSense ``align`` to colour, realsense-ros
``aligned_depth_to_color``), so that C in the colour image reads the depth behind it; the robust
read at C is :func:`rldwa.perception.localize.depth_at` (median of the valid readings in a
small window, holes skipped).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rldwa.config import CameraConfig
from rldwa.errors import ConfigError

#: ``mount:`` keys and the CameraConfig fields they set.
MOUNT_KEYS = {"x": "mount_x", "y": "mount_y", "height": "mount_height", "yaw": "mount_yaw",
              "pitch": "mount_pitch"}


def camera_from_intrinsics(
    width: int, height: int, fx: float, fy: float, cx: float, cy: float,
    base: CameraConfig | None = None,
) -> CameraConfig:
    """``base`` (default :class:`CameraConfig`) with the stream's image size and intrinsics."""
    base = base or CameraConfig()
    try:
        return dataclasses.replace(base, width=int(width), height=int(height), fx=float(fx),
                                   fy=float(fy), cx=float(cx), cy=float(cy))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"invalid camera intrinsics: {exc}") from exc


def with_intrinsics(stream: CameraConfig, base: CameraConfig) -> CameraConfig:
    """``base`` (range, mount) with the image size and intrinsics of ``stream``."""
    return dataclasses.replace(base, width=stream.width, height=stream.height, fx=stream.fx,
                               fy=stream.fy, cx=stream.cx, cy=stream.cy)


def camera_from_k(
    width: int, height: int, k: Any, base: CameraConfig | None = None
) -> CameraConfig:
    """From a row-major 3x3 camera matrix ``K`` (9 numbers, as ``CameraInfo.k``)."""
    m = np.asarray(k, dtype=float).ravel()
    if m.size != 9 or not np.isfinite(m).all():
        raise ConfigError(f"a camera matrix needs 9 finite numbers, got {m.size}")
    return camera_from_intrinsics(width, height, m[0], m[4], m[2], m[5], base)


def _apply_mount(cam: CameraConfig, mount: Any, where: str) -> CameraConfig:
    if mount is None:
        return cam
    if not isinstance(mount, Mapping):
        raise ConfigError(f"{where}: mount must be a mapping of {sorted(MOUNT_KEYS)}")
    unknown = set(mount) - set(MOUNT_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown mount key {sorted(unknown)[0]!r}; "
                          f"known: {sorted(MOUNT_KEYS)}")
    values = {}
    for key, value in mount.items():
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not np.isfinite(value):
            raise ConfigError(f"{where}: mount.{key} must be a finite number, got {value!r}")
        values[MOUNT_KEYS[key]] = float(value)
    return dataclasses.replace(cam, **values)


def camera_from_mapping(data: Any, where: str = "camera", base: CameraConfig | None = None
                        ) -> CameraConfig:
    """A camera from a parsed YAML mapping (either form of the module docstring)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    base = base or CameraConfig()
    if "camera_matrix" in data:
        try:
            k = data["camera_matrix"]["data"]
            cam = camera_from_k(data["image_width"], data["image_height"], k, base)
        except (KeyError, TypeError) as exc:
            raise ConfigError(f"{where}: a ROS camera file needs image_width, image_height and "
                              f"camera_matrix.data ({exc})") from exc
        return _apply_mount(cam, data.get("mount"), where)
    section = data.get("camera", data)
    if not isinstance(section, Mapping):
        raise ConfigError(f"{where}: camera must be a mapping")
    fields = {f.name for f in dataclasses.fields(CameraConfig)}
    values = {k: v for k, v in section.items() if k != "mount"}
    unknown = set(values) - fields
    if unknown:
        raise ConfigError(f"{where}: unknown camera key {sorted(unknown)[0]!r}")
    try:
        cam = dataclasses.replace(base, **values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    return _apply_mount(cam, section.get("mount", data.get("mount")), where)


def load_camera_yaml(path: str | Path, base: CameraConfig | None = None) -> CameraConfig:
    """Read a camera file (see the module docstring); errors name the file and the key."""
    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read camera file {p}: {exc.strerror or exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"camera file {p} is not valid YAML: {str(exc).splitlines()[0]}") from exc
    return camera_from_mapping(data, where=str(p), base=base)


def depth_to_metres(raw: np.ndarray, units: float = 0.001) -> np.ndarray:
    """A raw depth image (H, W) -> float metres; 0 (no reading) stays 0, non-finite becomes 0.

    Parameters
    ----------
    raw : numpy.ndarray
        (H, W) integer depth in ``units`` (uint16 mm for RealSense and ROS ``16UC1``), or float
        metres (``32FC1``: pass ``units=1``).
    units : float
        Metres per raw unit.
    """
    d = np.asarray(raw)
    if d.ndim != 2:
        raise ConfigError(f"a depth image must be (H, W), got shape {d.shape}")
    out = d.astype(np.float32) * np.float32(units)
    out[~np.isfinite(out) | (out < 0)] = 0.0
    return out


__all__ = ["MOUNT_KEYS", "camera_from_intrinsics", "camera_from_k", "camera_from_mapping",
           "depth_to_metres", "load_camera_yaml", "with_intrinsics"]
