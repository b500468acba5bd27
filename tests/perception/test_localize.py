"""Pinhole back-projection, camera mount and robot pose; robust depth at a pixel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rldwa.config import CameraConfig
from rldwa.perception.localize import (
    back_project,
    depth_at,
    map_to_pixel,
    optical_to_robot,
    pixel_to_map,
    project,
    robot_to_optical,
)

CAM = CameraConfig()


def test_principal_point_is_straight_ahead_at_mount_height():
    p = pixel_to_map(CAM.cx, CAM.cy, 2.0, CAM, (1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(p, [[1.0, 4.0, CAM.mount_height]], atol=1e-12)


def test_axes_right_is_minus_y_down_is_minus_z():
    # a pixel right of centre is to the robot's right (-y), below centre is lower (-z)
    r = optical_to_robot(back_project(CAM.cx + CAM.fx, CAM.cy + CAM.fy, 3.0, CAM), CAM)
    np.testing.assert_allclose(r, [[3.0, -3.0, CAM.mount_height - 3.0]])
    np.testing.assert_allclose(robot_to_optical(r, CAM), [[3.0, 3.0, 3.0]])


_pose = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-math.pi, math.pi))


@given(_pose, st.floats(0.3, 8.0), st.floats(-0.45, 0.45), st.floats(0.0, 2.0))
def test_map_point_round_trip(pose, dist, bearing, height):
    """Map point -> pixel + depth -> map point."""
    a = pose[2] + bearing
    pt = np.array([[pose[0] + dist * math.cos(a), pose[1] + dist * math.sin(a), height]])
    uv, z = map_to_pixel(pt, CAM, pose)
    assert z[0] > 0
    back = pixel_to_map(uv[:, 0], uv[:, 1], z, CAM, pose)
    np.testing.assert_allclose(back, pt, atol=1e-9)


@given(_pose, st.floats(0, 640), st.floats(0, 480), st.floats(0.3, 8.0))
def test_pixel_round_trip(pose, u, v, d):
    """Pixel + depth -> map point -> the same pixel and depth."""
    pt = pixel_to_map(u, v, d, CAM, pose)
    uv, z = map_to_pixel(pt, CAM, pose)
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-6)
    assert z[0] == pytest.approx(d)


def test_behind_the_camera_projects_to_nan():
    uv, z = project(np.array([[0.0, 0.0, -1.0], [0.1, 0.0, 2.0]]), CAM)
    assert np.isnan(uv[0]).all() and z[0] == -1.0
    np.testing.assert_allclose(uv[1], [CAM.cx + CAM.fx * 0.05, CAM.cy])


def test_depth_median_is_robust_to_holes_and_outliers(rng):
    img = np.full((CAM.height, CAM.width), 3.0)
    u, v = 300.3, 200.7
    win = (slice(198, 203), slice(298, 303))
    sub = img[win]
    sub[0, :] = 0.0           # a row of holes
    sub[1, 0] = np.nan        # a NaN
    sub[4, :2] = 9.0          # two background pixels at the body edge
    assert depth_at(img, u, v, CAM) == 3.0
    img[win] = 0.0
    assert math.isnan(depth_at(img, u, v, CAM))
    # the same through a lookup callable, and a window cut by the image border
    calls = []

    def lookup(cols, rows):
        calls.append(len(cols))
        return np.full(len(cols), 2.5)

    assert depth_at(lookup, 0.2, 0.2, CAM) == 2.5 and calls == [9]
    assert math.isnan(depth_at(img, -5.0, 10.0, CAM))
    assert math.isnan(depth_at(img, math.nan, 10.0, CAM))
