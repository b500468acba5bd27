"""Replay through the camera path: a rosbag2's image topics -> ``person`` events.

:func:`read_camera_bag` is :func:`rldwa.ros2.bagread.read_bag` with the person computed from the
colour, aligned depth and camera-info topics by :class:`~rldwa.ros2.camera.CameraPath`, as the
node's ``camera_topics:=true`` does: each measurement is in the robot base frame at its image's
capture stamp, and the follower core places it with the odometry / TF at that stamp. The result
goes to :func:`rldwa.ros2.replay.replay_messages` unchanged.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rldwa.perception.depth import with_intrinsics
from rldwa.ros2.bagread import DEFAULT_TOPICS, BagMessages, Topics, read_bag
from rldwa.ros2.camera import DEFAULT_CAMERA_TOPICS, CameraPath, CameraTopics, make_camera_path
from rldwa.track.sources import read_rosbag2


def camera_person_events(
    path: str | Path, topics: CameraTopics, camera_path: CameraPath, frame: str = "base_link"
) -> list[tuple[float, str, tuple[Any, str]]]:
    """``(capture stamp, "person", (PersonMeasurement, frame))`` for every colour image of the
    bag in which the target is located (robot pose zero: ``frame`` is the robot base)."""
    events = []
    for f in read_rosbag2(Path(path), topics, camera_path.sync_tolerance):
        if f.depth is None or f.camera is None:
            continue
        result = camera_path.perception.process(
            f.rgb, f.depth, f.stamp, (0.0, 0.0, 0.0),
            camera=with_intrinsics(f.camera, camera_path.base_camera))
        camera_path.last_result = result
        if result.target is not None:
            events.append((f.stamp, "person", (result.target, frame)))
    return events


def read_camera_bag(
    path: str | Path,
    topics: Topics = DEFAULT_TOPICS,
    camera_topics: CameraTopics = DEFAULT_CAMERA_TOPICS,
    camera_path: CameraPath | None = None,
    restamp: bool = False,
) -> BagMessages:
    """:func:`~rldwa.ros2.bagread.read_bag` (scan, odometry, TF) plus the camera path's person
    events (any ``/person`` topic is ignored); the base frame is the odometry's child frame."""
    base = read_bag(path, topics._replace(person="/__rldwa_no_person__"), restamp=restamp)
    children = sorted({p[2] for _, kind, p in base.events if kind == "odom" and p[2]})
    frame = children[0] if children else "base_link"
    people = camera_person_events(path, camera_topics, camera_path or make_camera_path(), frame)
    events = sorted([*base.events, *people], key=lambda e: e[0])
    return base._replace(events=events, counts={**base.counts, "person": len(people)})


__all__ = ["camera_person_events", "read_camera_bag"]
