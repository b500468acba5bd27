"""Frame sources for ``rldwa track``: video file, image folder, RealSense recording, rosbag2.

:func:`open_source` picks the reader from the path:

- a folder with ``metadata.yaml``, or an ``.mcap`` file, or a ``.db3`` file whose topics are not
  a RealSense recording's: a **rosbag2** read with ``rosbags`` (colour, aligned depth and
  camera-info topics, :class:`~rldwa.ros2.camera.CameraTopics`); each colour image is paired with
  the depth image nearest its stamp (at most ``sync_tolerance`` away, else no depth);
- a ``.bag`` file, or a ``.db3`` file with ``/device_0/...`` topics: a **RealSense recording**
  played with ``pyrealsense2`` (the ``realsense`` extra), not in real time, every frameset; depth
  aligned to colour with ``rs.align``, intrinsics from the colour stream, depth units from the
  depth sensor. librealsense >= 2.56 records rosbag2 ``.db3`` files, older releases ROS 1
  ``.bag``;
- another folder: an **image folder** (``.png``, ``.jpg``, ``.jpeg``, ``.bmp``, ``.tif``,
  ``.tiff`` in name order; frame time = index / ``fps``), no depth;
- a file with a video extension (``.mp4``, ``.avi``, ``.mov``, ``.mkv``, ``.webm``, ``.m4v``): a
  **video** decoded with OpenCV (which the ``pose`` extra brings), no depth.

Every reader yields :class:`Frame` and raises :class:`~rldwa.errors.RldwaError` naming the file
for unreadable input.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from rldwa.config import CameraConfig
from rldwa.errors import RldwaError
from rldwa.perception.depth import camera_from_intrinsics, depth_to_metres
from rldwa.ros2.camera import (
    DEFAULT_CAMERA_TOPICS,
    IMAGE_TYPE,
    INFO_TYPE,
    CameraTopics,
    camera_info_to_camera,
    image_to_depth,
    image_to_rgb,
)
from rldwa.ros2.convert import stamp_to_seconds

IMAGE_EXTS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
VIDEO_EXTS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")
REALSENSE_MISSING = ("reading a RealSense recording needs the 'realsense' extra: "
                     "pip install 'rldwa[realsense]' (and libusb-1.0)")


class Frame(NamedTuple):
    """One frame of a recording.

    Attributes
    ----------
    index : int
        0-based frame number.
    stamp : float
        Capture time, s.
    rgb : numpy.ndarray
        (H, W, 3) uint8.
    depth : numpy.ndarray or None
        (H, W) float32 metres aligned to ``rgb`` (0: no reading), or ``None``.
    camera : CameraConfig or None
        The stream's camera model, when the source carries one.
    """

    index: int
    stamp: float
    rgb: np.ndarray
    depth: np.ndarray | None
    camera: CameraConfig | None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _as_rgb(img: np.ndarray, where: str) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise RldwaError(f"{where}: not a colour or grey image (shape {a.shape})")
    a = a[:, :, :3]
    if a.dtype != np.uint8:
        if np.issubdtype(a.dtype, np.integer) and a.max(initial=0) > 255:
            a = (a // 257).astype(np.uint8)
        elif np.issubdtype(a.dtype, np.floating):
            a = (np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        else:
            a = a.astype(np.uint8)
    return np.ascontiguousarray(a)


def read_image_folder(folder: Path, fps: float) -> Iterator[Frame]:
    """Frames of an image folder (see the module docstring); an empty folder fails at once."""
    from skimage import io

    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTS)
    if not files:
        raise RldwaError(f"{folder} holds no image ({', '.join(IMAGE_EXTS)})")

    def frames() -> Iterator[Frame]:
        for i, p in enumerate(files):
            try:
                img = io.imread(p)
            except Exception as exc:
                raise RldwaError(f"cannot read image {p}: {_first_line(exc)}") from None
            yield Frame(i, i / fps, _as_rgb(img, str(p)), None, None)

    return frames()


def read_video(path: Path) -> Iterator[Frame]:
    """Frames of a video file, decoded with OpenCV."""
    try:
        import cv2
    except ImportError:
        raise RldwaError("reading a video needs OpenCV (the 'pose' extra brings it)") from None
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise RldwaError(f"cannot open video {path}")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    ok, first = cap.read()
    if not ok:
        cap.release()
        raise RldwaError(f"video {path} has no decodable frame")

    def frames() -> Iterator[Frame]:
        bgr, i = first, 0
        try:
            while True:
                yield Frame(i, i / fps, np.ascontiguousarray(bgr[:, :, ::-1]), None, None)
                ok, bgr = cap.read()
                if not ok:
                    return
                i += 1
        finally:
            cap.release()

    return frames()


def is_realsense_db3(path: Path) -> bool:
    """Whether a ``.db3`` rosbag2 file is a RealSense SDK recording (``/device_0/`` topics)."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            names = [r[0] for r in con.execute("SELECT name FROM topics")]
        finally:
            con.close()
    except sqlite3.Error:
        return False
    return any(n.startswith("/device_0/") for n in names)


def read_realsense(path: Path) -> Iterator[Frame]:
    """Frames of a RealSense recording: colour + depth aligned to colour, in metres."""
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise RldwaError(REALSENSE_MISSING) from None
    pipe = rs.pipeline()
    cfg = rs.config()
    try:
        cfg.enable_device_from_file(str(path), repeat_playback=False)
        cfg.enable_stream(rs.stream.color)
        cfg.enable_stream(rs.stream.depth)
        profile = pipe.start(cfg)
        # at once: in real time, frames not fetched in time (while the caller builds its pose
        # estimator, say) would be dropped
        profile.get_device().as_playback().set_real_time(False)
    except RuntimeError as exc:
        raise RldwaError(f"cannot play RealSense recording {path}: {_first_line(exc)}") from None
    return _realsense_frames(rs, pipe, profile, path)


def _realsense_frames(rs: Any, pipe: Any, profile: Any, path: Path) -> Iterator[Frame]:
    try:
        device = profile.get_device()
        units = 0.001
        for sensor in device.query_sensors():
            if sensor.is_depth_sensor():
                units = float(sensor.as_depth_sensor().get_depth_scale())
        colour = profile.get_stream(rs.stream.color).as_video_stream_profile()
        intr = colour.get_intrinsics()
        camera = camera_from_intrinsics(intr.width, intr.height, intr.fx, intr.fy, intr.ppx,
                                        intr.ppy)
        if colour.format() not in (rs.format.rgb8, rs.format.bgr8):
            raise RldwaError(f"{path}: colour stream format {colour.format()} is not rgb8/bgr8")
        bgr = colour.format() == rs.format.bgr8
        align = rs.align(rs.stream.color)
        t0 = None
        i = 0
        while True:
            ok, frames = pipe.try_wait_for_frames(2000)
            if not ok:
                return
            frames = align.process(frames)
            c, d = frames.get_color_frame(), frames.get_depth_frame()
            if not c:
                continue
            rgb = np.asanyarray(c.get_data())
            rgb = np.ascontiguousarray(rgb[:, :, ::-1] if bgr else rgb)
            depth = depth_to_metres(np.asanyarray(d.get_data()), units) if d else None
            t = c.get_timestamp() * 1e-3  # ms -> s
            t0 = t if t0 is None else t0
            yield Frame(i, t - t0, rgb, depth, camera)
            i += 1
    finally:
        pipe.stop()


def read_rosbag2(path: Path, topics: CameraTopics, sync_tolerance: float) -> Iterator[Frame]:
    """Frames of a rosbag2 with colour, depth and camera-info topics (read and checked at once;
    depth images are decoded then, colour images as they are yielded)."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise RldwaError("reading a rosbag2 needs rosbags: pip install 'rldwa[ros]'") from None
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:
        raise RldwaError(f"cannot read {path} as a rosbag2: {_first_line(exc)}") from None
    try:
        found = {c.topic: c for c in reader.connections}
        for topic, msgtype in ((topics.image, IMAGE_TYPE), (topics.depth, IMAGE_TYPE),
                               (topics.info, INFO_TYPE)):
            if topic not in found:
                have = ", ".join(sorted(found)) or "none"
                raise RldwaError(f"bag {path} has no topic {topic} ({msgtype}); its topics: "
                                 f"{have} (set --image-topic/--depth-topic/--info-topic)")
            if found[topic].msgtype != msgtype:
                raise RldwaError(f"bag {path}: topic {topic} is {found[topic].msgtype}, "
                                 f"expected {msgtype}")
        conns = [found[topics.image], found[topics.depth], found[topics.info]]
        camera: CameraConfig | None = None
        depths: list[tuple[float, np.ndarray]] = []
        colours: list[tuple[float, Any]] = []
        for conn, t_ns, raw in reader.messages(connections=conns):
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic == topics.info:
                    camera = camera if camera is not None else camera_info_to_camera(msg)
                elif conn.topic == topics.depth:
                    depths.append((stamp_to_seconds(msg.header.stamp), image_to_depth(msg)))
                else:
                    colours.append((stamp_to_seconds(msg.header.stamp), msg))
            except RldwaError as exc:
                raise RldwaError(f"bag {path}, {conn.topic} at {t_ns * 1e-9:.3f} s: {exc}") \
                    from None
    except RldwaError:
        reader.close()
        raise
    except Exception as exc:
        reader.close()
        raise RldwaError(f"cannot read bag {path}: {_first_line(exc)}") from None
    reader.close()
    if camera is None:
        raise RldwaError(f"bag {path} has no message on {topics.info}")
    if not colours:
        raise RldwaError(f"bag {path} has no message on {topics.image}")
    dstamps = np.array([t for t, _ in depths])

    def frames() -> Iterator[Frame]:
        for i, (t, msg) in enumerate(sorted(colours, key=lambda e: e[0])):
            depth = None
            if len(dstamps):
                j = int(np.argmin(np.abs(dstamps - t)))
                if abs(dstamps[j] - t) <= sync_tolerance:
                    depth = depths[j][1]
            try:
                rgb = image_to_rgb(msg)
            except RldwaError as exc:
                raise RldwaError(f"bag {path}, {topics.image} at {t:.3f} s: {exc}") from None
            yield Frame(i, t, rgb, depth, camera)

    return frames()


def source_kind(path: Path) -> str:
    """``rosbag2``, ``realsense``, ``images`` or ``video`` for ``path`` (module docstring)."""
    if not path.exists():
        raise RldwaError(f"input not found: {path}")
    if path.is_dir():
        return "rosbag2" if (path / "metadata.yaml").is_file() else "images"
    ext = path.suffix.lower()
    if ext == ".bag":
        return "realsense"
    if ext == ".db3":
        return "realsense" if is_realsense_db3(path) else "rosbag2"
    if ext == ".mcap":
        return "rosbag2"
    if ext in VIDEO_EXTS:
        return "video"
    raise RldwaError(f"{path}: unknown input type {ext or '(no extension)'}; expected a video "
                     f"({', '.join(VIDEO_EXTS)}), an image folder, a RealSense .bag/.db3 or a "
                     "rosbag2")


def open_source(
    path: str | Path,
    topics: CameraTopics = DEFAULT_CAMERA_TOPICS,
    fps: float = 30.0,
    sync_tolerance: float = 0.05,
) -> tuple[str, Iterator[Frame]]:
    """``(kind, frames)`` for ``path``; a missing, empty or unreadable input fails here, a bad
    frame later from the iterator."""
    p = Path(path)
    kind = source_kind(p)
    if kind == "rosbag2":
        return kind, read_rosbag2(p, topics, sync_tolerance)
    if kind == "realsense":
        return kind, read_realsense(p)
    if kind == "images":
        return kind, read_image_folder(p, fps)
    return kind, read_video(p)


__all__ = ["IMAGE_EXTS", "REALSENSE_MISSING", "VIDEO_EXTS", "Frame", "is_realsense_db3",
           "open_source", "read_image_folder", "read_realsense", "read_rosbag2", "read_video",
           "source_kind"]
