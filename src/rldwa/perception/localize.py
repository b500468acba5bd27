"""From a pixel and its depth to the map frame: pinhole model, camera mount, robot pose.

Frames:

- **optical** (camera): z forward along the optical axis, x right, y down (REP 103 ``_optical``);
- **robot** (base): x forward, y left, z up, origin on the floor below the robot centre;
- **map**: the robot pose ``(x, y, theta)`` (m, rad) places the robot frame in the map; z up.

The camera's optical centre sits at ``(mount_x, mount_y, mount_height)`` in the robot frame,
turned by ``mount_yaw`` (left positive) and tilted down by ``mount_pitch``. With the default mount
(robot centre, facing +x, zero pitch) the optical -> robot rotation is the axis permutation::

    x_r = z_c,   y_r = -x_c,   z_r = mount_height - y_c

and in general ``p_r = t + Rz(yaw) Ry(pitch) P p_c`` with ``P`` that permutation and
``t = (mount_x, mount_y, mount_height)`` (:func:`mount_transform`).

Pinhole with intrinsics ``fx, fy, cx, cy`` (px); the depth ``d`` of a pixel is its z in the optical
frame (what a RealSense depth image stores, not the ray length)::

    u = fx x_c / z_c + cx,   v = fy y_c / z_c + cy
    x_c = (u - cx) d / fx,   y_c = (v - cy) d / fy,   z_c = d

Depth at a pixel (:func:`depth_at`) is the median of the valid readings (finite, > 0) in a small
square window around it, robust to holes and to a few pixels on the background at the body edge.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from rldwa.config import CameraConfig
from rldwa.perception import _kernels

#: A depth source queried at integer pixels: ``lookup(cols, rows)`` -> depths (m, 0 or NaN when
#: invalid), all (N,) arrays.
DepthLookup = Callable[[np.ndarray, np.ndarray], np.ndarray]


def back_project(u: np.ndarray, v: np.ndarray, depth: np.ndarray, cam: CameraConfig) -> np.ndarray:
    """Pixels ``(u, v)`` px with depth ``d`` m (broadcast) -> (N, 3) optical-frame points, m."""
    u, v, d = np.broadcast_arrays(*(np.asarray(a, dtype=float).ravel() for a in (u, v, depth)))
    return np.stack([(u - cam.cx) * d / cam.fx, (v - cam.cy) * d / cam.fy, d], axis=1)


def project(points: np.ndarray, cam: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Optical-frame points (N, 3) m -> pixels (N, 2) px and depths (N,) m.

    Points with ``z <= 0`` (behind the camera) get NaN pixels.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(z > 0, 1.0 / z, np.nan)
    uv = np.stack([cam.fx * p[:, 0] * inv + cam.cx, cam.fy * p[:, 1] * inv + cam.cy], axis=1)
    return uv, z.copy()


#: Optical (x right, y down, z forward) -> camera body (x forward, y left, z up).
_OPT_TO_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def mount_transform(cam: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` with ``p_robot = R p_optical + t``: (3, 3) rotation and (3,) translation, m."""
    cy, sy = np.cos(cam.mount_yaw), np.sin(cam.mount_yaw)
    cp, sp = np.cos(cam.mount_pitch), np.sin(cam.mount_pitch)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    return rz @ ry @ _OPT_TO_BODY, np.array([cam.mount_x, cam.mount_y, cam.mount_height])


def default_mount(cam: CameraConfig) -> bool:
    """Whether the camera sits at the robot centre facing +x with no pitch (the fast path)."""
    return cam.mount_x == 0.0 and cam.mount_y == 0.0 and cam.mount_yaw == 0.0 \
        and cam.mount_pitch == 0.0


def optical_to_robot(points: np.ndarray, cam: CameraConfig) -> np.ndarray:
    """Optical-frame points (N, 3) -> robot-frame points (N, 3), m."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if default_mount(cam):
        return np.stack([p[:, 2], -p[:, 0], cam.mount_height - p[:, 1]], axis=1)
    rot, t = mount_transform(cam)
    return p @ rot.T + t


def robot_to_optical(points: np.ndarray, cam: CameraConfig) -> np.ndarray:
    """Robot-frame points (N, 3) -> optical-frame points (N, 3), m."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if default_mount(cam):
        return np.stack([-p[:, 1], cam.mount_height - p[:, 2], p[:, 0]], axis=1)
    rot, t = mount_transform(cam)
    return (p - t) @ rot


def robot_to_map(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Robot-frame points (N, 3) -> map-frame points (N, 3) for robot pose ``(x, y, theta)``."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.stack(
        [pose[0] + c * p[:, 0] - s * p[:, 1], pose[1] + s * p[:, 0] + c * p[:, 1], p[:, 2]], axis=1
    )


def map_to_robot(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """Map-frame points (N, 3) -> robot-frame points (N, 3) for robot pose ``(x, y, theta)``."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    dx, dy = p[:, 0] - pose[0], p[:, 1] - pose[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2]], axis=1)


def pixel_to_map(
    u: np.ndarray,
    v: np.ndarray,
    depth: np.ndarray,
    cam: CameraConfig,
    pose: tuple[float, float, float],
) -> np.ndarray:
    """Pixels (px) with depths (m) -> (N, 3) map-frame points ``(x, y, height)``, m."""
    if np.ndim(u) == 0 and np.ndim(v) == 0 and np.ndim(depth) == 0 and default_mount(cam):
        # one pixel (the pipeline's C): the same arithmetic in scalars, no array calls
        d = float(depth)
        xc, yc = (float(u) - cam.cx) * d / cam.fx, (float(v) - cam.cy) * d / cam.fy
        xr, yr, zr = d, -xc, cam.mount_height - yc
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return np.array([[pose[0] + c * xr - s * yr, pose[1] + s * xr + c * yr, zr]])
    return robot_to_map(optical_to_robot(back_project(u, v, depth, cam), cam), pose)


def map_to_pixel(
    points: np.ndarray, cam: CameraConfig, pose: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Map-frame points (N, 3) m -> pixels (N, 2) px and optical depths (N,) m.

    See :func:`project` (NaN pixels behind the camera).
    """
    return project(robot_to_optical(map_to_robot(points, pose), cam), cam)


def image_lookup(depth: np.ndarray) -> DepthLookup:
    """A :data:`DepthLookup` reading a depth image (H, W) m; pixels outside it read NaN."""
    img = np.asarray(depth)  # no whole-image copy: only the window is read (and cast)
    h, w = img.shape

    def lookup(cols: np.ndarray, rows: np.ndarray) -> np.ndarray:
        cols = np.asarray(cols, dtype=int)
        rows = np.asarray(rows, dtype=int)
        inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
        out = np.full(cols.shape, np.nan)
        out[inside] = img[rows[inside], cols[inside]]
        return out

    return lookup


def window_pixels(
    u: float, v: float, cam: CameraConfig, half: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """In-image integer pixels (cols, rows) of the ``(2 half + 1)^2`` window around ``(u, v)``."""
    c0, r0 = int(np.floor(u)), int(np.floor(v))
    off = np.arange(-half, half + 1)
    cols, rows = np.meshgrid(c0 + off, r0 + off)
    cols, rows = cols.ravel(), rows.ravel()
    inside = (cols >= 0) & (cols < cam.width) & (rows >= 0) & (rows < cam.height)
    return cols[inside], rows[inside]


def depth_at(
    source: np.ndarray | DepthLookup,
    u: float,
    v: float,
    cam: CameraConfig,
    half: int = 2,
) -> float:
    """Robust depth at pixel ``(u, v)``: median of the valid readings in a square window.

    Parameters
    ----------
    source : numpy.ndarray or DepthLookup
        A depth image (H, W) in m, or a callable ``lookup(cols, rows) -> depths``.
    u, v : float
        Pixel, px.
    cam : CameraConfig
        Image size.
    half : int
        Window half-size, px (5 x 5 by default).

    Returns
    -------
    float
        Median of the finite, positive readings, m; NaN when there is none (or the pixel is
        outside the image).
    """
    if not (math.isfinite(u) and math.isfinite(v)):
        return float("nan")
    # the compiled twins of window_pixels and of the median of the valid readings
    cols, rows = _kernels.window_pixels(float(u), float(v), int(cam.width), int(cam.height),
                                        int(half))
    if len(cols) == 0:
        return float("nan")
    lookup = image_lookup(source) if isinstance(source, np.ndarray) else source
    d = np.asarray(lookup(cols, rows), dtype=float).ravel()
    return float(_kernels.valid_median(d))


__all__ = [
    "DepthLookup", "back_project", "default_mount", "depth_at", "image_lookup", "map_to_pixel",
    "map_to_robot", "mount_transform", "optical_to_robot", "pixel_to_map", "project",
    "robot_to_map", "robot_to_optical", "window_pixels",
]
