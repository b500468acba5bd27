"""Camera files (ROS camera_info YAML, rldwa camera section, mount) and the camera mount."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rldwa.config import CameraConfig
from rldwa.errors import ConfigError
from rldwa.perception.depth import depth_to_metres, load_camera_yaml, with_intrinsics
from rldwa.perception.localize import (
    back_project,
    depth_at,
    optical_to_robot,
    pixel_to_map,
    robot_to_optical,
)

ROS_FILE = """image_width: 848
image_height: 480
camera_name: d435
camera_matrix: {rows: 3, cols: 3, data: [610.5, 0, 421.0, 0, 611.0, 239.5, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}
mount: {x: 0.1, height: 0.9, pitch: 0.2}
"""


def test_ros_camera_file_gives_intrinsics_and_mount(tmp_path: Path):
    p = tmp_path / "cam.yaml"
    p.write_text(ROS_FILE)
    cam = load_camera_yaml(p)
    assert (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy) == (848, 480, 610.5, 611.0,
                                                                       421.0, 239.5)
    assert (cam.mount_x, cam.mount_height, cam.mount_pitch) == (0.1, 0.9, 0.2)
    assert cam.range_max == CameraConfig().range_max


def test_rldwa_camera_section(tmp_path: Path):
    p = tmp_path / "cam.yaml"
    p.write_text("camera: {fx: 600, fy: 601, range_max: 6.0, mount: {yaw: 0.5}}\n")
    cam = load_camera_yaml(p)
    assert (cam.fx, cam.fy, cam.range_max, cam.mount_yaw) == (600, 601, 6.0, 0.5)


@pytest.mark.parametrize("text, match", [
    ("camera: {fxx: 1}\n", "unknown camera key 'fxx'"),
    ("camera: {mount: {roll: 1}}\n", "unknown mount key 'roll'"),
    ("camera: {mount: {pitch: nope}}\n", "mount.pitch must be a finite number"),
    ("image_width: 640\ncamera_matrix: {data: [1, 2]}\n", "image_height"),
    ("image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1, 2]}\n", "9 finite"),
    ("[1, 2\n", "not valid YAML"),
    ("camera: {fx: -1}\n", "fx"),
])
def test_bad_camera_files_name_the_problem(tmp_path: Path, text, match):
    p = tmp_path / "cam.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_camera_yaml(p)
    with pytest.raises(ConfigError, match="cannot read camera file"):
        load_camera_yaml(tmp_path / "missing.yaml")


def test_stream_intrinsics_keep_the_mount():
    base = CameraConfig(mount_pitch=0.1, range_max=5.0)
    s = with_intrinsics(CameraConfig(width=848, fx=420.0), base)
    assert (s.width, s.fx, s.mount_pitch, s.range_max) == (848, 420.0, 0.1, 5.0)


def test_depth_to_metres_keeps_holes():
    raw = np.array([[0, 1000], [2500, 65535]], np.uint16)
    np.testing.assert_allclose(depth_to_metres(raw), [[0, 1.0], [2.5, 65.535]], rtol=1e-6)
    f = depth_to_metres(np.array([[np.nan, -1.0, 2.0]], np.float32), 1.0)
    np.testing.assert_array_equal(f, [[0.0, 0.0, 2.0]])
    with pytest.raises(ConfigError, match=r"\(H, W\)"):
        depth_to_metres(np.zeros(3))


def test_depth_window_skips_holes_and_takes_the_median():
    cam = CameraConfig()
    depth = np.zeros((480, 640))
    depth[238:243, 318:323] = 2.0
    depth[240, 320] = 0.0  # a hole at C itself
    depth[238, 318] = 9.0  # one background pixel
    assert depth_at(depth, 320.0, 240.0, cam) == 2.0
    assert math.isnan(depth_at(np.zeros((480, 640)), 320.0, 240.0, cam))


def test_pitched_camera_looks_down():
    cam = CameraConfig(mount_height=1.0, mount_pitch=math.radians(30))
    p = pixel_to_map(cam.cx, cam.cy, 2.0, cam, (0.0, 0.0, 0.0))[0]
    np.testing.assert_allclose(p, [2.0 * math.cos(math.radians(30)), 0.0,
                                   1.0 - 2.0 * math.sin(math.radians(30))], atol=1e-12)


@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(0.2, 2.0), st.floats(-3.2, 3.2),
       st.floats(-0.8, 0.8))
def test_mount_transform_round_trips(mx, my, mh, yaw, pitch):
    cam = dataclasses.replace(CameraConfig(), mount_x=mx, mount_y=my, mount_height=mh,
                              mount_yaw=yaw, mount_pitch=pitch)
    pts = back_project(np.array([0.0, 320.0, 639.0]), np.array([0.0, 240.0, 479.0]),
                       np.array([0.5, 2.0, 7.0]), cam)
    r = optical_to_robot(pts, cam)
    np.testing.assert_allclose(robot_to_optical(r, cam), pts, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(r - [mx, my, mh], axis=1),
                               np.linalg.norm(pts, axis=1), rtol=1e-9)
