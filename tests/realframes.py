"""Test frames from a real photograph: scikit-image's astronaut at a known depth, and writers
for a RealSense recording (pyrealsense2 software device) and a rosbag2 with camera topics."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

W, H = 640, 480
FX = FY = 615.0
PPX, PPY = 320.0, 240.0
#: Hand-labelled in the 512 x 512 photograph (not by a pose estimator), px: the person's right
#: and left shoulder (image left / right), the nose, and the person's extent.
PHOTO_RIGHT_SHOULDER = (100.0, 245.0)
PHOTO_LEFT_SHOULDER = (320.0, 245.0)
PHOTO_NOSE = (222.0, 130.0)
PHOTO_PERSON_BOX = (20.0, 10.0, 370.0, 512.0)
#: The photograph scaled to 480 x 480 and pasted at this column of a 640 x 480 frame.
SCALE = 480.0 / 512.0
OFFSET = 80


def photo() -> np.ndarray:
    """The astronaut photograph, (512, 512, 3) uint8."""
    from skimage import data

    return data.astronaut()


def frame_px(u: float, v: float, shift: int = 0) -> tuple[float, float]:
    """A photograph pixel -> its pixel in :func:`scene` (``shift``: extra columns)."""
    return OFFSET + shift + u * SCALE, v * SCALE


def scene(shift: int = 0, person_depth: float = 2.0, background: float = 4.0,
          holes: float = 0.2, rng: np.random.Generator | None = None
          ) -> tuple[np.ndarray, np.ndarray]:
    """A 640 x 480 colour frame with the photograph and its depth in mm (uint16).

    The photograph's square is at ``person_depth`` m, the grey border at ``background`` m,
    and a fraction ``holes`` of the pixels read 0 (no depth), as a stereo camera's holes.
    """
    from skimage.transform import resize

    small = (resize(photo(), (480, 480), anti_aliasing=True) * 255 + 0.5).astype(np.uint8)
    rgb = np.full((H, W, 3), 128, dtype=np.uint8)
    x0 = OFFSET + shift
    rgb[:, x0:x0 + 480] = small
    depth = np.full((H, W), background * 1000.0)
    depth[:, x0:x0 + 480] = person_depth * 1000.0
    if holes > 0:
        rng = rng or np.random.default_rng(0)
        depth[rng.random((H, W)) < holes] = 0
    return rgb, depth.astype(np.uint16)


def write_realsense(path: Path, frames: list[tuple[np.ndarray, np.ndarray]], fps: int = 30) -> Path:
    """Record colour (rgb8) + depth (z16, mm) frames with a pyrealsense2 software device."""
    import pyrealsense2 as rs

    dev = rs.software_device()
    depth_s, colour_s = dev.add_sensor("Depth"), dev.add_sensor("Color")
    intr = rs.intrinsics()
    intr.width, intr.height, intr.ppx, intr.ppy, intr.fx, intr.fy = W, H, PPX, PPY, FX, FY
    intr.model, intr.coeffs = rs.distortion.none, [0.0] * 5
    profiles = []
    for sensor, stream, fmt, bpp, uid in ((depth_s, rs.stream.depth, rs.format.z16, 2, 0),
                                          (colour_s, rs.stream.color, rs.format.rgb8, 3, 1)):
        vs = rs.video_stream()
        vs.type, vs.index, vs.uid, vs.width, vs.height = stream, 0, uid, W, H
        vs.fps, vs.bpp, vs.fmt, vs.intrinsics = fps, bpp, fmt, intr
        profiles.append(sensor.add_video_stream(vs))
    dprof, cprof = profiles
    depth_s.add_read_only_option(rs.option.depth_units, 0.001)
    ext = rs.extrinsics()  # depth and colour share one optical frame here
    ext.rotation, ext.translation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0] * 3
    dprof.register_extrinsics_to(cprof, ext)
    dev.create_matcher(rs.matchers.dlr_c)
    recorder = rs.recorder(str(path), dev)
    queue = rs.frame_queue()
    depth_s.open(dprof)
    colour_s.open(cprof)
    depth_s.start(queue)
    colour_s.start(queue)
    for k, (rgb, depth) in enumerate([*frames, frames[-1]]):  # the last frameset is not played
        ts = k * 1000.0 / fps
        for sensor, prof, img, bpp in ((colour_s, cprof, rgb, 3), (depth_s, dprof, depth, 2)):
            f = rs.software_video_frame()
            f.pixels, f.stride, f.bpp = np.ascontiguousarray(img), W * bpp, bpp
            f.timestamp, f.domain, f.frame_number = ts, rs.timestamp_domain.hardware_clock, k
            f.profile = prof.as_video_stream_profile()
            sensor.on_video_frame(f)
        time.sleep(0.02)
    for sensor in (depth_s, colour_s):
        sensor.stop()
        sensor.close()
    del recorder
    return path


def oracle_keypoints(shift: int = 0):
    """COCO-17 keypoints of the photograph's person at the hand-labelled joints (a stand-in
    pose backend for tests that must not depend on mediapipe)."""
    from rldwa.perception.keypoints import Keypoints

    xy = np.full((17, 2), np.nan)
    score = np.zeros(17)
    labels = {0: PHOTO_NOSE, 5: PHOTO_LEFT_SHOULDER, 6: PHOTO_RIGHT_SHOULDER,
              11: (300.0, 500.0), 12: (130.0, 500.0)}
    for j, (u, v) in labels.items():
        xy[j] = frame_px(u, v, shift)
        score[j] = 0.9
    return Keypoints(xy, score)


class Oracle:
    """A pose backend returning :func:`oracle_keypoints` for every frame with the photograph."""

    name = "oracle"

    def __init__(self, shift: int = 0, **_: object) -> None:
        self.shift = shift

    def estimate(self, rgb: np.ndarray):
        # the photograph is there when the column of the person's torso is not the grey border
        u, v = (int(c) for c in frame_px(210.0, 300.0, self.shift))
        return [] if np.all(rgb[v, u] == 128) else [oracle_keypoints(self.shift)]

    def close(self) -> None:
        pass


#: C of the hand labels in the frame and the position it gives at 2 m (robot frame, m), with the
#: pipeline's 0.11 m surface -> body-axis offset along the viewing ray.
LABEL_C = frame_px(0.5 * (PHOTO_LEFT_SHOULDER[0] + PHOTO_RIGHT_SHOULDER[0]), 245.0)


def expected_position(depth: float = 2.0, offset: float = 0.11) -> tuple[float, float]:
    """Body-axis position (x forward, y left), m, of the hand-labelled C at ``depth``."""
    x, y = depth, -(LABEL_C[0] - PPX) * depth / FX
    n = float(np.hypot(x, y))
    return x + offset * x / n, y + offset * y / n


def write_camera_bag(path: Path, n: int = 15, rate: float = 10.0, odom_rate: float = 20.0,
                     storage: str = "sqlite3", t0: float = 100.0) -> Path:
    """A rosbag2 with /scan, /odom (robot still at the origin) and the realsense-ros camera
    topics: the photograph at 2 m (``scene``) at ``rate`` Hz with its camera_info."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from rldwa.ros2.convert import seconds_to_stamp

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types

    def header(t: float, frame: str):
        sec, nsec = seconds_to_stamp(t)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec,
                                                                                 nanosec=nsec),
                                        frame_id=frame)

    types = {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
             "/camera/color/image_raw": "sensor_msgs/msg/Image",
             "/camera/aligned_depth_to_color/image_raw": "sensor_msgs/msg/Image",
             "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo"}
    rgb, depth = scene()
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(path, version=8, storage_plugin=plugin) as w:
        conns = {t: w.add_connection(t, m, typestore=ts) for t, m in types.items()}

        def put(topic: str, t: float, msg) -> None:
            w.write(conns[topic], round((t + 0.002) * 1e9), ts.serialize_cdr(msg, types[topic]))

        duration = n / rate
        for k in range(round(duration * odom_rate)):
            t = t0 + k / odom_rate
            put("/odom", t, T["nav_msgs/msg/Odometry"](
                header=header(t, "odom"), child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0,
                                                                       w=1.0)),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36))))
            if k % 2 == 0:
                put("/scan", t, T["sensor_msgs/msg/LaserScan"](
                    header=header(t, "base_link"), angle_min=-np.pi,
                    angle_max=np.pi - 2 * np.pi / 360, angle_increment=2 * np.pi / 360,
                    time_increment=0.0, scan_time=0.1, range_min=0.15, range_max=12.0,
                    ranges=np.full(360, 8.0, np.float32), intensities=np.zeros(0, np.float32)))
        for k in range(n):
            t = t0 + k / rate + 0.001
            put("/camera/color/camera_info", t, T["sensor_msgs/msg/CameraInfo"](
                header=header(t, "camera_color_optical_frame"), height=H, width=W,
                distortion_model="plumb_bob", d=np.zeros(5),
                k=np.array([FX, 0, PPX, 0, FY, PPY, 0, 0, 1], float),
                r=np.eye(3).ravel(), p=np.array([FX, 0, PPX, 0, 0, FY, PPY, 0, 0, 0, 1, 0.0]),
                binning_x=0, binning_y=0,
                roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0,
                                                          width=0, do_rectify=False)))
            put("/camera/color/image_raw", t, T["sensor_msgs/msg/Image"](
                header=header(t, "camera_color_optical_frame"), height=H, width=W,
                encoding="rgb8", is_bigendian=0, step=W * 3, data=rgb.ravel()))
            put("/camera/aligned_depth_to_color/image_raw", t + 0.004,
                T["sensor_msgs/msg/Image"](
                    header=header(t + 0.004, "camera_color_optical_frame"), height=H, width=W,
                    encoding="16UC1", is_bigendian=0, step=W * 2,
                    data=depth.astype("<u2").view(np.uint8).ravel()))
    return path
