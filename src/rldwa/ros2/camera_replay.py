"""Replay through the camera path: a rosbag2's image topics -> ``/person`` events.

:func:`read_camera_bag` is :func:`rldwa.ros2.replay.read_bag` with the person computed from the
colour, aligned depth and camera-info topics by :class:`~rldwa.ros2.camera.CameraPath` (as the
node's ``camera:=true`` does), ready for :func:`rldwa.ros2.replay.replay_messages`.
"""

from __future__ import annotations

from typing import Any

from rldwa.ros2.camera import DEFAULT_CAMERA_TOPICS, CameraPath, CameraTopics, make_camera_path
from rldwa.types import Odometry, PersonMeasurement


def camera_person_events(
    path: Any, topics: CameraTopics, camera_path: CameraPath,
    odoms: list[tuple[float, Odometry]],
) -> list[tuple[float, str, PersonMeasurement]]:
    """Run the camera topics of a bag through ``camera_path``: ``(stamp, "person", record)``.

    Each colour image (in header-stamp order) is processed with the odometry received up to its
    stamp, placed with the odometry pose nearest its stamp (as the node would), and its
    measurement is stamped with the image's capture stamp.
    """
    from rldwa.perception.depth import with_intrinsics
    from rldwa.track.sources import read_rosbag2

    events = []
    k = 0
    for frame in read_rosbag2(path, topics, camera_path.sync_tolerance):
        while k < len(odoms) and odoms[k][0] <= frame.stamp + 1e-9:
            camera_path.on_odom(odoms[k][1])
            k += 1
        pose = camera_path.pose_at(frame.stamp)
        if pose is None or frame.depth is None or frame.camera is None:
            continue
        result = camera_path.perception.process(
            frame.rgb, frame.depth, frame.stamp, pose,
            camera=with_intrinsics(frame.camera, camera_path.base_camera))
        camera_path.last_result = result
        if result.target is not None:
            events.append((frame.stamp, "person", result.target))
    return events


def read_camera_bag(path: Any, topics: Any = None,
                    camera_topics: CameraTopics = DEFAULT_CAMERA_TOPICS,
                    camera_path: CameraPath | None = None) -> Any:
    """:func:`rldwa.ros2.replay.read_bag` with ``/person`` computed from the camera topics.

    Returns the same ``BagMessages`` (``person`` events from :func:`camera_person_events`, at
    their capture stamps), ready for :func:`rldwa.ros2.replay.replay_messages`. Header stamps are
    used as they are (no restamping: images and odometry must share the robot's clock).
    """
    from rldwa.ros2.replay import DEFAULT_TOPICS, BagMessages, read_bag

    topics = (topics or DEFAULT_TOPICS)._replace(person="")
    base = read_bag(path, topics)
    camera_path = camera_path or make_camera_path()
    odoms = sorted(((r.stamp, r) for _, kind, r in base.events if kind == "odom"),
                   key=lambda e: e[0])
    people = camera_person_events(path, camera_topics, camera_path, odoms)
    events = sorted([*base.events, *people], key=lambda e: e[0])
    counts = {**base.counts, "person": len(people)}
    return BagMessages(events, counts, base.stamp_lag)


__all__ = ["camera_person_events", "read_camera_bag"]
