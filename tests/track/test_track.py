"""``rldwa track``: image folders, RealSense recordings, rosbag2 camera topics; bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import realframes as F
from rldwa.cli import main
from rldwa.perception.pose import pose_available, register_backend

register_backend("oracle", F.Oracle)

try:
    import pyrealsense2  # noqa: F401

    HAVE_RS = True
except ImportError:  # the extra is absent, or libusb-1.0 is missing
    HAVE_RS = False

needs_mediapipe = pytest.mark.skipif(not pose_available("mediapipe"),
                                     reason="the 'pose' extra (mediapipe) is not installed")
needs_realsense = pytest.mark.skipif(not HAVE_RS, reason="the 'realsense' extra is not installed")
#: Tolerance on the recovered position, m: x is set by the depth (exact here) plus the 0.11 m
#: surface offset; y by C, whose hand label and MediaPipe's estimate may differ by ~20 px
#: (0.065 m at 2 m).
TOL_X, TOL_Y = 0.03, 0.08


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def _image_folder(tmp_path: Path, n: int = 4) -> Path:
    from skimage import io

    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(n):
        io.imsave(folder / f"{k:03d}.png", F.scene()[0], check_contrast=False)
    return folder


def test_image_folder_to_json_and_annotations(tmp_path: Path, capsys):
    folder = _image_folder(tmp_path)
    out, ann = tmp_path / "people.json", tmp_path / "annotated"
    assert main(["track", str(folder), "--pose", "oracle", "--out", str(out),
                 "--annotate", str(ann), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["frames"] == 4 and len(data["rows"]) == 4
    row = data["rows"][-1]
    assert set(row) == {"frame", "track_id", "x1", "y1", "x2", "y2", "cx", "cy", "depth_m", "x",
                        "y", "is_target"}
    assert row["cx"] == pytest.approx(F.LABEL_C[0]) and row["depth_m"] is None
    assert row["track_id"] >= 1 and row["is_target"] == 0  # no depth: nobody is located
    pngs = sorted(ann.glob("*.png"))
    assert len(pngs) == 4 and not list(tmp_path.glob(".annotated*"))
    assert "tracked 4 frames" in capsys.readouterr().out


def test_csv_goes_to_stdout_and_max_frames_stops(tmp_path: Path, capsys):
    folder = _image_folder(tmp_path, 5)
    assert main(["track", str(folder), "--pose", "oracle", "--max-frames", "2", "--quiet"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "frame,track_id,x1,y1,x2,y2,cx,cy,depth_m,x,y,is_target"
    assert [ln.split(",")[0] for ln in lines[1:]] == ["0", "1"]


@pytest.mark.parametrize("args, match", [
    (["missing.mp4"], "input not found"),
    (["{tmp}/notes.txt"], "unknown input type .txt"),
    (["{tmp}/empty"], "holds no image"),
    (["{tmp}/frames", "--pose", "nope"], "unknown pose backend 'nope'"),
    (["{tmp}/frames", "--camera", "{tmp}/cam.yaml"], "unknown camera key 'fxx'"),
    (["{tmp}/frames", "--max-frames", "0"], "must be at least 1"),
    (["{tmp}/frames", "--pose", "oracle", "--out", "{tmp}/notes.txt/x.csv"], "cannot write"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys, args, match):
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / "empty").mkdir()
    (tmp_path / "cam.yaml").write_text("camera: {fxx: 1}\n")
    _image_folder(tmp_path, 1)
    argv = ["track", *(a.format(tmp=tmp_path) for a in args), "--quiet"]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1 and "Traceback" not in err


def test_rosbag2_camera_topics_give_the_position(tmp_path: Path):
    bag = F.write_camera_bag(tmp_path / "cam_bag", n=6)
    out = tmp_path / "people.csv"
    assert main(["track", str(bag), "--pose", "oracle", "--out", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert len(rows) == 6 and all(r["is_target"] == "1" for r in rows)
    ex, ey = F.expected_position(2.0)
    for r in rows:
        assert float(r["depth_m"]) == pytest.approx(2.0)
        assert float(r["x"]) == pytest.approx(ex, abs=1e-4)  # CSV keeps 4 decimals
        assert float(r["y"]) == pytest.approx(ey, abs=1e-4)


def test_rosbag2_missing_topic_is_named(tmp_path: Path, capsys):
    bag = F.write_camera_bag(tmp_path / "cam_bag", n=2)
    assert main(["track", str(bag), "--pose", "oracle", "--image-topic", "/rgb", "--quiet"]) == 2
    assert "has no topic /rgb" in capsys.readouterr().err


@needs_realsense
@needs_mediapipe
def test_realsense_recording_of_the_photograph_recovers_the_position(tmp_path: Path):
    """A RealSense recording written with pyrealsense2's software device (colour rgb8 + z16
    depth of the photograph 2 m away, 20 % depth holes), played back by ``rldwa track``
    (MediaPipe, depth aligned to colour): the person is at the hand-labelled C, 2 m ahead."""
    rng = np.random.default_rng(0)
    frames = [F.scene(rng=rng) for _ in range(8)]
    bag = F.write_realsense(tmp_path / "astronaut.db3", frames)
    out = tmp_path / "people.csv"
    assert main(["track", str(bag), "--out", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert len(rows) >= 6 and all(r["is_target"] == "1" for r in rows)
    assert len({r["track_id"] for r in rows}) == 1
    ex, ey = F.expected_position(2.0)
    for r in rows:
        assert float(r["depth_m"]) == pytest.approx(2.0, abs=0.002)
        assert abs(float(r["x"]) - ex) < TOL_X and abs(float(r["y"]) - ey) < TOL_Y, r


@needs_realsense
def test_realsense_reader_gives_aligned_metres_and_intrinsics(tmp_path: Path):
    from rldwa.track.sources import is_realsense_db3, read_realsense, source_kind

    rgb, depth = F.scene(holes=0.0)
    bag = F.write_realsense(tmp_path / "r.db3", [(rgb, depth)] * 3)
    assert is_realsense_db3(bag) and source_kind(bag) == "realsense"
    frames = list(read_realsense(bag))
    assert len(frames) >= 2
    f = frames[0]
    np.testing.assert_array_equal(f.rgb, rgb)
    # align re-projects every depth pixel: at the 2 m / 4 m edge it leaves holes and 1 px shifts
    valid = f.depth > 0
    assert valid.mean() > 0.95
    same = np.isclose(f.depth, depth / 1000.0, atol=1e-6)
    assert same[valid].mean() > 0.99
    assert set(np.unique(f.depth[valid])) == {2.0, 4.0}
    assert (f.camera.fx, f.camera.cx, f.camera.width) == (F.FX, F.PPX, F.W)
    assert [g.stamp for g in frames] == sorted(g.stamp for g in frames)


def test_video_file_and_annotated_video(tmp_path: Path):
    cv2 = pytest.importorskip("cv2", reason="OpenCV comes with the 'pose' extra")
    video = tmp_path / "in.avi"
    w = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (F.W, F.H))
    for _ in range(5):
        w.write(np.ascontiguousarray(F.scene()[0][:, :, ::-1]))
    w.release()
    out, ann = tmp_path / "people.csv", tmp_path / "annotated.mp4"
    assert main(["track", str(video), "--pose", "oracle", "--out", str(out), "--annotate",
                 str(ann), "--quiet"]) == 0
    rows = _rows(out)
    assert [r["frame"] for r in rows] == ["0", "1", "2", "3", "4"]
    cap = cv2.VideoCapture(str(ann))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 5
