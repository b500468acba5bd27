"""Camera topics -> the person: ``sensor_msgs/Image`` (colour, depth) and ``CameraInfo``.

The ROS-free part of the node's camera path (used by the rclpy node, by replay and by
``rldwa track`` on a rosbag2). Topics (realsense-ros names, remappable):

- ``/camera/color/image_raw`` (``rgb8``, ``bgr8``, ``rgba8``, ``bgra8`` or ``mono8``),
- ``/camera/aligned_depth_to_color/image_raw`` (``16UC1`` millimetres or ``32FC1`` metres),
- ``/camera/color/camera_info`` (its ``K`` and size give the intrinsics).

:class:`CameraPath` keeps the latest camera model, the recent depth images and a short odometry
history; each colour image is paired with the depth image nearest its stamp (within
``sync_tolerance``), placed with the odometry pose nearest its stamp, and run through
:class:`~rldwa.perception.frames.FramePerception`. The result is a
:class:`~rldwa.types.PersonMeasurement` stamped at capture, what ``/person`` would carry.
"""

from __future__ import annotations

import bisect
from collections import deque
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from rldwa.config import CameraConfig
from rldwa.errors import RldwaError
from rldwa.perception.depth import camera_from_k, depth_to_metres
from rldwa.ros2.convert import stamp_to_seconds
from rldwa.types import Odometry, PersonMeasurement

if TYPE_CHECKING:
    from rldwa.perception.frames import FramePerception, FrameResult


class CameraTopics(NamedTuple):
    """Topic names of the camera path."""

    image: str = "/camera/color/image_raw"
    depth: str = "/camera/aligned_depth_to_color/image_raw"
    info: str = "/camera/color/camera_info"


DEFAULT_CAMERA_TOPICS = CameraTopics()
IMAGE_TYPE = "sensor_msgs/msg/Image"
INFO_TYPE = "sensor_msgs/msg/CameraInfo"
_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


def _pixels(msg: Any, dtype: np.dtype, channels: int) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    itemsize = np.dtype(dtype).itemsize
    data = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else
                         msg.data.tobytes(), dtype=np.uint8)
    if h <= 0 or w <= 0 or step < w * channels * itemsize or len(data) < h * step:
        raise RldwaError(f"image {w}x{h} with step {step} does not fit its {len(data)} bytes")
    rows = data[: h * step].reshape(h, step)[:, : w * channels * itemsize]
    order = ">" if int(getattr(msg, "is_bigendian", 0)) else "<"
    out = np.frombuffer(rows.tobytes(), dtype=np.dtype(dtype).newbyteorder(order))
    return out.reshape(h, w, channels) if channels > 1 else out.reshape(h, w)


def image_to_rgb(msg: Any) -> np.ndarray:
    """A colour ``sensor_msgs/Image`` -> (H, W, 3) uint8 RGB."""
    enc = str(msg.encoding).lower()
    if enc not in _CHANNELS:
        raise RldwaError(f"colour image encoding {msg.encoding!r} is not supported "
                         f"({', '.join(_CHANNELS)})")
    a = _pixels(msg, np.uint8, _CHANNELS[enc])
    if enc == "mono8":
        return np.repeat(a[:, :, None], 3, axis=2)
    if enc.startswith("bgr"):
        a = a[:, :, 2::-1]
    return np.ascontiguousarray(a[:, :, :3])


def image_to_depth(msg: Any) -> np.ndarray:
    """A depth ``sensor_msgs/Image`` (``16UC1`` mm or ``32FC1`` m) -> (H, W) float32 metres."""
    enc = str(msg.encoding).upper()
    if enc in ("16UC1", "MONO16"):
        return depth_to_metres(_pixels(msg, np.uint16, 1), 0.001)
    if enc == "32FC1":
        return depth_to_metres(_pixels(msg, np.float32, 1), 1.0)
    raise RldwaError(f"depth image encoding {msg.encoding!r} is not supported (16UC1, 32FC1)")


def camera_info_to_camera(msg: Any, base: CameraConfig | None = None) -> CameraConfig:
    """``sensor_msgs/CameraInfo`` -> :class:`CameraConfig` (size and ``K``; mount from ``base``)."""
    return camera_from_k(msg.width, msg.height, msg.k, base)


class CameraPath:
    """Colour + depth + camera info (+ odometry) -> the person measurement.

    Colour and depth arrive on two topics in either order. A colour image is processed once
    its pairing is settled: when the newest depth image is no more than half a depth period
    older than it (no later depth can be closer), at once; otherwise it waits (the newest one
    only) and is processed by :meth:`on_depth` when such a depth arrives, with the depth
    nearest its stamp within ``sync_tolerance`` (as ``message_filters``' approximate-time
    policy, for two topics). The depth period is the median of the recent stamp gaps.

    Parameters
    ----------
    perception : FramePerception
        Pose estimator and localizer.
    base_camera : CameraConfig
        Range and mount; intrinsics are replaced by each ``CameraInfo``.
    sync_tolerance : float
        Largest |colour stamp - depth stamp| paired, s.
    history : float
        Odometry and depth kept, s.
    """

    def __init__(self, perception: FramePerception, base_camera: CameraConfig | None = None,
                 sync_tolerance: float = 0.05, history: float = 2.0) -> None:
        self.perception = perception
        self.base_camera = base_camera or perception.camera
        self.camera: CameraConfig | None = None
        self.sync_tolerance = float(sync_tolerance)
        self.history = float(history)
        self._depth: deque[tuple[float, np.ndarray]] = deque()
        self._odom: list[tuple[float, tuple[float, float, float]]] = []
        self._pending: tuple[float, Any, tuple[float, float, float] | None] | None = None
        self.last_result: FrameResult | None = None

    def on_camera_info(self, msg: Any) -> None:
        """Take the intrinsics (the first and every changed one)."""
        self.camera = camera_info_to_camera(msg, self.base_camera)

    def on_odom(self, odom: Odometry) -> None:
        """Remember the robot pose at ``odom.stamp``."""
        self._odom.append((float(odom.stamp), (odom.x, odom.y, odom.theta)))
        while self._odom and self._odom[0][0] < odom.stamp - self.history:
            self._odom.pop(0)

    def on_depth(self, msg: Any) -> PersonMeasurement | None:
        """Keep the depth image for pairing; process a waiting colour image it settles."""
        t = stamp_to_seconds(msg.header.stamp)
        self._depth.append((t, image_to_depth(msg)))
        while self._depth and self._depth[0][0] < t - self.history:
            self._depth.popleft()
        if self._pending is not None and self._settled(self._pending[0]):
            stamp, image, default_pose = self._pending
            self._pending = None
            return self._process(stamp, image, default_pose)
        return None

    def depth_period(self) -> float:
        """Median gap between the recent depth stamps, s (0 with fewer than two)."""
        stamps = [s for s, _ in list(self._depth)[-9:]]
        gaps = np.diff(stamps)
        gaps = gaps[gaps > 0]
        return float(np.median(gaps)) if len(gaps) else 0.0

    def _settled(self, t: float) -> bool:
        """No depth image still to come can be nearer ``t`` than the ones kept."""
        if not self._depth:
            return False
        newest = self._depth[-1][0]
        return newest >= t - 0.5 * self.depth_period() or newest > t + self.sync_tolerance

    def pose_at(self, t: float) -> tuple[float, float, float] | None:
        """The odometry pose nearest ``t`` (``None`` before any odometry)."""
        if not self._odom:
            return None
        stamps = [s for s, _ in self._odom]
        i = bisect.bisect_left(stamps, t)
        cands = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
        return self._odom[min(cands, key=lambda j: abs(stamps[j] - t))][1]

    def depth_at(self, t: float) -> np.ndarray | None:
        """The depth image nearest ``t`` within ``sync_tolerance``."""
        best = min(self._depth, key=lambda e: abs(e[0] - t), default=None)
        if best is None or abs(best[0] - t) > self.sync_tolerance:
            return None
        return best[1]

    def on_image(self, msg: Any, default_pose: tuple[float, float, float] | None = None
                 ) -> PersonMeasurement | None:
        """One colour image -> the target measurement (``None``: no target, no camera model yet,
        no depth within the tolerance, no odometry and no ``default_pose``, or the image waits
        for its depth: then :meth:`on_depth` returns its measurement)."""
        if self.camera is None:
            return None
        t = stamp_to_seconds(msg.header.stamp)
        if not self._settled(t):
            self._pending = (t, msg, default_pose)  # a newer image replaces a waiting one
            return None
        return self._process(t, msg, default_pose)

    def _process(self, t: float, msg: Any, default_pose: tuple[float, float, float] | None
                 ) -> PersonMeasurement | None:
        assert self.camera is not None
        pose = self.pose_at(t)
        if pose is None:
            pose = default_pose
        depth = self.depth_at(t)
        if pose is None or depth is None:
            return None
        result = self.perception.process(image_to_rgb(msg), depth, t, pose, camera=self.camera)
        self.last_result = result
        return result.target




# ---------------------------------------------------------------------- replay and the node
def make_camera_path(pose: str = "mediapipe", camera_yaml: str | None = None,
                     **options: Any) -> CameraPath:
    """A :class:`CameraPath` with pose backend ``pose`` (``mode="video"``) and the camera's
    range and mount from ``camera_yaml`` (default: DESIGN.md's D435 mount)."""
    from rldwa.perception.depth import load_camera_yaml
    from rldwa.perception.frames import FramePerception
    from rldwa.perception.pose import make_estimator

    base = load_camera_yaml(camera_yaml) if camera_yaml else CameraConfig()
    opts = {"mode": "video", **options} if pose == "mediapipe" else options
    return CameraPath(FramePerception(make_estimator(pose, **opts), base), base)


def attach_camera(node: Any, core: Any, pose: str = "mediapipe", camera_yaml: str = "") -> Any:
    """Subscribe ``node`` to the camera topics and feed ``core.on_person`` (the rclpy hook).

    Relative names (remappable with ``--ros-args -r``): ``camera/color/image_raw``,
    ``camera/aligned_depth_to_color/image_raw``, ``camera/color/camera_info``. Each measurement
    is in the robot base frame (robot pose zero, camera mount from ``camera_yaml``) at the image's
    capture stamp; the core places it in the world frame with TF / odometry at that stamp. It is
    also published on ``person_estimate`` (``geometry_msgs/PointStamped``, base frame).
    """
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import qos_profile_sensor_data as qos
    from sensor_msgs.msg import CameraInfo, Image

    from rldwa.ros2.convert import seconds_to_stamp

    path = make_camera_path(pose, camera_yaml or None)
    pub = node.create_publisher(PointStamped, "person_estimate", 10)

    def publish(person: PersonMeasurement | None) -> None:
        if person is None:
            return
        frame = core.base_frame
        core.on_person(person, frame)
        out = PointStamped()
        out.header.frame_id = frame
        out.header.stamp.sec, out.header.stamp.nanosec = seconds_to_stamp(person.stamp)
        out.point.x, out.point.y = float(person.x), float(person.y)
        pub.publish(out)

    t = DEFAULT_CAMERA_TOPICS
    node.create_subscription(Image, t.image.lstrip("/"), lambda m: publish(
        path.on_image(m, default_pose=(0.0, 0.0, 0.0))), qos)
    node.create_subscription(Image, t.depth.lstrip("/"), lambda m: publish(path.on_depth(m)), qos)
    node.create_subscription(CameraInfo, t.info.lstrip("/"), path.on_camera_info, qos)
    return path


__all__ = ["DEFAULT_CAMERA_TOPICS", "IMAGE_TYPE", "INFO_TYPE", "CameraPath", "CameraTopics",
           "attach_camera", "camera_info_to_camera", "image_to_depth", "image_to_rgb",
           "make_camera_path"]
