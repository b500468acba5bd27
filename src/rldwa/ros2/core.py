"""The per-tick logic of the ROS 2 host, free of ROS: message buffering, frames, the tick.

Shared by the node (:mod:`rldwa.ros2.node`) and replay (:mod:`rldwa.ros2.replay`), so it is
tested without ROS.

Frames (REP 105). The follower plans in one *world* frame: ``odom`` without a map, ``map`` with
one. Every input is brought there:

- odometry (the pose of ``child_frame_id``, the base, in ``header.frame_id``, odom): as is in
  the odom world; with a map, composed with ``map -> odom`` at the odometry's stamp, from TF
  (AMCL, SLAM) or from an initial pose (the robot's pose in the map at the first odometry);
- a scan in frame ``laser``: re-centred on the base with ``base -> laser`` at the scan's stamp
  (:func:`rldwa.ros2.frames.scan_to_base`; the identity costs nothing);
- a person point in any frame: transformed to the world frame at its stamp (a ``base_link``
  point goes through ``odom -> base_link`` at the capture time, not at the tick).

Transforms come from ``/tf`` and ``/tf_static`` (:meth:`FollowerCore.on_tf`); odometry also
provides ``odom -> base`` when no ``/tf`` message does. A message whose transform is not (yet)
known is retried on the following ticks for ``tf_wait`` seconds after its stamp, then dropped;
the missing transform is named, in one line, in the reason of every stop it causes and in
:attr:`FollowerCore.dropped`.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable
from typing import NamedTuple

from rldwa.control.follower import FollowerInput, FollowerOutput, PersonFollower
from rldwa.errors import RldwaError
from rldwa.geometry import Pose2D
from rldwa.ros2.frames import scan_to_base
from rldwa.ros2.tf import StampedTransform, TfBuffer, TransformError, strip_frame
from rldwa.types import STOP, LaserScan, Odometry, PersonMeasurement

CONTROL_RATE = 20.0
TF_WAIT = 0.25
MAX_PENDING = 64


class FrameNames(NamedTuple):
    """Frame ids; empty ``odom`` / ``base`` are learnt from the odometry messages.

    Attributes
    ----------
    world : str
        The frame the follower plans in (``odom``, or ``map`` with a map).
    odom : str
        The odometry frame (default: the odometry's ``header.frame_id``, else ``odom``).
    base : str
        The robot base frame (default: the odometry's ``child_frame_id``, else ``base_link``).
    """

    world: str = "odom"
    odom: str = ""
    base: str = ""


DEFAULT_FRAMES = FrameNames()


def _short(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


class FollowerCore:
    """Latest-message buffering, frames and the control tick (module docstring).

    Callbacks store the newest scan and odometry (each tick uses the latest of each, however
    old: the follower's watchdog judges their age) and the newest person measurement received
    since the previous tick (``None`` if there was none). :meth:`tick` runs one
    :meth:`PersonFollower.step` at time ``now``. If the clock jumps back by more than
    ``jump_back`` seconds (a bag played again, a simulator reset) the follower is reset and the
    buffered messages and dynamic transforms are dropped.

    Parameters
    ----------
    follower : PersonFollower
        The stack to step.
    rate : float
        Control rate, Hz.
    jump_back : float
        Backward clock jump that resets the follower, s.
    frames : FrameNames
        The world, odom and base frames.
    initial_pose : Pose2D, optional
        The robot's pose in the world (map) frame at the first odometry: fixes ``map -> odom``
        instead of TF.
    tf_wait : float
        How long past its stamp a message waits for its transform, s.
    """

    def __init__(
        self,
        follower: PersonFollower,
        rate: float = CONTROL_RATE,
        jump_back: float = 1.0,
        frames: FrameNames = DEFAULT_FRAMES,
        initial_pose: Pose2D | None = None,
        tf_wait: float = TF_WAIT,
    ) -> None:
        if not (rate > 0 and math.isfinite(rate)):
            raise RldwaError(f"control rate must be a positive number of Hz, got {rate}")
        self.follower = follower
        self.rate = float(rate)
        self.jump_back = float(jump_back)
        self.frames = FrameNames(*(strip_frame(f) for f in frames))
        self.initial_pose = initial_pose
        self.tf_wait = float(tf_wait)
        self.tf = TfBuffer(tolerance=0.0)
        self.dropped: Counter[str] = Counter()
        self.reset()

    @property
    def period(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate

    @property
    def odom_frame(self) -> str:
        """The odometry frame in use."""
        return self.frames.odom or self._odom_frame or "odom"

    @property
    def base_frame(self) -> str:
        """The robot base frame in use."""
        return self.frames.base or self._base_frame or "base_link"

    def reset(self) -> None:
        """Forget the buffered messages and dynamic transforms; restart the follower."""
        self.follower.reset()
        self.scan: LaserScan | None = None
        self.odom: Odometry | None = None
        self.person: PersonMeasurement | None = None
        self._raw_scan: tuple[LaserScan, str] | None = None
        self._raw_odom: Odometry | None = None
        self._pending: list[tuple[PersonMeasurement, str]] = []
        self._odom_frame = ""
        self._base_frame = ""
        self._tf_children: set[str] = set()
        self._map_fixed = False
        self.problems: dict[str, str] = {}
        self.tf.clear_dynamic()
        self.last_time: float | None = None
        self.last_output = FollowerOutput(STOP, "stop", "not started")

    # ------------------------------------------------------------------ callbacks
    def on_tf(self, transforms: Iterable[StampedTransform], static: bool = False) -> None:
        """Add ``/tf`` (or ``/tf_static`` with ``static=True``) samples to the buffer."""
        for t in transforms:
            child = strip_frame(t.child)
            if self.initial_pose is not None and child == self.odom_frame:
                continue  # map -> odom is fixed by the initial pose
            if child not in self._tf_children:  # TF wins over odometry's stand-in edge
                self._tf_children.add(child)
                self.tf.remove(child)
            self.tf.set_transform(t, static=static)

    def on_scan(self, scan: LaserScan, frame: str = "") -> None:
        """Store the newest scan, taken in ``frame`` (empty: the base frame)."""
        self._raw_scan = (scan, strip_frame(frame))

    def on_odom(self, odom: Odometry, frame: str = "", child: str = "") -> None:
        """Store the newest odometry: the pose of ``child`` (base) in ``frame`` (odom)."""
        if frame:
            self._odom_frame = strip_frame(frame)
        if child:
            self._base_frame = strip_frame(child)
        self._raw_odom = odom
        base = self.base_frame
        if base not in self._tf_children:  # odometry as the odom -> base transform
            self.tf.set_transform(StampedTransform(self.odom_frame, base, odom.stamp,
                                                   Pose2D(odom.x, odom.y, odom.theta)))
        if self.initial_pose is not None and not self._map_fixed and math.isfinite(odom.theta):
            map_odom = self.initial_pose.compose(Pose2D(odom.x, odom.y, odom.theta).inverse())
            self.tf.set_transform(StampedTransform(self.frames.world, self.odom_frame, 0.0,
                                                   map_odom), static=True)
            self._map_fixed = True

    def on_person(self, person: PersonMeasurement, frame: str = "") -> None:
        """Queue a person measurement in ``frame`` (empty: the world frame) for the next tick."""
        self._pending.append((person, strip_frame(frame)))
        if len(self._pending) > MAX_PENDING:
            del self._pending[0]
            self.dropped["person: too many waiting for a transform"] += 1

    # ------------------------------------------------------------------ frames
    def _waitable(self, stamp: float, now: float) -> bool:
        return math.isfinite(stamp) and now - stamp <= self.tf_wait

    def _update_person(self, now: float) -> None:
        keep: list[tuple[PersonMeasurement, str]] = []
        for person, frame in self._pending:
            src = frame or self.frames.world
            try:
                p = self.tf.lookup(self.frames.world, src, person.stamp)
            except TransformError as exc:
                if self._waitable(person.stamp, now):
                    keep.append((person, frame))
                else:
                    self.problems["person"] = f"person dropped: {_short(exc)}"
                    self.dropped[f"person: no transform {src} -> {self.frames.world}"] += 1
                continue
            x, y = p.transform_points([[person.x, person.y]])[0]
            self.person = person._replace(x=float(x), y=float(y))
            self.problems.pop("person", None)
        self._pending = keep

    def _update_scan(self, now: float) -> None:
        if self._raw_scan is None:
            return
        scan, frame = self._raw_scan
        base = self.base_frame
        if not frame or frame == base:
            self.scan = scan
            self._raw_scan = None
            return
        try:
            pose = self.tf.lookup(base, frame, scan.stamp)
        except TransformError as exc:
            if not self._waitable(scan.stamp, now):
                self.problems["scan"] = f"scan dropped: {_short(exc)}"
                self.dropped[f"scan: no transform {frame} -> {base}"] += 1
                self._raw_scan = None
            return
        self.scan = scan_to_base(scan, pose)
        self._raw_scan = None
        self.problems.pop("scan", None)

    def _update_odom(self) -> None:
        odom = self._raw_odom
        if odom is None:
            return
        world, src = self.frames.world, self.odom_frame
        if world == src:
            self.odom = odom
            return
        try:
            t = self.tf.lookup(world, src, odom.stamp)
        except TransformError as exc:
            self.problems["odom"] = f"odometry not placed in {world}: {_short(exc)}"
            self.odom = None
            return
        p = t.compose(Pose2D(odom.x, odom.y, odom.theta))
        self.odom = odom._replace(x=p.x, y=p.y, theta=p.theta)
        self.problems.pop("odom", None)

    # ------------------------------------------------------------------ tick
    def tick(self, now: float) -> FollowerOutput:
        """One control step at time ``now`` (s, the clock of the message stamps)."""
        if self.last_time is not None and now < self.last_time - self.jump_back:
            self.reset()
        self._update_odom()
        self._update_scan(now)
        self._update_person(now)
        person, self.person = self.person, None
        # the raw odometry is the continuous local frame when the world pose comes through a
        # map -> odom transform (AMCL's, corrected in steps): the LiDAR people tracker uses it
        local = (self._raw_odom if self.odom is not None and self._raw_odom is not None
                 and self.frames.world != self.odom_frame else None)
        out = self.follower.step(FollowerInput(float(now), self.odom, self.scan, person,
                                               local=local))
        if self.problems and (out.mode == "stop" or out.reason == "person never seen"):
            out = out._replace(reason=f"{out.reason}: {'; '.join(self.problems.values())}")
        self.last_time = float(now)
        self.last_output = out
        return out
