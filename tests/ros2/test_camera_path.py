"""The node's camera path: Image / CameraInfo decoding and a rosbag2 with camera topics replayed
to commands."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import realframes as F
from rldwa.errors import RldwaError
from rldwa.perception.frames import FramePerception
from rldwa.perception.pose import pose_available, register_backend
from rldwa.ros2.camera import (
    CameraPath,
    camera_info_to_camera,
    image_to_depth,
    image_to_rgb,
    make_camera_path,
)
from rldwa.ros2.camera_replay import read_camera_bag
from rldwa.ros2.node import extent_grid, make_follower
from rldwa.ros2.replay import replay_messages

register_backend("oracle", F.Oracle)


def _msg(a: np.ndarray, encoding: str, pad: int = 0, big: bool = False, t: float = 0.0):
    h, w = a.shape[:2]
    row = a.reshape(h, -1).view(np.uint8) if a.dtype != np.uint8 else a.reshape(h, -1)
    if big:
        row = a.astype(a.dtype.newbyteorder(">")).reshape(h, -1).view(np.uint8)
    data = np.concatenate([row, np.zeros((h, pad), np.uint8)], axis=1)
    stamp = SimpleNamespace(sec=int(t), nanosec=round((t % 1) * 1e9))
    return SimpleNamespace(height=h, width=w, step=data.shape[1], encoding=encoding,
                           is_bigendian=int(big), data=data.ravel(),
                           header=SimpleNamespace(stamp=stamp))


@given(arrays(np.uint8, st.tuples(st.integers(1, 6), st.integers(1, 6), st.just(3))),
       st.integers(0, 5))
def test_colour_encodings_decode_to_rgb(rgb, pad):
    np.testing.assert_array_equal(image_to_rgb(_msg(rgb, "rgb8", pad)), rgb)
    np.testing.assert_array_equal(image_to_rgb(_msg(np.ascontiguousarray(rgb[:, :, ::-1]),
                                                    "bgr8", pad)), rgb)
    rgba = np.concatenate([rgb, np.full((*rgb.shape[:2], 1), 7, np.uint8)], axis=2)
    np.testing.assert_array_equal(image_to_rgb(_msg(rgba, "rgba8", pad)), rgb)


@given(arrays(np.uint16, st.tuples(st.integers(1, 6), st.integers(1, 6))), st.booleans())
def test_depth_16uc1_is_millimetres(raw, big):
    np.testing.assert_allclose(image_to_depth(_msg(raw, "16UC1", big=big)), raw / 1000.0,
                               rtol=1e-6)


def test_bad_images_are_named():
    with pytest.raises(RldwaError, match="encoding 'yuv422'"):
        image_to_rgb(_msg(np.zeros((2, 2, 3), np.uint8), "yuv422"))
    with pytest.raises(RldwaError, match="encoding 'rgb8'"):
        image_to_depth(_msg(np.zeros((2, 2, 3), np.uint8), "rgb8"))
    short = _msg(np.zeros((4, 4, 3), np.uint8), "rgb8")
    short.data = short.data[:-5]
    with pytest.raises(RldwaError, match="does not fit"):
        image_to_rgb(short)
    depth32 = np.array([[1.5, np.nan]], np.float32)
    np.testing.assert_array_equal(image_to_depth(_msg(depth32, "32FC1")), [[1.5, 0.0]])


def test_camera_info_gives_intrinsics():
    cam = camera_info_to_camera(SimpleNamespace(width=848, height=480,
                                                k=[600.0, 0, 424, 0, 601.0, 240, 0, 0, 1]))
    assert (cam.width, cam.fx, cam.fy, cam.cx, cam.cy) == (848, 600.0, 601.0, 424, 240)


def test_camera_path_pairs_depth_by_stamp_and_places_with_odometry():
    rgb, depth = F.scene()
    path = CameraPath(FramePerception(F.Oracle(), F_camera()))
    assert path.on_image(_msg(rgb, "rgb8", t=1.0)) is None  # no camera_info yet
    path.on_camera_info(SimpleNamespace(width=F.W, height=F.H,
                                        k=[F.FX, 0, F.PPX, 0, F.FY, F.PPY, 0, 0, 1]))
    path.on_depth(_msg(depth, "16UC1", t=1.2))
    assert path.on_image(_msg(rgb, "rgb8", t=1.0)) is None  # depth 0.2 s away: not paired
    path.on_depth(_msg(depth, "16UC1", t=1.01))
    from rldwa.types import Odometry

    path.on_odom(Odometry(0.5, 1.0, np.pi / 2, 0.0, 0.0, 0.0, 0.98))
    m = path.on_image(_msg(rgb, "rgb8", t=1.0))
    ex, ey = F.expected_position(2.0)
    # robot at (0.5, 1.0) facing +y: forward ex -> +y, left ey -> -x
    assert m is not None and m.stamp == pytest.approx(1.0)
    assert m.x == pytest.approx(0.5 - ey, abs=1e-6) and m.y == pytest.approx(1.0 + ex, abs=1e-6)


def test_colour_before_its_depth_waits_for_it_and_pairs_the_nearest():
    """Colour and aligned depth arrive in either order; a colour image is processed once no
    later depth can be nearer its stamp, with the depth nearest it."""
    rgb, depth = F.scene()
    far = np.full_like(depth, 4000)  # a wrong pairing would place the person at 4 m
    path = CameraPath(FramePerception(F.Oracle(), F_camera()))
    path.on_camera_info(SimpleNamespace(width=F.W, height=F.H,
                                        k=[F.FX, 0, F.PPX, 0, F.FY, F.PPY, 0, 0, 1]))
    path.on_depth(_msg(far, "16UC1", t=0.9))
    path.on_depth(_msg(far, "16UC1", t=0.933))
    # the depth of this frame is 1 ms early and arrives after the colour image
    assert path.on_image(_msg(rgb, "rgb8", t=1.0), default_pose=(0, 0, 0)) is None
    m = path.on_depth(_msg(depth, "16UC1", t=0.999))
    ex, _ = F.expected_position(2.0)
    assert m is not None and m.stamp == pytest.approx(1.0) and m.x == pytest.approx(ex, abs=0.03)
    # depth first, then its colour: processed at once
    path.on_depth(_msg(depth, "16UC1", t=1.033))
    m = path.on_image(_msg(rgb, "rgb8", t=1.033), default_pose=(0, 0, 0))
    assert m is not None and m.x == pytest.approx(ex, abs=0.03)
    # a waiting image is replaced by a newer one (only the newest waits)
    assert path.on_image(_msg(rgb, "rgb8", t=1.066), default_pose=(0, 0, 0)) is None
    assert path.on_image(_msg(rgb, "rgb8", t=1.1), default_pose=(0, 0, 0)) is None
    m = path.on_depth(_msg(depth, "16UC1", t=1.1))
    assert m is not None and m.stamp == pytest.approx(1.1)
    assert path.on_depth(_msg(depth, "16UC1", t=1.133)) is None  # nothing waits any more


def F_camera():
    from rldwa.config import CameraConfig

    return CameraConfig()


def _replay(bag: Path, pose: str):
    messages = read_camera_bag(bag, camera_path=make_camera_path(pose))
    assert messages.counts["person"] >= 10
    assert {p[1] for _, kind, p in messages.events if kind == "person"} == {"base_link"}
    people = np.array([(p[0].x, p[0].y) for _, kind, p in messages.events if kind == "person"])
    grid = extent_grid(np.vstack([people, [[0.0, 0.0]]]), margin=5.0)
    return messages, people, replay_messages(messages, make_follower(grid, "omni-p"))


def _assert_drives_to_the_person(people, records):
    ex, ey = F.expected_position(2.0)
    assert np.abs(people[:, 0] - ex).max() < 0.03 and np.abs(people[:, 1] - ey).max() < 0.08
    late = [r for r in records if r.time > records[0].time + 0.5]
    assert late and all(r.mode == "follow" for r in late)
    assert all(r.vx > 0.05 for r in late[-5:])  # 2.1 m away, truncated 1 m before: go forward
    assert all(r.omega > 0 for r in late[-5:])  # the person is a little to the left


def test_camera_bag_replays_to_commands(tmp_path: Path):
    bag = F.write_camera_bag(tmp_path / "bag", n=15)
    _, people, records = _replay(bag, "oracle")
    _assert_drives_to_the_person(people, records)


@pytest.mark.skipif(not pose_available("mediapipe"), reason="the 'pose' extra is not installed")
def test_camera_bag_replays_to_commands_with_mediapipe(tmp_path: Path):
    bag = F.write_camera_bag(tmp_path / "bag.mcap", n=15, storage="mcap")
    _, people, records = _replay(bag, "mediapipe")
    _assert_drives_to_the_person(people, records)


def test_cli_replay_camera_locates_the_person_from_the_images(tmp_path: Path, capsys):
    import json

    from rldwa.cli import main

    bag = F.write_camera_bag(tmp_path / "bag", n=15)
    out = tmp_path / "cmds.json"
    assert main(["replay", str(bag), "--camera", "--pose-backend", "oracle",
                 "--controller", "omni-p", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["camera"] == "oracle" and data["meta"]["messages"]["person"] >= 10
    late = [r for r in data["records"] if r["time"] > data["records"][0]["time"] + 0.5]
    assert late and all(r["mode"] == "follow" for r in late)
    assert all(r["vx"] > 0.05 and r["omega"] > 0 for r in late[-5:])
    capsys.readouterr()
    assert main(["replay", str(bag), str(bag), "--camera", "--pose-backend", "oracle"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--camera reads one bag" in err


@pytest.mark.skipif(pose_available("mediapipe"), reason="the 'pose' extra is installed")
def test_cli_replay_camera_without_the_pose_extra_is_one_line(tmp_path: Path, capsys):
    from rldwa.cli import main

    bag = F.write_camera_bag(tmp_path / "bag", n=3)
    assert main(["replay", str(bag), "--camera", "--out", str(tmp_path / "c.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("rldwa: error: ") and "pose" in err
    assert not (tmp_path / "c.csv").exists()
