"""A small planar TF buffer: ``/tf`` and ``/tf_static`` without ROS (tf2 semantics, SE(2)).

Frames form a tree (REP 105: ``map -> odom -> base_link -> base_scan``); each frame has at most
one parent. A transform ``parent -> child`` is the pose of ``child`` in ``parent``. Dynamic edges
keep a time history of ``cache_time`` seconds (tf2's default: 10 s) and are interpolated
linearly in (x, y) and along the shortest arc in yaw between the two samples around the asked
time; a time before the oldest or after the newest sample is an extrapolation, allowed only
within ``tolerance`` (then the nearest sample is used). Static edges hold for all times.

Planar: each 3D transform is projected onto the ground plane (x, y and the yaw of its
quaternion), which composes exactly for rotations about z (a 2D robot's frames; a tilted laser
is not supported). Nothing here imports ROS.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable
from typing import Any, NamedTuple

from rldwa.errors import RldwaError
from rldwa.geometry import Pose2D, wrap_angle

CACHE_TIME = 10.0
MAX_SAMPLES = 100_000  # per edge: bounds memory whatever the stamps


class TransformError(RldwaError):
    """A transform cannot be looked up (frames not connected, or the time is not covered)."""


class StampedTransform(NamedTuple):
    """One edge sample: ``child``'s pose in ``parent`` at ``stamp`` (s)."""

    parent: str
    child: str
    stamp: float
    pose: Pose2D


def strip_frame(frame: str) -> str:
    """A frame id without a leading ``/`` (ROS 1 style ``/odom`` is ``odom`` in tf2)."""
    return str(frame).lstrip("/")


def interpolate(a: Pose2D, b: Pose2D, u: float) -> Pose2D:
    """The pose a fraction ``u`` in [0, 1] of the way from ``a`` to ``b`` (yaw on the short arc)."""
    dth = float(wrap_angle(b.theta - a.theta))
    return Pose2D(a.x + u * (b.x - a.x), a.y + u * (b.y - a.y),
                  float(wrap_angle(a.theta + u * dth)))


class _History:
    """Time-sorted samples of one dynamic edge, at most ``cache_time`` s behind the newest."""

    def __init__(self, parent: str) -> None:
        self.parent = parent
        self.times: list[float] = []
        self.poses: list[Pose2D] = []

    def insert(self, stamp: float, pose: Pose2D, cache_time: float) -> None:
        if self.times and stamp >= self.times[-1]:
            if stamp == self.times[-1]:
                self.poses[-1] = pose
                return
            self.times.append(stamp)
            self.poses.append(pose)
        else:
            k = bisect.bisect_left(self.times, stamp)
            if k < len(self.times) and self.times[k] == stamp:
                self.poses[k] = pose
                return
            self.times.insert(k, stamp)
            self.poses.insert(k, pose)
        cut = bisect.bisect_left(self.times, self.times[-1] - cache_time)
        cut = max(cut, len(self.times) - MAX_SAMPLES)
        if cut > 0:
            del self.times[:cut]
            del self.poses[:cut]

    def at(self, t: float, tolerance: float, name: str) -> Pose2D:
        times = self.times
        if t < times[0]:
            if times[0] - t <= tolerance:
                return self.poses[0]
            raise TransformError(f"transform {name} at {t:.3f} s is {times[0] - t:.3f} s before "
                                 f"its oldest sample (extrapolation into the past)")
        if t > times[-1]:
            if t - times[-1] <= tolerance:
                return self.poses[-1]
            raise TransformError(f"transform {name} at {t:.3f} s is {t - times[-1]:.3f} s after "
                                 f"its newest sample (extrapolation into the future)")
        k = bisect.bisect_left(times, t)
        if times[k] == t:
            return self.poses[k]
        t0, t1 = times[k - 1], times[k]
        return interpolate(self.poses[k - 1], self.poses[k], (t - t0) / (t1 - t0))


class TfBuffer:
    """Planar transforms between frames, looked up at a time (module docstring).

    Parameters
    ----------
    cache_time : float
        History kept per dynamic edge, s.
    tolerance : float
        Extrapolation allowed past either end of an edge's history, s (the nearest sample is
        used there).
    """

    def __init__(self, cache_time: float = CACHE_TIME, tolerance: float = 0.0) -> None:
        self.cache_time = float(cache_time)
        self.tolerance = float(tolerance)
        self.clear()

    def clear(self) -> None:
        """Forget every transform."""
        self._static: dict[str, tuple[str, Pose2D]] = {}
        self._dynamic: dict[str, _History] = {}

    def clear_dynamic(self) -> None:
        """Forget the dynamic transforms, keep the static ones (a clock jump: new timeline)."""
        self._dynamic = {}

    def remove(self, child: str) -> None:
        """Forget the edge of ``child`` (its parent and history)."""
        self._static.pop(strip_frame(child), None)
        self._dynamic.pop(strip_frame(child), None)

    @property
    def frames(self) -> set[str]:
        """Every frame named so far."""
        out = set(self._static) | set(self._dynamic)
        out |= {p for p, _ in self._static.values()} | {h.parent for h in self._dynamic.values()}
        return out

    def has_edge(self, child: str) -> bool:
        """Whether ``child`` has a parent (static or dynamic)."""
        return strip_frame(child) in self._static or strip_frame(child) in self._dynamic

    def set_transform(self, tf: StampedTransform, static: bool = False) -> None:
        """Add one sample (non-finite poses or stamps are ignored: they cannot be interpolated).

        A child re-parented (a second parent) replaces its old edge, as the newest broadcaster
        wins in tf2.
        """
        parent, child = strip_frame(tf.parent), strip_frame(tf.child)
        p = tf.pose
        if not parent or not child or parent == child:
            return
        if not all(math.isfinite(v) for v in (p.x, p.y, p.theta)):
            return
        if static:
            self._static[child] = (parent, Pose2D(float(p.x), float(p.y), float(p.theta)))
            self._dynamic.pop(child, None)
            return
        if not math.isfinite(tf.stamp):
            return
        hist = self._dynamic.get(child)
        if hist is None or hist.parent != parent:
            hist = self._dynamic[child] = _History(parent)
            self._static.pop(child, None)
        hist.insert(float(tf.stamp), Pose2D(float(p.x), float(p.y), float(p.theta)),
                    self.cache_time)

    def _parent(self, frame: str) -> str | None:
        if frame in self._static:
            return self._static[frame][0]
        if frame in self._dynamic:
            return self._dynamic[frame].parent
        return None

    def _edge(self, child: str, t: float) -> Pose2D:
        if child in self._static:
            return self._static[child][1]
        hist = self._dynamic[child]
        return hist.at(t, self.tolerance, f"{hist.parent} -> {child}")

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        seen = {frame}
        while (parent := self._parent(chain[-1])) is not None:
            if parent in seen:  # a loop in the tree: stop, the lookup then fails clearly
                break
            chain.append(parent)
            seen.add(parent)
        return chain

    def lookup(self, target: str, source: str, t: float) -> Pose2D:
        """The pose of frame ``source`` in frame ``target`` at time ``t`` (s).

        Points in ``source`` map to ``target`` with ``lookup(...).transform_points(pts)``.

        Raises
        ------
        TransformError
            A frame unknown, the two not connected, or ``t`` outside an edge's history.
        """
        target, source = strip_frame(target), strip_frame(source)
        if target == source:
            return Pose2D(0.0, 0.0, 0.0)
        up_s, up_t = self._chain(source), self._chain(target)
        common = next((f for f in up_s if f in set(up_t)), None)
        if common is None:
            known = ", ".join(sorted(self.frames)) or "none"
            raise TransformError(f"no transform from {source} to {target} "
                                 f"(not connected; frames known: {known})")
        pose_s = self._to_ancestor(up_s, common, t)
        pose_t = self._to_ancestor(up_t, common, t)
        return pose_t.inverse().compose(pose_s)

    def _to_ancestor(self, chain: list[str], ancestor: str, t: float) -> Pose2D:
        pose = Pose2D(0.0, 0.0, 0.0)
        for frame in chain:
            if frame == ancestor:
                return pose
            pose = self._edge(frame, t).compose(pose)
        return pose  # pragma: no cover - the ancestor is always in the chain

    def can_transform(self, target: str, source: str, t: float) -> bool:
        """Whether :meth:`lookup` would succeed."""
        try:
            self.lookup(target, source, t)
        except TransformError:
            return False
        return True


def tf_message_transforms(msg: Any) -> Iterable[StampedTransform]:
    """The planar samples of a ``tf2_msgs/TFMessage`` (rclpy or rosbags message)."""
    from rldwa.ros2.convert import quaternion_to_yaw, stamp_to_seconds

    for tf in msg.transforms:
        tr, q = tf.transform.translation, tf.transform.rotation
        yield StampedTransform(
            str(tf.header.frame_id), str(tf.child_frame_id), stamp_to_seconds(tf.header.stamp),
            Pose2D(float(tr.x), float(tr.y), quaternion_to_yaw(q.x, q.y, q.z, q.w)),
        )
